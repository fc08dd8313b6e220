"""The thesis' models as plants of the closed loop: the `Plant` behind `plant = "linear" | "nonlinear"`.

Stepped like MuJoCo's `Simulation`: the controller's axis inputs are held
over the control period (zero-order hold) and the model is integrated in
whole physics steps (`physics.timestep`) by `mjdmc.plant.thesis_models`
(exact ZOH for the linear model, RK4 for the nonlinear one).  After every
physics step the positions go to the same `DistanceMonitor` MuJoCo's
positions go to.

What these plants do not model, and what their metrics mean:
- no ground: an agent may sink below z = 0 (`min_altitude_m` says how far);
- no bodies: contacts are 0 by construction;
- no rotors: the axis inputs act on the model as they are.  `rotor_forces`
  are the forces the mixer would request from the MuJoCo quad in the same
  state (`mjdmc.plant.actuation`, unclipped) and `saturated_rotor_commands`
  counts the requests outside [0, f_max]: informational, nothing is clipped.

Only the scene's static part is used (starts, the quad's mass, gravity and
rotor layout, obstacles, the physics timestep); its MuJoCo data is never
stepped.
"""

from __future__ import annotations

import numpy as np

from mjdmc.errors import ConfigError, SimulationError
from mjdmc.plant.actuation import Actuation
from mjdmc.plant.mixer import MixResult
from mjdmc.plant.scene import Scene
from mjdmc.plant.state import AgentStates
from mjdmc.plant.thesis_models import agent_states, initial_state, thesis_model
from mjdmc.sim.contacts import ContactCounts
from mjdmc.sim.distances import DistanceMonitor
from mjdmc.sim.stepping import substeps_per_period


class NoContacts:
    """The contact monitor of a plant without bodies: every count stays 0."""

    def __init__(self) -> None:
        self.counts = ContactCounts()


class ModelPlant:
    """N agents flying the thesis' `kind` model ("linear" or "nonlinear"), no ground."""

    has_ground = False

    def __init__(self, scene: Scene, kind: str, control_period: float = 0.05, safety_distance: float = 1.5,
                 mixer: str = "clip"):
        self.scene = scene
        self.kind = kind
        self.control_period = control_period
        self.timestep = float(scene.model.opt.timestep)
        self.substeps = substeps_per_period(control_period, self.timestep)
        quad = scene.quad
        self.model = thesis_model(kind, quad.mass, quad.gravity, self.timestep)
        self.state = initial_state(scene.starts)
        self.actuation = Actuation(quad, mixer=mixer)  # the rotor forces reported (the models take the inputs)
        self.contacts = NoContacts()
        self.distances = DistanceMonitor(scene, safety_distance)
        self.saturated_rotor_commands = 0
        self._inputs = np.zeros((scene.n_agents, 4))
        self._steps = 0
        self._samples = np.empty((self.substeps, scene.n_agents, 3))
        #: fed like `distances` with each period's physics-rate samples (`add_monitor`)
        self.monitors: list = []

    @property
    def time(self) -> float:
        """Simulated time [s]: whole physics steps since the start."""
        return self._steps * self.timestep

    def observe(self) -> AgentStates:
        return agent_states(self.state)

    def apply(self, axis_inputs: np.ndarray, states: AgentStates) -> MixResult:
        """Hold (N, 4) axis inputs over the next control period; returns the rotor forces the mixer
        would request in this state, unclipped (`forces` = `requested`), and counts those outside
        [0, f_max]."""
        self._inputs = np.array(axis_inputs, dtype=float)
        mix = self.actuation.rotor_forces(self._inputs, states)
        self.saturated_rotor_commands += int(mix.saturated.sum())
        return MixResult(forces=mix.requested, requested=mix.requested, saturated=mix.saturated)

    def add_before_step(self, hook) -> None:
        """Refused: the thesis' models have no bodies for a physics-step hook to act on (`ConfigError`)."""
        raise ConfigError(f"plant: {self.kind!r} has no physics bodies for a hook before each physics step "
                          f"(external forces and rotor faults need plant = 'mujoco')")

    def add_monitor(self, monitor) -> None:
        """Feed `monitor.update_batch(times, positions)` every control period's physics-rate positions."""
        self.monitors.append(monitor)

    def advance(self) -> None:
        """Integrate one control period in physics steps; distances and monitors see every step."""
        start = self.time
        samples = self._samples
        for k in range(self.substeps):
            self.state = self.model.step(self.state, self._inputs)
            samples[k] = self.state[:, [0, 2, 4]]
        self._steps += self.substeps
        times = (self._steps - self.substeps + 1 + np.arange(self.substeps)) * self.timestep
        self.distances.update_batch(times, samples)
        for monitor in self.monitors:
            monitor.update_batch(times, samples)
        if not np.all(np.isfinite(self.state)):
            raise SimulationError(f"the {self.kind} model diverged in the control period from t = {start:.3f} s "
                                  "(non-finite state)")
