"""Run a scenario on its plant and write its outputs (the Python API behind `mjdmc run`).

    from mjdmc.run import load_scenario, simulate
    result = simulate(load_scenario("scenarios/thesis/case2.toml"))
    result.metrics["min_pair_distance_m"]

Outputs of `write_outputs(folder, result)` (written atomically):
- `metrics.json`: the run's metrics (`mjdmc.sim.metrics.summarise`);
- `timeseries.npz`: one row per control step (T steps, N agents):
  `time` (T,) [s]; `position`, `velocity` (T, N, 3) [m, m/s] and `euler`
  (T, N, 3) [rad] from the plant (MuJoCo, or the thesis' model the
  scenario's `plant` names); `inputs` (T, N, 4) axis commands sent to the
  mixer (u_x, u_y [rad/s^2], u_z [N], u_psi [rad/s^2]); `rotor_forces`
  (T, N, 4) [N] (on the thesis' models the mixer's unclipped requests); from the
  controller's telemetry (`mjdmc.control.protocol`; NaN / False where a
  controller reports nothing): `solve_time` (T, N, 4) computation time per
  agent and axis [s], `constraint_active` (T, N, 3) whether x, y, z carried
  an output constraint, `desired` (T, N, 4) the desired (x, y, z, psi);
- `scenario.json`: the resolved scenario (after overrides).
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlparse

import numpy as np

from mjdmc.control.protocol import COUNTERS, StepTelemetry, TeamController, controller_factory, telemetry_of
from mjdmc.errors import ConfigError, MjdmcError
from mjdmc.output import atomic_output_dir, write_json
from mjdmc.plant.scene import SceneConfig, build_scene
from mjdmc.scenario import Scenario, load_scenario
from mjdmc.sim.loop import fly
from mjdmc.sim.metrics import summarise
from mjdmc.sim.plant import Plant, make_plant

__all__ = ["RerunTarget", "RunResult", "check_connect_url", "load_scenario", "simulate", "write_outputs"]


@dataclass(frozen=True)
class RerunTarget:
    """Where a run is streamed: an .rrd `path`, a viewer to `spawn`, a viewer URL to `connect` to."""

    path: Path | None = None
    spawn: bool = False
    connect: str | None = None

    def __post_init__(self) -> None:
        if self.connect is not None:
            check_connect_url(self.connect)


def check_connect_url(url: str) -> str:
    """`url` is a well-formed Rerun gRPC URL with a valid port (whether a viewer listens is checked
    when the recording starts); else a one-line ConfigError."""
    expected = "a Rerun URL like rerun+http://127.0.0.1:9876/proxy"
    try:
        parsed = urlparse(url)
        port = parsed.port
    except (TypeError, ValueError, AttributeError) as err:  # a bad IPv6 host, port out of range or not a number
        raise ConfigError(f"--connect: expected {expected}, got {url!r} ({err})") from None
    if parsed.scheme not in ("rerun", "rerun+http", "rerun+https") or not parsed.hostname:
        raise ConfigError(f"--connect: expected {expected}, got {url!r}")
    if port == 0:
        raise ConfigError(f"--connect: expected a port in 1..65535, got {url!r}")
    return url


@dataclass
class RunResult:
    """What a run produced."""

    scenario: Scenario
    metrics: dict
    trajectory: dict
    team: TeamController
    simulation: Plant


class TelemetryLog:
    """The controller's telemetry of every control step, as the time series of `timeseries.npz`."""

    def __init__(self, n_agents: int):
        self.n = n_agents
        self.solve_time: list[np.ndarray] = []
        self.constraint_active: list[np.ndarray] = []
        self.desired: list[np.ndarray] = []
        self.totals = {name: 0 for name in COUNTERS}
        self.reported = set()

    def append(self, report: StepTelemetry) -> None:
        n = self.n
        self.solve_time.append(np.full((n, 4), np.nan) if report.solve_time is None else np.array(report.solve_time))
        self.constraint_active.append(np.zeros((n, 3), bool) if report.constraint_active is None
                                      else np.array(report.constraint_active))
        self.desired.append(np.full((n, 4), np.nan) if report.desired is None else np.array(report.desired))
        for name, values in (report.counters or {}).items():
            self.totals[name] += int(np.sum(values))
            self.reported.add(name)

    def arrays(self) -> dict[str, np.ndarray]:
        n = self.n
        return {"solve_time": np.asarray(self.solve_time).reshape(-1, n, 4),
                "constraint_active": np.asarray(self.constraint_active).reshape(-1, n, 3),
                "desired": np.asarray(self.desired).reshape(-1, n, 4)}

    def counters(self) -> dict[str, int | None]:
        """Run totals of the controller's counters (None: the controller does not count it)."""
        return {name: (self.totals[name] if name in self.reported else None) for name in COUNTERS}


def formation_slots(scenario: Scenario, starts: np.ndarray) -> np.ndarray:
    """(N, 3) where the formation would form if the team's centre stayed at the start centroid [m]
    (the formation is leaderless: slots are relative to the team's centre)."""
    n = len(starts)
    offsets = scenario.formation.slot_offsets(n)
    xy = offsets - offsets.mean(axis=0) + np.asarray(starts)[:, :2].mean(axis=0)
    return np.column_stack([xy, scenario.formation.altitudes(n)])


def simulate(scenario: Scenario, on_step: Callable[[], None] | None = None,
             rerun_path: Path | None = None, rerun: RerunTarget | None = None,
             controller: TeamController | None = None) -> RunResult:
    """Fly `scenario` on its plant (`scenario.plant`); deterministic for a given scenario.

    `on_step()` after each control step (progress); with `rerun_path` (or a
    `rerun` target), the run is streamed to Rerun while it is simulated.
    The team is the registered controller `scenario.controller` (default: the
    DMC team), or `controller` when given (any `TeamController`)."""
    if not isinstance(scenario, Scenario):
        raise ConfigError(f"simulate: expected a Scenario, got {type(scenario).__name__} {scenario!r:.60}; "
                          f"read a scenario file with mjdmc.run.load_scenario(path)")
    if rerun is None and rerun_path is not None:
        rerun = RerunTarget(path=rerun_path)
    scene = build_scene(SceneConfig(starts=scenario.flown_starts(), obstacles=scenario.obstacles,
                                    timestep=scenario.timestep, safety_radius=scenario.avoidance.safety_radius))
    team = controller if controller is not None else controller_factory(scenario.controller)(scenario, scene)
    sim = make_plant(scenario.plant, scene, control_period=scenario.control.sample_time,
                     safety_distance=2 * scenario.avoidance.safety_radius)
    recorder = None
    if rerun is not None:
        from mjdmc.recording import RerunRecorder

        recorder = RerunRecorder(scene, formation_slots(scenario, scene.starts), scenario.avoidance.safety_radius,
                                 scenario.control.limits.per_axis, path=rerun.path, spawn=rerun.spawn,
                                 connect=rerun.connect, ground=sim.has_ground)
    telemetry = TelemetryLog(scene.n_agents)

    def each_step(t, states, inputs):
        report = telemetry_of(team)
        telemetry.append(report)
        if recorder is not None:
            recorder.log_step(t, states, inputs, report)
        if on_step is not None:
            on_step()

    wall = time.perf_counter()
    trajectory = fly(sim, team, scenario.duration, each_step).arrays()
    wall = time.perf_counter() - wall
    trajectory.update(telemetry.arrays())
    if recorder is not None:
        recorder.close()
    n = scene.n_agents
    metrics = summarise(scenario.name, trajectory, sim, scenario.formation.slot_offsets(n),
                        scenario.formation.altitudes(n), wall, telemetry.counters())
    metrics["controller"] = scenario.controller
    metrics["seed"] = scenario.seed
    metrics["start_jitter_m"] = scenario.start_jitter
    return RunResult(scenario, metrics, trajectory, team, sim)


def _jsonable(obj):
    if dataclasses.is_dataclass(obj):
        return {k: _jsonable(v) for k, v in dataclasses.asdict(obj).items()}
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_outputs(folder: Path, result: RunResult, plots: bool = False) -> None:
    """metrics.json, timeseries.npz, scenario.json (and with `plots` the figures of
    `mjdmc.plots`) in `folder`, all or nothing (`mjdmc.output.atomic_output_dir`: an
    existing `folder` is replaced only if it is an earlier mjdmc output)."""
    with atomic_output_dir(folder) as tmp:
        write_output_files(tmp, result, plots)


def write_output_files(folder: Path, result: RunResult, plots: bool = False) -> None:
    """The files of `write_outputs` in an existing (staged) `folder`; a failure to write is an MjdmcError."""
    try:
        write_json(folder / "metrics.json", result.metrics)
        np.savez_compressed(folder / "timeseries.npz", **result.trajectory)
        (folder / "scenario.json").write_text(json.dumps(_jsonable(result.scenario), indent=2) + "\n")
        if plots:
            write_run_figures(folder, result)
    except OSError as err:
        raise MjdmcError(f"outputs: could not write {err.filename or folder} ({err.strerror or err})") from None


def write_run_figures(folder: Path, result: RunResult) -> list[Path]:
    """The thesis' figure set of a run (`mjdmc.plots`) in `folder`."""
    from mjdmc.plots import write_figures

    scenario, scene = result.scenario, result.simulation.scene
    return write_figures(folder, result.trajectory, scenario.avoidance.safety_radius,
                         scenario.control.limits.per_axis, scene.obstacle_centers, scene.obstacle_radii,
                         scenario.name)
