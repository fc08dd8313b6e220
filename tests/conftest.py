import functools
import gc
import os

import numpy as np
import pytest

from mjdmc.control.avoidance.rules import _RULES
from mjdmc.control.feedback.state_feedback import StateFeedback, design_feedback
from mjdmc.control.protocol import _CONTROLLERS
from mjdmc.plant.quad import load_quad_params
from mjdmc.plant.scene import Obstacle, SceneConfig, build_scene
from mjdmc.sim.plant import _PLANTS
from mjdmc.sim.stepping import Simulation


def pytest_sessionstart(session):
    """Under mutmut (`MUTANT_UNDER_TEST` set), each mutant's tests run in a fork of the process that ran them
    on the clean code, so every cached result it holds (the flights the test modules cache with
    `functools.lru_cache`, the package's own caches) is the clean code's: cleared here, so that the tests
    fly the mutant."""
    if os.environ.get("MUTANT_UNDER_TEST"):
        for cached in [o for o in gc.get_objects() if isinstance(o, functools._lru_cache_wrapper)]:
            cached.cache_clear()


def _defined_in_a_test(entry) -> bool:
    module = getattr(getattr(entry, "factory", entry), "__module__", "") or ""
    return module.startswith(("tests.", "test_"))


@pytest.fixture(autouse=True)
def forget_the_tests_own_plugins():
    """Rules, controllers and plants that a test registers (defined in a test module) are forgotten after it,
    and a built-in one it replaced comes back, so that no other test sees them (`mjdmc list`'s names, for
    one, depend on what is registered)."""
    registries = (_RULES, _CONTROLLERS, _PLANTS)
    before = [(dict(r._entries), dict(r._built_in)) for r in registries]
    yield
    for registry, (entries, built_in) in zip(registries, before):
        for name, entry in list(registry._entries.items()):
            if entry is entries.get(name) or not _defined_in_a_test(entry):
                continue
            del registry._entries[name]
            if name in entries:
                registry._entries[name] = entries[name]
            elif name in built_in:
                registry._built_in[name] = built_in[name]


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
