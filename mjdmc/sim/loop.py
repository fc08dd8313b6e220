"""The closed loop: observe, compute, apply, advance, record."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from mjdmc.control.base import TeamController
from mjdmc.errors import ConfigError
from mjdmc.plant.state import AgentStates
from mjdmc.sim.plant import Plant


@dataclass
class Trajectory:
    """Per control step samples (T control steps, N agents).

    time (T,) [s]; position, velocity (T, N, 3) [m, m/s]; euler (T, N, 3)
    [rad]; inputs (T, N, 4) axis inputs sent to the mixer; rotor_forces
    (T, N, 4) [N] (on the thesis' models: the mixer's unclipped requests)."""

    time: list = field(default_factory=list)
    position: list = field(default_factory=list)
    velocity: list = field(default_factory=list)
    euler: list = field(default_factory=list)
    inputs: list = field(default_factory=list)
    rotor_forces: list = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


def fly(sim: Plant, controller: TeamController, duration: float,
        on_step: Callable[[float, AgentStates, np.ndarray], None] | None = None) -> Trajectory:
    """Run the closed loop on the plant `sim` for `duration` seconds of simulated time.

    `on_step(time, states, inputs)` is called with each control step's sample (read only)."""
    if not duration > 0:
        raise ConfigError(f"duration: expected a positive number of seconds, got {duration}")
    steps = int(round(duration / sim.control_period))
    log = Trajectory()
    for _ in range(steps):
        states = sim.observe()
        u = controller.compute(sim.time, states)
        mix = sim.apply(u, states)
        log.time.append(sim.time)
        log.position.append(states.position)
        log.velocity.append(states.velocity)
        log.euler.append(states.euler)
        log.inputs.append(u)
        log.rotor_forces.append(mix.forces)
        if on_step is not None:
            on_step(log.time[-1], states, u)
        sim.advance()
    return log
