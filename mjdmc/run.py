"""Fly a scenario on its plant (the Python API behind `mjdmc run`).

    from mjdmc.run import load_scenario, simulate
    result = simulate(load_scenario("thesis/case2"))
    result.metrics["min_pair_distance_m"]

A run's result: `metrics` (`mjdmc.sim.metrics.summarise`) and `trajectory`,
one row per control step (T steps, N agents), the arrays of `timeseries.npz`
(`mjdmc.apps.run_files`):
  `time` (T,) [s]; `position`, `velocity` (T, N, 3) [m, m/s] and `euler`
  (T, N, 3) [rad] from the plant (MuJoCo, or the thesis' model the
  scenario's `plant` names); `inputs` (T, N, 4) axis commands sent to the
  mixer (u_x, u_y [rad/s^2], u_z [N], u_psi [rad/s^2]); `rotor_forces`
  (T, N, 4) [N] (on the thesis' models the mixer's unclipped requests); from the
  controller's telemetry (`mjdmc.control.protocol`; NaN / False where a
  controller reports nothing): `solve_time` (T, N, 4) computation time per
  agent and axis [s], `constraint_active` (T, N, 3) whether x, y, z carried
  an output constraint, `desired` (T, N, 4) the desired (x, y, z, psi); with `[sensing]`
  (`mjdmc.sim.sensing`), what the controller flew on: `estimated_position`,
  `estimated_velocity`, `estimated_euler` (T, N, 3).  The sensors, radio, faults and air of
  `mjdmc.realism` add their metrics (estimation error, messages, faults, landings, safety among
  the agents still flying).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from mjdmc.errors import ConfigError
from mjdmc.flight import Flight, RunObserver, RunResult, TelemetryLog

if TYPE_CHECKING:  # imported where they are used, so that `import mjdmc.run` stays light
    from mjdmc.control.protocol import TeamController
    from mjdmc.scenario import Scenario

__all__ = ["RunObserver", "RunResult", "TelemetryLog", "formation_slots", "load_scenario", "simulate"]


def __getattr__(name: str):
    if name in ("load_scenario", "Scenario"):
        from mjdmc import scenario

        return getattr(scenario, name)
    raise AttributeError(f"module 'mjdmc.run' has no attribute {name!r}")


def formation_slots(scenario: Scenario, starts: np.ndarray) -> np.ndarray:
    """(N, 3) where the formation would form if the team's centre stayed at the start centroid [m]
    (the formation is leaderless: slots are relative to the team's centre)."""
    n = len(starts)
    offsets = scenario.formation.slot_offsets(n)
    xy = offsets - offsets.mean(axis=0) + np.asarray(starts)[:, :2].mean(axis=0)
    return np.column_stack([xy, scenario.formation.altitudes(n)])


def simulate(scenario: Scenario, on_step: Callable[[], None] | None = None, controller: TeamController | None = None,
             observers: Sequence[RunObserver] = ()) -> RunResult:
    """Fly `scenario` on its plant (`scenario.plant`); deterministic for a given scenario.

    `on_step()` after each control step (progress); `observers` watch the run as it is simulated
    (e.g. a Rerun recording, `mjdmc.apps.recording.RerunObserver`).  The team is the registered
    controller `scenario.controller` (default: the DMC team), or `controller` when given (any
    `TeamController`, or a factory as `mjdmc.flight.Flight` takes it)."""
    from mjdmc.scenario import Scenario

    if not isinstance(scenario, Scenario):
        raise ConfigError(f"simulate: expected a Scenario, got {type(scenario).__name__} {scenario!r:.60}; "
                          f"read a scenario file with mjdmc.run.load_scenario(path)")
    flight = Flight(scenario, controller, observers)
    flight.reset()
    while not flight.done:
        flight.step()
        if on_step is not None:
            on_step()
    return flight.result()
