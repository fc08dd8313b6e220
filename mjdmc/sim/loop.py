"""The closed loop: observe, (estimate,) compute, apply, advance, record.

`control_step` is one control period of it, the one place where a plant is stepped under a
controller: `fly` (a plant and a controller alone) and `mjdmc.flight.Flight` (a scenario's whole run)
both step through it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from mjdmc.control.protocol import StepTelemetry, TeamController, telemetry_of
from mjdmc.errors import ConfigError
from mjdmc.interrupt import check_stop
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

    def append(self, step: StepRecord) -> None:
        self.time.append(step.time)
        self.position.append(step.states.position)
        self.velocity.append(step.states.velocity)
        self.euler.append(step.states.euler)
        self.inputs.append(step.inputs)
        self.rotor_forces.append(step.rotor_forces)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class Override:
    """What a caller commands some agents over one control period, in place of the controller.

    Attributes:
        agents: (A,) team indices (0-based).
        inputs: (A, 4) axis inputs (u_x, u_y [rad/s^2], u_z [N], u_psi [rad/s^2]), mixed as the
            controller's are; with `rotor_forces`, the axis inputs equivalent to them (recorded).
        rotor_forces: (A, 4) rotor forces [N] held on the motors as they are (a plant with rotors);
            None: the mixer's forces of `inputs`.
        out_of_range: how many of the caller's rotor commands lay outside [0, f_max] (they count in
            the plant's `saturated_rotor_commands` instead of the mixer's for these agents).
    """

    agents: np.ndarray
    inputs: np.ndarray
    rotor_forces: np.ndarray | None = None
    out_of_range: int = 0


@dataclass(frozen=True)
class StepRecord:
    """One control period as flown.

    Attributes:
        time: its start [s].
        states: every agent's true state then (the plant's).
        seen: what the controller and the mixer read (`states`, or the sensing's estimate).
        inputs: (N, 4) the axis inputs held over the period.
        rotor_forces: (N, 4) [N] the rotor forces held (the thesis' models: the mixer's requests).
        telemetry: what the controller reported of this step (`mjdmc.control.protocol.telemetry_of`).
    """

    time: float
    states: AgentStates
    seen: AgentStates
    inputs: np.ndarray
    rotor_forces: np.ndarray
    telemetry: StepTelemetry


PERIOD_TOLERANCE = 1e-9  # relative: how close a ratio must be to a whole number


def whole_periods(duration: float, period: float) -> int | None:
    """round(duration / period) when `duration` is that whole number of periods (to rounding), else None."""
    k = round(duration / period)
    return k if abs(k * period - duration) <= PERIOD_TOLERANCE * max(1.0, abs(duration)) else None


def control_periods(duration: float, period: float) -> int:
    """The number of control periods of `duration` [s]; a one-line ConfigError naming `duration` unless it
    is a whole number (>= 1) of periods of `period` [s]."""
    if not duration > 0:
        raise ConfigError(f"duration: expected a positive number of seconds, got {duration}")
    steps = whole_periods(duration, period)
    if not steps:  # never rounded: a run is a whole number of control periods
        raise ConfigError(f"duration: expected a whole number (>= 1) of control periods of {period} s, "
                          f"got {duration}")
    return steps


class StateSource(Protocol):
    """What stands between the plant's true state and the controller (`mjdmc.sim.sensing.StateSensing`)."""

    def estimate(self, time: float, states: AgentStates) -> AgentStates: ...


def control_step(sim: Plant, controller: TeamController, states: AgentStates, seen: AgentStates,
                 override: Override | None = None) -> StepRecord:
    """The controller's inputs from `seen` (the state it reads at `sim.time`), `override`'s in place of
    its own for the agents it names, held on the plant; the plant is not yet advanced."""
    u = controller.compute(sim.time, seen)
    if override is not None and len(override.agents):
        u = np.array(u, dtype=float)
        u[override.agents] = override.inputs
    mix = sim.apply(u, seen)
    forces = mix.forces
    if override is not None and override.rotor_forces is not None and len(override.agents):
        forces = forces.copy()
        forces[override.agents] = override.rotor_forces
        sim.apply_rotor_forces(forces, override.out_of_range - int(mix.saturated[override.agents].sum()))
    return StepRecord(sim.time, states, seen, u, forces, telemetry_of(controller))


def fly(sim: Plant, controller: TeamController, duration: float,
        on_step: Callable[[float, AgentStates, np.ndarray], None] | None = None,
        sensing: StateSource | None = None) -> Trajectory:
    """Run the closed loop on the plant `sim` for `duration` seconds of simulated time.

    `on_step(time, states, inputs)` is called with each control step's sample (read only).  With
    `sensing`, the controller and the mixer get `sensing.estimate(time, states)` instead of the
    plant's state; the trajectory and `on_step` keep the true state.  Each control step starts with
    `mjdmc.interrupt.check_stop()`: a SIGINT or SIGTERM caught meanwhile stops the flight there."""
    steps = control_periods(duration, sim.control_period)
    log = Trajectory()
    for _ in range(steps):
        check_stop()
        states = sim.observe()
        seen = states if sensing is None else sensing.estimate(sim.time, states)
        step = control_step(sim, controller, states, seen)
        log.append(step)
        if on_step is not None:
            on_step(step.time, states, step.inputs)
        sim.advance()
    return log
