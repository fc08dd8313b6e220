"""`mjdmc reproduce`: fly every thesis scenario and compare with the thesis' numbers.

    mjdmc reproduce --out out/reproduction --jobs 2 --doc docs/reproduction.md

Runs `scenarios/thesis/*.toml` (or `--only NAME ...`), one process per
scenario, each writing its outputs and figures (`mjdmc run --plots`) to
`OUT/runs/<name>/`; then `OUT/REPORT.md` with Table 6.2 beside ours, the
safety results beside the thesis' quoted values, the figures, and the cause
of every difference.  `OUT` is written completely or not at all.  With
`--doc`, the same report is also written there with two figures per
scenario copied next to it (`docs/reproduction/<name>/`) and the metrics
beside it (`docs/reproduction.json`).

Thesis values (`THESIS`): Table 6.2 (consensus time, per-axis computation
time) and the values quoted in the text of Chapter 6; `None` where the
thesis gives none.  Our consensus time is defined in `mjdmc.sim.metrics`.
"""

from __future__ import annotations

import json
import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from mjdmc.errors import ConfigError, MjdmcError
from mjdmc.output import atomic_output_dir
from mjdmc.resources import scenarios_dir

THESIS_DIR = scenarios_dir() / "thesis"
CONSENSUS_MATCH = 0.10  # relative difference [-] within which a consensus time counts as reproduced
DOC_FIGURES = ("trajectories_2d", "distances")
PERTURBED_RUNS = 2  # runs per scenario with jittered starts (seeds 1, 2, ...)
GRAPH_STUDIES = {"case2_spanning_tree", "case2_strongly_connected", "case2_5agents_a", "case2_5agents_b"}
START_JITTER = 0.001  # [m] standard deviation of their x-y start offsets


@dataclass(frozen=True)
class ThesisValues:
    """What the thesis reports for one study (None: not reported).

    consensus_s: Table 6.2 [s]; solve_ms: Table 6.2 per axis x, y, z, psi [ms];
    min_pair_m / min_obstacle_m: closest distance quoted in the text [m];
    max_roll / max_pitch: largest angles quoted [rad]; safe: whether the
    thesis reports the study free of safety violations; note: its words."""

    consensus_s: float | None = None
    solve_ms: tuple[float, float, float, float] | None = None
    min_pair_m: float | None = None
    min_obstacle_m: float | None = None
    max_roll: float | None = None
    max_pitch: float | None = None
    safe: bool | None = None
    note: str = ""


THESIS = {
    "baseline": ThesisValues(min_pair_m=0.0573, safe=False,
                             note="no avoidance: Q23 0.0573 m and Q14 0.6462 m between 3 and 6 s"),
    "case1": ThesisValues(110.95, (22.4, 22.9, 12.0, 15.1), max_roll=0.1806, max_pitch=0.1401, safe=True,
                          note="no violation"),
    "case2": ThesisValues(107.95, (22.2, 23.2, 12.9, 15.2), 1.6, max_roll=0.1794, max_pitch=0.1806, safe=True,
                          note="closest Q13 1.6 m (1.769 m in §6.2.1)"),
    "case2_lambda_z_1.1": ThesisValues(109.90, (23.0, 23.1, 16.6, 15.5), 1.873, safe=True, note="closest 1.873 m"),
    "case2_alpha_0": ThesisValues(107.55, (22.8, 23.2, 13.4, 15.6)),
    "case2_alpha_0.9": ThesisValues(119.85, (23.0, 23.5, 13.3, 15.5)),
    "case2_5agents_a": ThesisValues(161.50, (21.1, 20.9, 12.8, 16.3), safe=True, note="successful (graph ours)"),
    "case2_5agents_b": ThesisValues(182.20, (23.4, 21.9, 12.2, 16.3), safe=False,
                                    note="unsuccessful: collisions (graph ours)"),
    "case2_far": ThesisValues(124.15, (22.0, 22.6, 13.4, 15.2), note="starts ours"),
    "case2_close": ThesisValues(109.45, (22.5, 23.2, 12.9, 15.2), note="starts ours"),
    "case2_strongly_connected": ThesisValues(87.00, (21.7, 22.2, 13.4, 15.9)),
    "case2_spanning_tree": ThesisValues(173.15, (20.9, 21.3, 11.8, 13.5)),
    "case2_3d_formation": ThesisValues(110.95, (22.2, 21.3, 12.9, 15.2), safe=True, note="no collision"),
    "case3": ThesisValues(103.25, (108.4, 107.8, 183.5, 102.0), max_roll=0.1755, max_pitch=0.1309, safe=True,
                          note="no violation"),
    "case4_baseline": ThesisValues(safe=False, note="no avoidance: agents enter the obstacles between 1 and 13 s"),
    "case4": ThesisValues(min_obstacle_m=1.605, max_roll=0.1870, max_pitch=0.1353, safe=True,
                          note="closest 1.605 m to an obstacle at 3.7 s"),
}

def scenario_files(only: list[str] | None = None) -> list[Path]:
    """The thesis scenario files (all, or those named in `only`)."""
    files = sorted(THESIS_DIR.glob("*.toml"))
    if only:
        known = {f.stem for f in files}
        unknown = [n for n in only if n not in known]
        if unknown:
            raise ConfigError(f"--only: expected names of scenarios/thesis/*.toml, got {unknown[0]!r}")
        files = [f for f in files if f.stem in only]
    return files


def _fly(job: tuple[Path, Path, float | None, int, float]) -> dict:
    """Worker: fly one scenario file (seed 0: as written, writing its outputs and figures; seed > 0:
    with the start jitter, metrics only); return its metrics (or the error)."""
    from mjdmc.run import load_scenario, simulate, write_outputs

    path, runs, duration, seed, jitter = job
    overrides = [] if duration is None else [f"duration={duration!r}"]
    if seed:
        overrides += [f"seed={seed}", f"start_jitter={jitter!r}"]
    try:
        result = simulate(load_scenario(path, overrides))
        if not seed:
            write_outputs(runs / path.stem, result, plots=True)
        return result.metrics
    except MjdmcError as err:
        return {"scenario": path.stem, "seed": seed, "error": str(err)}


def reproduce(out: Path, jobs: int = 2, only: list[str] | None = None, duration: float | None = None,
              doc: Path | None = None, perturbed: int = PERTURBED_RUNS, jitter: float = START_JITTER
              ) -> dict[str, dict]:
    """Fly the thesis scenarios in `jobs` processes, write `out/REPORT.md` (and `doc`); returns the metrics.

    Besides each scenario as written, `perturbed` runs with seeds 1.. and every start moved by a
    random x-y offset of standard deviation `jitter` [m] measure how robust its outcome is
    (under `results[name]["perturbed"]`)."""
    if jobs < 1:
        raise ConfigError(f"--jobs: expected a positive integer, got {jobs}")
    if perturbed < 0:
        raise ConfigError(f"--perturbed: expected an integer >= 0, got {perturbed}")
    if not jitter > 0:
        raise ConfigError(f"--jitter: expected a positive number of metres, got {jitter}")
    if duration is not None and not duration > 0:
        raise ConfigError(f"--duration: expected a positive number of seconds, got {duration}")
    files = scenario_files(only)
    wall = time.perf_counter()
    with atomic_output_dir(out) as tmp:
        runs = tmp / "runs"
        runs.mkdir()
        tasks = [(f, runs, duration, seed, jitter) for f in files for seed in range(perturbed + 1)]
        with ProcessPoolExecutor(min(jobs, len(tasks))) as pool:
            metrics = list(pool.map(_fly, tasks))
        results = {}
        for (f, _, _, seed, _), m in zip(tasks, metrics):
            if seed == 0:
                results[f.stem] = dict(m, perturbed=[])
        for (f, _, _, seed, _), m in zip(tasks, metrics):
            if seed:
                results[f.stem]["perturbed"].append(m)
        header = _header(jobs, time.perf_counter() - wall, duration, only, perturbed, jitter)
        (tmp / "metrics.json").write_text(json.dumps(results, indent=2) + "\n")
        (tmp / "REPORT.md").write_text(report(results, header, figure_dir="runs"))
    if doc is not None:
        write_doc(doc, out, results, header)
    return results


def write_doc(doc: Path, out: Path, results: dict[str, dict], header: str) -> None:
    """The report at `doc`, with DOC_FIGURES of each run copied to `<doc stem>/<name>/`."""
    figures = doc.parent / doc.stem
    with atomic_output_dir(figures) as tmp:
        for name in results:
            source = out / "runs" / name
            if (source / f"{DOC_FIGURES[0]}.png").exists():
                (tmp / name).mkdir()
                for fig in DOC_FIGURES:
                    shutil.copy2(source / f"{fig}.png", tmp / name / f"{fig}.png")
    doc.with_suffix(".json").write_text(json.dumps(results, indent=2) + "\n")
    doc.write_text(report(results, header, figure_dir=doc.stem, figures=DOC_FIGURES))


def _header(jobs: int, wall: float, duration: float | None, only: list[str] | None, perturbed: int,
            jitter: float) -> str:
    command = "mjdmc reproduce" + (f" --only {' '.join(only)}" if only else "") + \
        (f" --duration {duration:g}" if duration else "") + f" --jobs {jobs}" + \
        (f" --perturbed {perturbed}" if perturbed != PERTURBED_RUNS else "") + \
        (f" --jitter {jitter:g}" if jitter != START_JITTER else "")
    from mjdmc.bench import machine

    m = machine()
    return (f"Generated by `{command}` on {m['processor']} ({m['cores']} cores, {m['machine']}), Python {m['python']}, "
            f"MuJoCo {m['mujoco']}, in {wall:.0f} s of wall time.")


def _f(v, digits: int = 2) -> str:
    return "—" if v is None else f"{v:.{digits}f}"


def _jitter(results: dict[str, dict]) -> float:
    """The start jitter [m] the perturbed runs used."""
    return next((r["start_jitter_m"] for m in results.values() for r in m.get("perturbed", [])
                 if "start_jitter_m" in r), START_JITTER)


def _robustness(m: dict) -> str:
    runs = [r for r in m.get("perturbed", []) if "error" not in r]
    failed = len(m.get("perturbed", [])) - len(runs)
    if not m.get("perturbed"):
        return "—"
    return f"{sum(_safe(r) for r in runs)} / {len(runs)}" + (f" ({failed} failed)" if failed else "")


def _perturbed_pairs(m: dict) -> str:
    values = [r["min_pair_distance_m"] for r in m.get("perturbed", []) if "error" not in r and r["min_pair_distance_m"]]
    return ", ".join(f"{v:.2f}" for v in values) or "—"


def _flipped(m: dict) -> str:
    return ", ".join(f"Q{i}" for i in m.get("flipped_agents", [])) or "—"


def _verdict_consensus(ours: float | None, theirs: float | None) -> str:
    if theirs is None:
        return ""
    if ours is None:
        return "no consensus"
    return "reproduced" if abs(ours - theirs) <= CONSENSUS_MATCH * theirs else "differs"


def _safe(m: dict) -> bool:
    return m["safety_violation_s"] == 0 and m["quad_contacts"] == 0 and m["obstacle_contacts"] == 0


def _verdict_safety(m: dict, theirs: bool | None) -> str:
    ours = _safe(m)
    label = "safe" if ours else "violated"
    if theirs is None:
        return label
    return f"{label} ({'as' if ours == theirs else 'unlike'} the thesis)"


def report(results: dict[str, dict], header: str, figure_dir: str, figures: tuple[str, ...] = DOC_FIGURES) -> str:
    """REPORT.md: Table 6.2 and the safety table beside the thesis, figures, causes of differences."""
    ok = {n: m for n, m in results.items() if "error" not in m}
    lines = ["# Reproduction of the thesis in MuJoCo", "", header, "",
             "Every scenario of `scenarios/thesis/` is flown in MuJoCo (2 ms physics, control every 0.05 s). "
             "Distances are measured at the physics rate on MuJoCo's body positions; contacts are physics steps "
             "with a MuJoCo contact quad–quad / quad–obstacle; flipped = agents whose roll or pitch passed ±π/2; "
             "jittered starts = the same scenario flown again with every start moved by a random x-y offset "
             f"(standard deviation {_jitter(ok) * 1e3:g} mm, seeds 1, 2, …), to show how robust an outcome is; "
             "consensus time = formation error ≤ "
             "0.05 m from then on. Thesis values are from Table 6.2 and the text of Chapter 6 (— where it "
             "gives none).", ""]
    failed = {n: m["error"] for n, m in results.items() if "error" in m}
    if failed:
        lines += ["**Runs that failed:**", ""] + [f"- {n}: {e}" for n, e in failed.items()] + [""]
    lines += ["## Table 6.2: consensus and computation time", "",
              "| scenario | consensus [s] ours | thesis | verdict | solve mean x / y / z / ψ [ms] ours | thesis | "
              "QP failures / inexact | wall [s] (× real time) |", "|---|---|---|---|---|---|---|---|"]
    for name, m in ok.items():
        ref = THESIS.get(name, ThesisValues())
        st = m["solve_time_ms"]
        ours = " / ".join(f"{st[a]['mean']:.2f}" for a in ("x", "y", "z", "psi"))
        theirs = " / ".join(f"{t:.1f}" for t in ref.solve_ms) if ref.solve_ms else "—"
        lines.append(f"| {name} | {_f(m['consensus_time_s'])} | {_f(ref.consensus_s)} | "
                     f"{_verdict_consensus(m['consensus_time_s'], ref.consensus_s)} | {ours} | {theirs} | "
                     f"{m['qp_failures']} / {m['qp_inexact']} | {m['wall_time_s']:.1f} ({m['realtime_factor']:.0f}×) |")
    lines += ["", "## Safety: distances, contacts, angles", "",
              "| scenario | min pair [m] (pair, t [s]) | thesis | min obstacle clearance [m] | thesis | "
              "< 2 r_s [s] | contacts q–q / q–o | max roll [rad] | thesis | max pitch [rad] | thesis | flipped | "
              "outcome | safe with jittered starts | min pair, jittered [m] | thesis' words |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, m in ok.items():
        ref = THESIS.get(name, ThesisValues())
        pair = f"Q{''.join(map(str, m['min_pair']))}" if m["min_pair"] else "—"
        lines.append(
            f"| {name} | {_f(m['min_pair_distance_m'], 3)} ({pair}, {_f(m['min_pair_time_s'], 1)}) | "
            f"{_f(ref.min_pair_m, 3)} | {_f(m['min_obstacle_clearance_m'], 3)} | {_f(ref.min_obstacle_m, 3)} | "
            f"{m['safety_violation_s']:.2f} | {m['quad_contacts']} / {m['obstacle_contacts']} | "
            f"{m['max_abs_roll_rad']:.3f} | {_f(ref.max_roll, 4)} | {m['max_abs_pitch_rad']:.3f} | "
            f"{_f(ref.max_pitch, 4)} | {_flipped(m)} | {_verdict_safety(m, ref.safe)} | {_robustness(m)} | "
            f"{_perturbed_pairs(m)} | {ref.note} |")
    lines += ["", "## Why results differ", ""] + [f"- {text}" for text in causes(ok)]
    lines += ["", "## Figures", "",
              "Trajectories (circle: start, star: final position, red: closer than 2 r_s to another agent, "
              "green: closer than r_s to an obstacle's surface) and relative distances; every run folder "
              "also holds `trajectories_3d.png`, `inputs.png` and `angles.png`.", ""]
    for name in ok:
        lines += [f"### {name}", ""] + [f"![{name} {fig}]({figure_dir}/{name}/{fig}.png)" for fig in figures] + [""]
    return "\n".join(lines) + "\n"


def causes(results: dict[str, dict]) -> list[str]:
    """The differences the measured results show, each with its cause (findings: docs/dmc.md,
    docs/avoidance.md); numbers come from `results`, never from this text."""
    out = []

    def ref(name: str) -> ThesisValues:
        return THESIS.get(name, ThesisValues())

    ratios = [ref(n).solve_ms[k] / m["solve_time_ms"][a]["mean"] for n, m in results.items() if ref(n).solve_ms
              for k, a in enumerate(("x", "y", "z", "psi"))]
    if ratios:
        out.append(f"Computation time: our mean per-axis time is {min(ratios):.0f}-{max(ratios):.0f}x below "
                   "Table 6.2's MATLAB numbers: all agents are stepped together in NumPy (`control.engine = "
                   "batched`, an axis' time is its share), the QP of a Newton step is mostly answered by a "
                   "KKT-verified active-set guess and otherwise by a persistent, warm-started ProxSuite solver, and "
                   "unconstrained problems need no QP. Runs share the CPU here (--jobs), so these times are upper "
                   "bounds; BENCHMARKS.md has single-core numbers.")
    tilted = [n for n, m in results.items() if ref(n).max_roll and m["max_abs_roll_rad"] > 2 * ref(n).max_roll]
    if tilted:
        out.append(f"Angles ({', '.join(tilted)}): the thesis' quoted angles (< 0.19 rad) come from its linear "
                   "model, which has no limit on tilt; in MuJoCo the avoidance bounds switch on and off between "
                   "control steps, the torque limits (12 rad/s^2) are reached and the rigid body tilts far more "
                   "(docs/avoidance.md).")
    slow = [n for n, m in results.items()
            if _verdict_consensus(m["consensus_time_s"], ref(n).consensus_s) == "differs"]
    graphs = [n for n in slow if n in GRAPH_STUDIES]
    rings = [n for n in slow if n not in GRAPH_STUDIES]
    if graphs:
        out.append(f"Consensus time on other graphs ({', '.join(graphs)}): we read (4.3) as an Euler step from the "
                   "current positions (docs/dmc.md), the only reading of ours that gives the ring Table 6.2's time "
                   "scale; the thesis does not say how in-degrees are weighted, which sets how the time depends on "
                   "the graph.")
    if rings:
        timing = ", ".join(f"{n}: last constraint active at {_f(results[n].get('last_constraint_active_s'), 0)} s, "
                           f"consensus at {_f(results[n]['consensus_time_s'], 0)} s" for n in rings)
        out.append(f"Consensus time on the ring ({timing}): the formation closes well after the avoidance "
                   "manoeuvres end, so the extra time is spent in the consensus phase that follows them; which "
                   "difference to the thesis' model causes it is not isolated.")
    if "baseline" in results:
        m = results["baseline"]
        pairs = m["pair_min_distance_m"]
        out.append(f"Baseline: closest Q23 {pairs.get('Q23', float('nan')):.3f} m and Q14 "
                   f"{pairs.get('Q14', float('nan')):.3f} m (thesis 0.0573 m and 0.6462 m between 3 and 6 s); the "
                   f"closest approach comes at {_f(m['min_pair_time_s'], 1)} s. Rigid bodies cannot pass through "
                   "each other (MuJoCo records contacts instead), and the thesis leaves the yaw handling and "
                   "the exact start poses open (docs/dmc.md).")
    for name, text in (
            ("case1", "Case 1: Q3 and Q4 start 5.83 m apart, inside r_a = 6 m, so (5.12) caps their altitude below "
                      "the ground they stand on; in physics they stay on the ground (the thesis' model has none) and "
                      "the team does not reach consensus."),
            ("case3", "Case 3: Table 5.2 holds x and y at the current position while z evades; the bounds switch "
                      "every few steps, the torques saturate and a quad flips, after which pairs pass closer than "
                      "2 r_s."),
            ("case4", "Case 4: Table 5.1 bounds the direction the prediction moves in, not the direction of the "
                      "obstacle; once the prediction turns, consensus pushes the agent into the obstacle, where "
                      "MuJoCo records contacts.")):
        if name in results and (not _safe(results[name]) or results[name]["consensus_time_s"] is None):
            out.append(text)
    unsafe = [n for n, m in results.items() if n.startswith("case2") and not _safe(m) and ref(n).safe is not False]
    if unsafe:
        out.append(f"Case 2 family ({', '.join(unsafe)} violated 2 r_s): the bound in one predetermined direction "
                   "per agent is often infeasible together with the input limits (counted as QP failures and "
                   "softened by the least uniform relaxation), and the outcome is sensitive to small changes of "
                   "starts, alpha and lambda (docs/avoidance.md).")
    flips = [n for n, m in results.items() if any(_safe(r) != _safe(m) for r in m.get("perturbed", [])
                                                  if "error" not in r)]
    if flips:
        out.append(f"Sensitivity ({', '.join(flips)}): the outcome (safe or not) changes when every start moves by "
                   f"about {_jitter(results) * 1e3:g} mm. The avoidance constraints switch on and off every few "
                   "samples, so the closed loop amplifies tiny differences (also those at the QP solver's "
                   "tolerance, 1e-7); each run is deterministic, but a single run's outcome is one sample of a "
                   "sensitive system (docs/avoidance.md).")
    if any("5agents" in n for n in results):
        out.append("Five agents: the thesis itself reports the strategy unreliable beyond four agents (§6.2.2) and "
                   "does not give its graphs; ours are in the scenario files.")
    return out
