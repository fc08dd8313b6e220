import numpy as np
import pytest

from mjdmc.control.feedback.state_feedback import StateFeedback, design_feedback
from mjdmc.plant.quad import load_quad_params
from mjdmc.plant.scene import Obstacle, SceneConfig, build_scene
from mjdmc.sim.stepping import Simulation


@pytest.fixture(scope="session")
def quad():
    return load_quad_params()


@pytest.fixture(scope="session")
def feedback(quad):
    return StateFeedback(design_feedback(quad.mass, quad.gravity))


@pytest.fixture
def make_sim():
    def make(starts, obstacles=(), **kw):
        scene = build_scene(SceneConfig(starts=tuple(map(tuple, starts)),
                                        obstacles=tuple(Obstacle(*o) for o in obstacles)))
        return Simulation(scene, **kw)
    return make


class OpenLoop:
    """Constant axis inputs, with optional z feedback to hold altitude."""

    def __init__(self, feedback, inputs, hold_z=None):
        self.feedback, self.inputs, self.hold_z = feedback, np.atleast_2d(inputs).astype(float), hold_z

    def compute(self, time, states):
        u = self.inputs.copy()
        if self.hold_z is not None:
            fb = self.feedback.command(states, self.feedback.hold_input(
                np.column_stack([np.zeros((len(u), 2)), self.hold_z * np.ones(len(u)), np.zeros(len(u))])))
            u[:, 2] += fb[:, 2]
        return u


@pytest.fixture
def open_loop(feedback):
    return lambda inputs, hold_z=None: OpenLoop(feedback, inputs, hold_z)
