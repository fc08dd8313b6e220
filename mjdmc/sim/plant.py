"""What the closed loop needs from a plant, and the three plants a scenario can fly on.

`plant = "mujoco"` (default): MuJoCo rigid bodies, ground and contacts
(`mjdmc.sim.stepping.Simulation`).  `"linear"` and `"nonlinear"`: the thesis'
own models (3.27)-(3.30) and (3.26) (`mjdmc.sim.model_plant.ModelPlant`).
Every plant holds the controller's axis inputs over the control period,
integrates in whole physics steps, reports `AgentStates` with the same
meaning and feeds the same `DistanceMonitor`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from mjdmc.errors import ConfigError
from mjdmc.plant.mixer import MixResult
from mjdmc.plant.scene import Scene
from mjdmc.plant.state import AgentStates
from mjdmc.sim.contacts import ContactCounts
from mjdmc.sim.distances import DistanceMonitor
from mjdmc.sim.model_plant import ModelPlant
from mjdmc.sim.stepping import Simulation

PLANTS = ("mujoco", "linear", "nonlinear")


class HasContactCounts(Protocol):
    counts: ContactCounts


class PhysicsMonitor(Protocol):
    """Watches the positions of every physics step (e.g. `mjdmc.sim.flying.FlyingDistances`)."""

    def update_batch(self, times: np.ndarray, positions: np.ndarray) -> None:
        """`times` (S,) [s] of one control period's physics steps, `positions` (S, N, 3) [m] after each."""
        ...


class Plant(Protocol):
    """A plant of the closed loop (`mjdmc.sim.loop.fly`).

    Attributes:
        kind: one of PLANTS.
        scene: the static scene (starts, quad constants, obstacles, timestep).
        control_period: delta [s], a whole number of physics steps.
        has_ground: whether a ground exists (MuJoCo only).
        distances: physics-rate pair distances, obstacle clearances, lowest altitude.
        contacts: `.counts` of physics steps with contacts (0 without bodies).
        saturated_rotor_commands: rotor force requests outside [0, f_max].
    """

    kind: str
    scene: Scene
    control_period: float
    has_ground: bool
    distances: DistanceMonitor
    contacts: HasContactCounts
    saturated_rotor_commands: int

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        ...

    def observe(self) -> AgentStates:
        """Every agent's state now."""
        ...

    def apply(self, axis_inputs: np.ndarray, states: AgentStates) -> MixResult:
        """Hold (N, 4) axis inputs (x, y, z, psi) over the next control period."""
        ...

    def advance(self) -> None:
        """Integrate one control period."""
        ...

    def add_before_step(self, hook: Callable[[], None]) -> None:
        """Call `hook()` before every physics step, after the hooks added before it (external forces,
        rotor faults); a plant without physics bodies refuses it (`ConfigError`)."""
        ...

    def add_monitor(self, monitor: PhysicsMonitor) -> None:
        """Feed `monitor` every control period's physics-rate positions, as `distances` is fed."""
        ...


def make_plant(kind: str, scene: Scene, control_period: float = 0.05, safety_distance: float = 1.5,
               mixer: str = "clip") -> Plant:
    """The plant `kind` for `scene`, stepping `control_period` [s], watching `safety_distance` (2 r_s) [m],
    its rotor forces from the `mixer` mode (`mjdmc.plant.mixer`; the thesis' models only report them)."""
    if kind == "mujoco":
        return Simulation(scene, control_period=control_period, safety_distance=safety_distance, mixer=mixer)
    if kind in PLANTS:
        return ModelPlant(scene, kind, control_period=control_period, safety_distance=safety_distance, mixer=mixer)
    raise ConfigError(f"plant: expected one of {PLANTS}, got {kind!r}")
