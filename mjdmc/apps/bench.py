"""Benchmark harness (`mjdmc bench`, `tools/bench.py`): solver, controller and closed-loop speed.

On the generated rings of N agents with avoidance on (`mjdmc.apps.bench_scene`:
"crowded", the thesis' Case 2, constraints active; "spread", none active) and
the antipodal swap flown by the separating rule ("swap", constraints active),
at 240 Hz physics and at the scenarios' 500 Hz (2 ms), one process, one core:

(a) per-axis solve time: every axis problem of the closed loop with the
    default solver (median, p99); and the axis problems with an active output
    constraint (the only ones that can reach a QP solver), recorded in a run
    of the same scene through the team's problem hook and replayed one by one
    through the kernel (`solve_moves`) with every installed qpsolvers backend,
    in the same run;
(b) per-agent control step time (all four axes, avoidance included);
(c) the closed loop's real-time factor (simulated / wall time of `fly`:
    observe, control, mix, physics with the contact and distance monitors);
(d) MuJoCo alone stepping the same scene under constant hover thrust
    (`mj_step` only);
(e) the cost ratio, closed-loop wall time / MuJoCo-only wall time.

Medians over `repeats` runs of `duration` simulated seconds.  The results go
to a JSON file and, as a Markdown table, between the markers in BENCHMARKS.md.
"""

from __future__ import annotations

import dataclasses
import gc
import os
import platform
import statistics
import time
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np
import qpsolvers

from mjdmc.apps.bench_scene import SCENES, SWAP, ring_scenario
from mjdmc.control.optimization.kernel import COMPILED, KernelSettings, ProblemSlot, check_route, solve_moves
from mjdmc.errors import ConfigError
from mjdmc.plant.rotors import ThrustAxes
from mjdmc.plant.scene import Scene, SceneConfig, build_scene

MARK_BEGIN, MARK_END = "<!-- bench:begin -->", "<!-- bench:end -->"  # `markers("bench")`


@dataclass(frozen=True)
class BenchConfig:
    """What to measure: team sizes, physics rates [s], simulated seconds per run, repeats.

    Attributes:
        large_agents: the swap's team sizes beyond `agents`, at the first physics rate only.
        routes: two routes of the per-axis problems (`control.solver`) flown side by side on the crowded
            ring, alternating, at the team sizes `route_agents` (none: no such table).
    """

    agents: tuple[int, ...] = (4, 16, 64)
    timesteps: tuple[float, ...] = (1 / 240, 0.002)
    scenes: tuple[str, ...] = SCENES
    duration: float = 10.0
    repeats: int = 3
    solver_agents: int = 16  # team size whose constrained problems are replayed per solver (else the first)
    coupled_agents: int = 16  # team size of the swap whose coupled problems are replayed per route (else the first)
    solver: str | None = None  # the route of every problem of every closed loop (None: the scenes' own, compiled)
    large_agents: tuple[int, ...] = (128, 256)
    routes: tuple[str, ...] = ("proxqp", COMPILED)
    route_agents: tuple[int, ...] = (16, 64)

    def validate(self) -> None:
        if not self.agents or any(n < 3 for n in (*self.agents, *self.large_agents, *self.route_agents)):
            raise ConfigError(f"bench.agents: expected team sizes >= 3, got {self.agents}")
        if not self.duration > 0:
            raise ConfigError(f"bench.duration: expected a positive number of seconds, got {self.duration}")
        if not self.scenes or any(s not in SCENES for s in self.scenes):
            raise ConfigError(f"bench.scene: expected some of {sorted(SCENES)}, got {self.scenes}")
        if self.repeats < 1:
            raise ConfigError(f"bench.repeats: expected a positive integer, got {self.repeats}")
        for route in (self.solver, *self.routes) if self.solver is not None else self.routes:
            check_route(route, "bench.solver", KernelSettings())


QUICK = BenchConfig(agents=(4, 16, 64), timesteps=(1 / 240,), duration=2.0, repeats=1, solver_agents=4,
                    large_agents=(), route_agents=(16,))
SOLVER_SCENE = "crowded"  # the scene whose constrained problems are replayed per solver


def machine() -> dict:
    return {"machine": platform.machine(), "processor": _cpu_name(), "cores": os.cpu_count(),
            "python": platform.python_version(), "mujoco": mujoco.__version__, "numpy": np.__version__}


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def mujoco_only(n: int, timestep: float, duration: float, scene: str = "crowded", built: Scene | None = None) -> float:
    """Wall time [s] of `mj_step` alone (with the rotors' thrust axes, `mjdmc.plant.rotors`, and no sensors, as
    `mjdmc.sim.stepping.Simulation` steps it) on the scene of n quads under hover thrust: `built` (a closed
    loop's scene, stepped from its start on fresh data), else one built here."""
    if built is None:
        scenario = ring_scenario(n, timestep, duration, scene)
        built = build_scene(SceneConfig(starts=scenario.starts, timestep=timestep))
    else:
        built = dataclasses.replace(built, data=mujoco.MjData(built.model))
    scene = built
    model, data = scene.model, scene.data
    hover = scene.quad.mass * scene.quad.gravity / 4
    data.ctrl[scene.actuator_ids.reshape(-1)] = hover
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)  # as `Simulation` steps it
    thrust_axes = ThrustAxes(scene)
    steps = int(round(duration / timestep))
    tic = time.perf_counter()
    for _ in range(steps):
        thrust_axes.update()
        mujoco.mj_step(model, data)
    return time.perf_counter() - tic


def closed_loop(n: int, timestep: float, duration: float, scene: str = "crowded", solver: str | None = None,
                per_axis: str | None = None):
    """One closed-loop run: (wall time of the loop [s], per-axis samples [s], per-agent step samples [s],
    metrics, the scene it flew in); `solver` replaces the scene's route of every problem, `per_axis` that of
    the per-axis ones."""
    from mjdmc.run import simulate

    scenario = ring_scenario(n, timestep, duration, scene)
    if solver is not None:
        scenario = replace(scenario, control=replace(scenario.control, solver=solver, coupled_solver=solver))
    if per_axis is not None:
        scenario = replace(scenario, control=replace(scenario.control, solver=per_axis))
    result = simulate(scenario)
    axis = result.trajectory["solve_time"]  # (T, N, 4)
    result.metrics["constrained_share"] = float(result.trajectory["constraint_active"].any(axis=2).mean())
    return (result.metrics["wall_time_s"], axis.reshape(-1), axis.sum(axis=2).reshape(-1), result.metrics,
            result.simulation.scene)


def record_constrained(n: int, timestep: float, duration: float, scene: str = "crowded") -> list:
    """The problems with an active output constraint of one run, in order, one at a time: (slot key
    (agent, slot), the problem as a batch of one), recorded through the DMC team's problem hook."""
    from mjdmc.control.multiagent.team import dmc_controller
    from mjdmc.run import simulate

    scenario = ring_scenario(n, timestep, duration, scene)
    recorded = []

    def record(group, agents):
        for p in range(group.batch.size):
            recorded.append(((int(agents[group.agent[p]]), int(group.slot[p])), group.batch.take([p])))

    simulate(scenario, controller=lambda flown, built, links: dmc_controller(flown, built, links, problem_hook=record))
    return recorded


def record_coupled(n: int, timestep: float, duration: float) -> list:
    """The coupled x-y-z problems of the separating rule's swap, recorded as `record_constrained` does,
    each cut to its own rows (padded with inactive ones to `row_capacity`, as the NumPy kernel poses it)."""
    from mjdmc.control.dmc.problems import COUPLED, row_capacity
    from mjdmc.control.optimization.problem import Rows

    problems = []
    for key, batch in record_constrained(n, timestep, duration, SWAP):
        if key[1] != COUPLED:
            continue
        rows = batch.rows
        finite = np.flatnonzero((np.isfinite(rows.low) | np.isfinite(rows.high))[0])
        keep = row_capacity(finite[-1] + 1 if len(finite) else 1)
        cut = Rows(rows.matrix[:, :keep], rows.low[:, :keep], rows.high[:, :keep])
        problems.append((key, replace(batch, rows=cut)))
    return problems


def coupled_table(problems: list, n: int, timestep: float) -> dict:
    """Replay the coupled problems one at a time by each route: the compiled kernel, and the NumPy kernel
    with DAQP and with ProxSuite (same problems, same order)."""
    from mjdmc.control.dmc.config import DmcConfig
    from mjdmc.control.optimization.compiled import solve_moves_compiled

    cfg = DmcConfig()
    table = {"agents": n, "timestep_s": timestep, "problems": len(problems), "default": cfg.coupled_route,
             "by_route": {}}
    settings = cfg.kernel
    times = []
    for _, batch in problems:
        tic = time.perf_counter()
        solve_moves_compiled(batch, settings)
        times.append(time.perf_counter() - tic)
    table["by_route"][COMPILED] = _stats(np.array(times))
    for solver in ("daqp", "proxqp"):
        table["by_route"][solver] = _stats(replay(problems, solver, cfg))
    return table


def replay(problems: list, solver: str, cfg) -> np.ndarray:
    """Time [s] of each recorded constrained problem solved by the kernel with a fresh problem slot
    per (agent, slot) using `solver`, in the recorded order."""
    slots, times = {}, []
    settings = cfg.kernel
    for key, batch in problems:
        slot = slots.get(key)
        if slot is None:
            slot = slots[key] = ProblemSlot(solver)
        tic = time.perf_counter()
        solve_moves(batch, [slot], settings)
        times.append(time.perf_counter() - tic)
    return np.array(times)


def _stats(samples: np.ndarray) -> dict:
    us = np.asarray(samples) * 1e6
    if us.size == 0:
        return {"median_us": None, "p99_us": None, "count": 0}
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)), "count": int(us.size)}


def run_bench(config: BenchConfig = BenchConfig(), progress=print) -> dict:
    """Measure everything in `config`; returns the JSON-ready results."""
    config.validate()
    results = {"machine": machine(), "config": {"agents": list(config.agents), "timesteps": list(config.timesteps),
                                                "duration_s": config.duration, "repeats": config.repeats,
                                                "solver": config.solver},
               "loops": [], "solvers": {}}
    solver_agents = config.solver_agents if config.solver_agents in config.agents else config.agents[0]
    coupled_agents = config.coupled_agents if config.coupled_agents in config.agents else config.agents[0]
    runs = [(s, t, n) for s in config.scenes for t in config.timesteps for n in config.agents]
    if SWAP in config.scenes:
        runs += [(SWAP, config.timesteps[0], n) for n in config.large_agents if n not in config.agents]
    for scene, timestep, n in runs:
        walls, mj = [], []
        for r in range(config.repeats):
            record = (r == 0 and n == solver_agents and timestep == config.timesteps[0]
                      and scene == SOLVER_SCENE)
            gc.collect()  # every run starts from a collected heap (no earlier run's objects left to scan)
            wall, axis, agent, metrics, built = closed_loop(n, timestep, config.duration, scene, config.solver)
            walls.append(wall)
            mj.append(mujoco_only(n, timestep, config.duration, scene, built=built))
            if record:
                results["solvers"] = solver_table(record_constrained(n, timestep, config.duration, scene), n, timestep)
            if r == 0 and n == coupled_agents and timestep == config.timesteps[0] and scene == SWAP:
                results["coupled"] = coupled_table(record_coupled(n, timestep, config.duration), n, timestep)
        loop = statistics.median(walls)
        bare = statistics.median(mj)
        row = {"scene": scene, "agents": n, "timestep_s": timestep, "physics_hz": round(1 / timestep),
               "constrained_share": metrics["constrained_share"],
               "closed_loop_wall_s": loop, "closed_loop_rtf": config.duration / loop,
               "mujoco_only_wall_s": bare, "mujoco_only_rtf": config.duration / bare, "cost_ratio": loop / bare,
               "axis_solve": _stats(axis), "agent_step": _stats(agent),
               "softened_problems": metrics["softened_problems"], "qp_failures": metrics["qp_failures"],
               "min_pair_distance_m": metrics["min_pair_distance_m"], "walls_s": walls, "mujoco_walls_s": mj}
        results["loops"].append(row)
        progress(f"{scene:8s} N={n:3d} {row['physics_hz']:3d} Hz: closed loop {row['closed_loop_rtf']:7.1f}x real time, "
                 f"MuJoCo alone {row['mujoco_only_rtf']:7.1f}x, ratio {row['cost_ratio']:5.2f}, "
                 f"axis median {row['axis_solve']['median_us']:.1f} us")
    if SOLVER_SCENE in config.scenes and len(config.routes) == 2:
        results["routes"] = [routes_row(n, config.timesteps[0], config.duration, config.repeats, config.routes,
                                        progress) for n in config.route_agents]
    return results


def routes_row(n: int, timestep: float, duration: float, repeats: int, routes: tuple[str, str], progress=print) -> dict:
    """The crowded ring of n agents flown on two routes of the per-axis problems and by MuJoCo alone, taking
    turns `repeats` times (so that the machine's load falls on each alike): median walls, the ratios, and the
    outcomes of the first run of each (their trajectories part at rounding level)."""
    walls = {route: [] for route in routes}
    outcome = {}
    mj = []
    for _ in range(repeats):
        for route in routes:
            gc.collect()
            wall, axis, _, metrics, built = closed_loop(n, timestep, duration, SOLVER_SCENE, per_axis=route)
            walls[route].append(wall)
            outcome.setdefault(route, {"min_pair_distance_m": metrics["min_pair_distance_m"],
                                       "softened_problems": metrics["softened_problems"],
                                       "axis_solve": _stats(axis)})
        mj.append(mujoco_only(n, timestep, duration, SOLVER_SCENE, built=built))
    bare = statistics.median(mj)
    row = {"agents": n, "timestep_s": timestep, "physics_hz": round(1 / timestep), "routes": list(routes),
           "mujoco_only_wall_s": bare, "by_route": {}}
    for route in routes:
        wall = statistics.median(walls[route])
        row["by_route"][route] = {"wall_s": wall, "rtf": duration / wall, "cost_ratio": wall / bare,
                                  "walls_s": walls[route], **outcome[route]}
    a, b = (row["by_route"][r]["wall_s"] for r in routes)
    row["ratio"] = b / a
    progress(f"routes  N={n:3d}: {routes[0]} {duration / a:.1f}x, {routes[1]} {duration / b:.1f}x real time "
             f"({routes[1]} / {routes[0]} wall {b / a:.2f}), MuJoCo alone {duration / bare:.1f}x")
    return row


def solver_table(problems: list, n: int, timestep: float) -> dict:
    """Replay the constrained problems through every installed backend (same problems, same order)."""
    from mjdmc.control.dmc.config import DmcConfig

    from mjdmc.control.optimization.compiled import solve_moves_compiled

    cfg = DmcConfig()
    table = {"agents": n, "timestep_s": timestep, "problems": len(problems), "default": cfg.axis_route, "by_solver": {}}
    times = []
    for _, batch in problems:  # the compiled kernel (ours), one problem at a time
        tic = time.perf_counter()
        solve_moves_compiled(batch, cfg.kernel)
        times.append(time.perf_counter() - tic)
    table["by_solver"][COMPILED] = {**_stats(np.array(times)), "warnings": 0}
    for solver in sorted(qpsolvers.available_solvers):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                times = replay(problems, solver, cfg)
                table["by_solver"][solver] = _stats(times)
            except Exception as err:  # a backend that cannot solve these problems is reported, not hidden
                table["by_solver"][solver] = {"error": f"{type(err).__name__}: {err}".splitlines()[0][:200]}
        table["by_solver"][solver]["warnings"] = len(caught)
    return table


def markdown(results: dict, command: str) -> str:
    """The BENCHMARKS.md section for `results`."""
    m = results["machine"]
    lines = [MARK_BEGIN, "", f"Command: `{command}`", "",
             f"Machine: {m['processor']}, {m['cores']} cores (one used), {m['machine']}, Python {m['python']}, "
             f"MuJoCo {m['mujoco']}, NumPy {m['numpy']}. {results['config']['duration_s']:g} s simulated per run, "
             f"median of {results['config']['repeats']}, the closed loop and MuJoCo alone taking turns; route of the "
             f"problems: {results['config'].get('solver') or 'the scenes’ own (the compiled kernel, per-axis and coupled)'}.", "",
             "| scene | N | physics | closed loop [× real time] | MuJoCo alone [× real time] | cost ratio loop / MuJoCo | "
             "agent-steps constrained | axis solve median / p99 [µs] | agent step median / p99 [µs] | "
             "softened / QP failures |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results["loops"]:
        a, s = r["axis_solve"], r["agent_step"]
        lines.append(f"| {r['scene']} | {r['agents']} | {r['physics_hz']} Hz | {r['closed_loop_rtf']:.1f} | "
                     f"{r['mujoco_only_rtf']:.1f} | {r['cost_ratio']:.2f} | {100 * r['constrained_share']:.0f} % "
                     f"| {a['median_us']:.1f} / {a['p99_us']:.0f} | "
                     f"{s['median_us']:.1f} / {s['p99_us']:.0f} | {r['softened_problems']} / {r['qp_failures']} |")
    sv = results.get("solvers")
    if sv and sv.get("by_solver"):
        lines += ["", f"Axis problems with an active output constraint, recorded in the {SOLVER_SCENE} "
                      f"N = {sv['agents']} closed loop ({sv['problems']} problems) and replayed through the kernel with each "
                      f"installed qpsolvers backend, and by the compiled kernel (`compiled`, ours: "
                      "`mjdmc.control.optimization.compiled`, the same barrier method with its own QP and LP). "
                      f"The default is `{sv['default']}`; `proxqp` is the NumPy kernel with our persistent ProxSuite "
                      "QP behind the verified active-set guess and the working set (`mjdmc.control.optimization.qp_backend`); "
                      "the other backends get every QP through `qpsolvers.solve_qp`. Warnings = solver warnings "
                      "(inaccurate or iteration-limited solves).", "",
                  "| solver | median [µs] | p99 [µs] | vs default (median) | warnings |", "|---|---|---|---|---|"]
        lines += _timing_rows(sv["by_solver"], sv["default"], with_warnings=True)
    cp = results.get("coupled")
    if cp and cp.get("by_route"):
        lines += ["", f"The separating rule's coupled x-y-z problems (6 variables, the pair, obstacle and tilt rows), "
                      f"recorded in the swap N = {cp['agents']} closed loop ({cp['problems']} problems, one QP per "
                      "agent and step) and replayed one at a time by each route: the compiled kernel (the default, "
                      "`mjdmc.control.optimization.compiled`) and the NumPy kernel with DAQP and with ProxSuite "
                      "(`control.coupled_solver`).", "",
                  "| route | median [µs] | p99 [µs] | vs default (median) |", "|---|---|---|---|"]
        lines += _timing_rows(cp["by_route"], cp["default"], with_warnings=False)
    rt = results.get("routes")
    if rt:
        a, b = rt[0]["routes"]
        lines += ["", f"The per-axis problems' routes side by side (`control.solver = \"{a}\"` and `\"{b}\"`): the "
                      f"{SOLVER_SCENE} ring flown on each and by MuJoCo alone, taking turns, median of "
                      f"{results['config']['repeats']}; closest pair and softened problems of each route's first "
                      "run (the routes reach the same optima to the kernel's tolerance, docs/routes.md; a flight amplifies "
                      "what parts them, so the closest pairs can differ).", "",
                  f"| N | physics | {a} [× real time] | {b} [× real time] | wall {b} / {a} | cost ratio {a} / {b} "
                  f"| axis solve median {a} / {b} [µs] | closest pair {a} / {b} [m] | softened {a} / {b} |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in rt:
            x, y = r["by_route"][a], r["by_route"][b]
            lines.append(f"| {r['agents']} | {r['physics_hz']} Hz | {x['rtf']:.1f} | {y['rtf']:.1f} | {r['ratio']:.2f} | "
                         f"{x['cost_ratio']:.2f} / {y['cost_ratio']:.2f} | {x['axis_solve']['median_us']:.1f} / "
                         f"{y['axis_solve']['median_us']:.1f} | {x['min_pair_distance_m']:.3f} / "
                         f"{y['min_pair_distance_m']:.3f} | {x['softened_problems']} / {y['softened_problems']} |")
    lines += ["", MARK_END]
    return "\n".join(lines)


def _timing_rows(by_name: dict, default: str, with_warnings: bool) -> list[str]:
    """Markdown rows (name, median, p99, ratio to `default`[, warnings]) of per-problem timings."""
    base = by_name.get(default, {}).get("median_us")
    lines = []
    for name, st in by_name.items():
        tail = f" {st.get('warnings', 0)} |" if with_warnings else ""
        if "error" in st or not st.get("count"):
            lines.append(f"| {name} | failed: {st.get('error', 'no problems')} | | |" + (" |" if with_warnings else ""))
        else:
            ratio = f"{st['median_us'] / base:.3g}×" if base else "—"
            lines.append(f"| {name} | {st['median_us']:.0f} | {st['p99_us']:.0f} | {ratio} |{tail}")
    return lines


def markers(name: str = "bench") -> tuple[str, str]:
    """The markers around the section `name` of BENCHMARKS.md (`bench`: `mjdmc bench`'s; the tools of
    `make bench` write theirs)."""
    return f"<!-- {name}:begin -->", f"<!-- {name}:end -->"


def update_markdown(path: Path, section: str, name: str = "bench",
                    heading: str = "Closed loop, controller and solvers (`mjdmc bench`)") -> None:
    """Replace the text between the markers of `name` in `path` (`section` starts and ends with them);
    append it under `heading` if absent."""
    begin, end = markers(name)
    text = path.read_text() if path.exists() else "# Benchmarks\n"
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        tail = rest.split(end, 1)[1]
        text = head + section + tail
    else:
        text = text.rstrip("\n") + f"\n\n## {heading}\n\n" + section + "\n"
    path.write_text(text)


def with_overrides(config: BenchConfig, agents=None, duration=None, repeats=None, scenes=None,
                   solver=None) -> BenchConfig:
    changes = {k: v for k, v in (("agents", tuple(agents) if agents else None), ("duration", duration),
                                 ("repeats", repeats), ("scenes", tuple(scenes) if scenes else None),
                                 ("solver", solver)) if v is not None}
    if agents:  # exactly these team sizes: no larger swaps, the routes' table only at those of them
        changes.update(large_agents=(), route_agents=tuple(n for n in config.route_agents if n in agents))
    return replace(config, **changes)
