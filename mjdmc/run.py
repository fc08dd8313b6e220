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
  (T, N, 4) [N] (on the thesis' models the mixer's unclipped requests);
  `solve_time` (T, N, 4) computation time per agent and axis [s];
  `constraint_active` (T, N, 3) whether x, y, z carried an output
  constraint;
- `scenario.json`: the resolved scenario (after overrides).
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjdmc.control.team import DistributedTeam, build_team
from mjdmc.output import atomic_output_dir, write_json
from mjdmc.plant.scene import SceneConfig, build_scene
from mjdmc.scenario import Scenario, load_scenario
from mjdmc.sim.loop import fly
from mjdmc.sim.metrics import summarise
from mjdmc.sim.plant import Plant, make_plant

__all__ = ["RerunTarget", "RunResult", "load_scenario", "simulate", "write_outputs"]


@dataclass(frozen=True)
class RerunTarget:
    """Where a run is streamed: an .rrd `path`, a viewer to `spawn`, a viewer URL to `connect` to."""

    path: Path | None = None
    spawn: bool = False
    connect: str | None = None


@dataclass
class RunResult:
    """What a run produced."""

    scenario: Scenario
    metrics: dict
    trajectory: dict
    team: DistributedTeam
    simulation: Plant


def simulate(scenario: Scenario, on_step: Callable[[], None] | None = None,
             rerun_path: Path | None = None, rerun: RerunTarget | None = None) -> RunResult:
    """Fly `scenario` on its plant (`scenario.plant`); deterministic for a given scenario.

    `on_step()` after each control step (progress); with `rerun_path` (or a
    `rerun` target), the run is streamed to Rerun while it is simulated."""
    if rerun is None and rerun_path is not None:
        rerun = RerunTarget(path=rerun_path)
    scene = build_scene(SceneConfig(starts=scenario.flown_starts(), obstacles=scenario.obstacles,
                                    timestep=scenario.timestep, safety_radius=scenario.avoidance.safety_radius))
    team = build_team(scene.starts, np.array(scenario.adjacency), scenario.formation, scenario.control,
                      scene.quad, scenario.avoidance, scene.obstacle_centers, scene.obstacle_radii)
    sim = make_plant(scenario.plant, scene, control_period=scenario.control.sample_time,
                     safety_distance=2 * scenario.avoidance.safety_radius)
    recorder = None
    if rerun is not None:
        from mjdmc.recording import RerunRecorder

        recorder = RerunRecorder(scene, team, scenario.avoidance.safety_radius, scenario.control.limits.per_axis,
                                 path=rerun.path, spawn=rerun.spawn, connect=rerun.connect,
                                 ground=sim.has_ground)
    active = []

    def each_step(t, states, inputs):
        active.append(team.constraint_activity())
        if recorder is not None:
            recorder.log_step(t, states, inputs)
        if on_step is not None:
            on_step()

    wall = time.perf_counter()
    trajectory = fly(sim, team, scenario.duration, each_step).arrays()
    wall = time.perf_counter() - wall
    # (T, N, 4) from the agents' logs (N, 4, T)
    trajectory["solve_time"] = np.array([a.log.solve_time for a in team.agents]).transpose(2, 0, 1)
    trajectory["constraint_active"] = np.asarray(active)
    if recorder is not None:
        recorder.close()
    metrics = summarise(scenario.name, trajectory, sim, team, wall)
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
    `mjdmc.plots`) in `folder`, all or nothing."""
    with atomic_output_dir(folder) as tmp:
        write_json(tmp / "metrics.json", result.metrics)
        np.savez_compressed(tmp / "timeseries.npz", **result.trajectory)
        (tmp / "scenario.json").write_text(json.dumps(_jsonable(result.scenario), indent=2) + "\n")
        if plots:
            write_run_figures(tmp, result)


def write_run_figures(folder: Path, result: RunResult) -> list[Path]:
    """The thesis' figure set of a run (`mjdmc.plots`) in `folder`."""
    from mjdmc.plots import write_figures

    scenario, scene = result.scenario, result.simulation.scene
    return write_figures(folder, result.trajectory, scenario.avoidance.safety_radius,
                         scenario.control.limits.per_axis, scene.obstacle_centers, scene.obstacle_radii,
                         scenario.name)
