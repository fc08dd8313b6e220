"""`mjdmc reproduce`: fly every thesis scenario and compare with the thesis' numbers.

    mjdmc reproduce --out out/reproduction --jobs 2 --doc docs/reproduction.md

Runs `scenarios/thesis/*.toml` (or `--only NAME ...`) on the three plants
(`--plants`, default all: MuJoCo and the thesis' own linear (3.27)-(3.30)
and nonlinear (3.26) models, `mjdmc.sim.plant`; a registered plant whose
capabilities say `thesis_model` counts as one of the thesis' models beside
them, `reproduction_plants`), one process per run, each
writing its outputs and figures (`mjdmc run --plots`) to `OUT/runs/<name>/`
(MuJoCo) or `OUT/runs/<plant>/<name>/` (the thesis' models); then
`OUT/REPORT.md` with Table 6.2 beside ours, the safety results beside the
thesis' quoted values (MuJoCo), the three plants side by side with the
thesis, the figures, and the cause of every difference, each attributed by
the three-plant comparison (`attribution`).  `OUT` is written completely or
not at all.  With `--doc`, the same report is also written there with two
figures per scenario copied next to it (`docs/reproduction/<name>/`) and the
metrics beside it (`docs/reproduction.json`).

Results are `{name: {plant: metrics}}`; MuJoCo's metrics also hold the runs
with jittered starts (`perturbed`, MuJoCo only).

Thesis values (`THESIS`, `mjdmc.apps.thesis_reference`): Table 6.2 (consensus time, per-axis computation
time) and the values quoted in the text of Chapter 6; `None` where the
thesis gives none.  Our consensus time is defined in `mjdmc.sim.metrics`.
"""

from __future__ import annotations

import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from mjdmc.apps.campaign import START_JITTER, is_safe, max_tilt
from mjdmc.apps.output import atomic_output_dir, write_json
from mjdmc.apps.progress import Progress
from mjdmc.apps.thesis_items import BASELINE_PAIRS, quantities, score
from mjdmc.apps.thesis_reference import REFERENCE, THESIS, ThesisValues
from mjdmc.errors import ConfigError, MjdmcError
from mjdmc.resources import scenarios_dir
from mjdmc.sim.distances import pair_label
from mjdmc.sim.plant import plant_capabilities, plant_names

THESIS_DIR = scenarios_dir() / "thesis"
CONSENSUS_MATCH = 0.10  # relative difference [-] within which a consensus time counts as reproduced
DOC_FIGURES = ("trajectories_2d", "distances")
PERTURBED_RUNS = 2  # runs per scenario with jittered starts (seeds 1, 2, ...)
GRAPH_STUDIES = {"case2_spanning_tree", "case2_strongly_connected", "case2_5agents_a", "case2_5agents_b"}
REFERENCE_PLANT = "mujoco"  # the plant the report sets beside the thesis, with the jittered runs
PLANT_LABELS = {"mujoco": "MuJoCo", "linear": "linear", "nonlinear": "nonlinear"}
TILT_FACTOR = 2.0  # a largest angle counts as the thesis' when within this factor of its quoted one




def thesis_models() -> tuple[str, ...]:
    """The registered plants that are the thesis' own models (`PlantCapabilities.thesis_model`)."""
    return tuple(p for p in plant_names() if plant_capabilities(p).thesis_model)


def reproduction_plants() -> tuple[str, ...]:
    """The plants the reproduction flies and compares: REFERENCE_PLANT, then the thesis' models."""
    return (REFERENCE_PLANT, *thesis_models())


def _label(plant: str) -> str:
    return PLANT_LABELS.get(plant, plant)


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


def run_folder(runs: Path, name: str, plant: str) -> Path:
    """Where a scenario's outputs and figures go: `runs/<name>` on REFERENCE_PLANT, `runs/<plant>/<name>`
    otherwise."""
    return runs / name if plant == REFERENCE_PLANT else runs / plant / name


def _fly(job: tuple[Path, Path, float | None, int, float, str, tuple[str, ...]]) -> dict:
    """Worker: fly one scenario file on one plant (seed 0: as written, writing its outputs and figures;
    seed > 0: with the start jitter, metrics only), after activating the plug-ins; return its metrics (or
    the error)."""
    from mjdmc.apps.plugins import activate
    from mjdmc.apps.run_files import write_outputs
    from mjdmc.run import load_scenario, simulate

    path, runs, duration, seed, jitter, plant, plugins = job
    overrides = [f"plant={plant}"] + ([] if duration is None else [f"duration={duration!r}"])
    if seed:
        overrides += [f"seed={seed}", f"start_jitter={jitter!r}"]
    try:
        activate(plugins)
        result = simulate(load_scenario(path, overrides))
        if not seed:
            write_outputs(run_folder(runs, path.stem, plant), result, plots=True)
        return result.metrics
    except MjdmcError as err:
        return {"scenario": path.stem, "plant": plant, "seed": seed, "error": str(err)}


def check_plants(plants: list[str] | tuple[str, ...] | None) -> tuple[str, ...]:
    """The plants to fly (None: all), in the order of `reproduction_plants`; a one-line error for an unknown
    or empty choice."""
    allowed = reproduction_plants()
    if plants is None:
        return allowed
    unknown = [p for p in plants if p not in allowed]
    if unknown or not plants:
        raise ConfigError(f"--plants: expected some of {', '.join(allowed)}, got "
                          f"{unknown[0] if unknown else 'none'!r}")
    return tuple(p for p in allowed if p in plants)


def reproduce(out: Path, jobs: int = 2, only: list[str] | None = None, duration: float | None = None,
              doc: Path | None = None, perturbed: int = PERTURBED_RUNS, jitter: float = START_JITTER,
              plants: tuple[str, ...] | None = None, quiet: bool = False,
              plugins: tuple[str, ...] = ()) -> dict[str, dict[str, dict]]:
    """Fly the thesis scenarios on `plants` (None: `reproduction_plants()`) in `jobs` processes, each with
    the plug-ins `plugins` (`mjdmc.apps.plugins`), write `out/REPORT.md` (and `doc`); returns the metrics,
    `{name: {plant: metrics}}`; progress on standard error unless `quiet`.

    Besides each scenario as written, `perturbed` MuJoCo runs with seeds 1.. and every start moved by a
    random x-y offset of standard deviation `jitter` [m] measure how robust its outcome is
    (under `results[name]["mujoco"]["perturbed"]`)."""
    if jobs < 1:
        raise ConfigError(f"--jobs: expected a positive integer, got {jobs}")
    if perturbed < 0:
        raise ConfigError(f"--perturbed: expected an integer >= 0, got {perturbed}")
    if not jitter > 0:
        raise ConfigError(f"--jitter: expected a positive number of metres, got {jitter}")
    if duration is not None and not duration > 0:
        raise ConfigError(f"--duration: expected a positive number of seconds, got {duration}")
    from mjdmc.apps.plugins import activate

    plugins = activate(plugins)
    plants = check_plants(plants)
    files = scenario_files(only)
    wall = time.perf_counter()
    with atomic_output_dir(out) as tmp:
        runs = tmp / "runs"
        runs.mkdir()
        tasks = [(f, runs, duration, seed, jitter, plant, plugins) for f in files for plant in plants
                 for seed in range(perturbed + 1 if plant == REFERENCE_PLANT else 1)]
        with ProcessPoolExecutor(min(jobs, len(tasks))) as pool, \
                Progress(len(tasks), "reproduce", "runs", quiet=quiet) as progress:
            metrics = []
            for m in pool.map(_fly, tasks):  # in task order
                metrics.append(m)
                progress.update()
        results: dict[str, dict[str, dict]] = {f.stem: {} for f in files}
        for (f, _, _, seed, _, plant, _), m in zip(tasks, metrics):
            if seed == 0:
                results[f.stem][plant] = dict(m, perturbed=[]) if plant == REFERENCE_PLANT else m
        for (f, _, _, seed, _, plant, _), m in zip(tasks, metrics):
            if seed:
                results[f.stem][plant]["perturbed"].append(m)
        header = _header(jobs, time.perf_counter() - wall, duration, only, perturbed, jitter, plants)
        write_json(tmp / "metrics.json", results)
        (tmp / "REPORT.md").write_text(report(results, header, figure_dir="runs"))
    if doc is not None:
        write_doc(doc, out, results, header)
    return results


def failed_runs(results: dict[str, dict[str, dict]]) -> list[str]:
    """`name (plant)` of every run that ended with an error."""
    return [f"{name} ({plant})" for name, by_plant in results.items() for plant, m in by_plant.items()
            if "error" in m]


def write_doc(doc: Path, out: Path, results: dict[str, dict[str, dict]], header: str) -> None:
    """The report at `doc`, with DOC_FIGURES of each MuJoCo run copied to `<doc stem>/<name>/`."""
    figures = doc.parent / doc.stem
    with atomic_output_dir(figures) as tmp:
        for name in results:
            source = run_folder(out / "runs", name, REFERENCE_PLANT)
            if (source / f"{DOC_FIGURES[0]}.png").exists():
                (tmp / name).mkdir()
                for fig in DOC_FIGURES:
                    shutil.copy2(source / f"{fig}.png", tmp / name / f"{fig}.png")
    write_json(doc.with_suffix(".json"), results)
    doc.write_text(report(results, header, figure_dir=doc.stem, figures=DOC_FIGURES))


def _header(jobs: int, wall: float, duration: float | None, only: list[str] | None, perturbed: int,
            jitter: float, plants: tuple[str, ...] | None = None) -> str:
    command = "mjdmc reproduce" + (f" --only {' '.join(only)}" if only else "") + \
        (f" --duration {duration:g}" if duration else "") + f" --jobs {jobs}" + \
        (f" --perturbed {perturbed}" if perturbed != PERTURBED_RUNS else "") + \
        (f" --jitter {jitter:g}" if jitter != START_JITTER else "") + \
        (f" --plants {' '.join(plants)}" if plants is not None and tuple(plants) != reproduction_plants() else "")
    from mjdmc.apps.bench import machine

    m = machine()
    return (f"Generated by `{command}` on {m['processor']} ({m['cores']} cores, {m['machine']}), Python {m['python']}, "
            f"MuJoCo {m['mujoco']}, in {wall:.0f} s of wall time.")


def _f(v, digits: int = 2) -> str:
    return "—" if v is None else f"{v:.{digits}f}"


def _flown(results: dict[str, dict[str, dict]], plant: str) -> dict[str, dict]:
    """{name: metrics} of the runs on `plant` that did not fail."""
    return {n: r[plant] for n, r in results.items() if plant in r and "error" not in r[plant]}


def _jitter(results: dict[str, dict]) -> float:
    """The start jitter [m] the perturbed runs used (results: {name: MuJoCo metrics})."""
    return next((r["start_jitter_m"] for m in results.values() for r in m.get("perturbed", [])
                 if "start_jitter_m" in r), START_JITTER)


def _robustness(m: dict) -> str:
    runs = [r for r in m.get("perturbed", []) if "error" not in r]
    failed = len(m.get("perturbed", [])) - len(runs)
    if not m.get("perturbed"):
        return "—"
    return f"{sum(is_safe(r) for r in runs)} / {len(runs)}" + (f" ({failed} failed)" if failed else "")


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


def _verdict_safety(m: dict, theirs: bool | None) -> str:
    ours = is_safe(m)
    label = "safe" if ours else "violated"
    if theirs is None:
        return label
    return f"{label} ({'as' if ours == theirs else 'unlike'} the thesis)"


def _thesis_tilt(ref: ThesisValues) -> float | None:
    quoted = [v for v in (ref.max_roll, ref.max_pitch) if v is not None]
    return max(quoted) if quoted else None


def ref(name: str) -> ThesisValues:
    """The thesis' values for a scenario (none where it reports none)."""
    return THESIS.get(name, ThesisValues())


def report(results: dict[str, dict[str, dict]], header: str, figure_dir: str,
           figures: tuple[str, ...] = DOC_FIGURES) -> str:
    """REPORT.md: Table 6.2 and the safety table beside the thesis (MuJoCo), the three plants beside the
    thesis, the causes of differences, figures."""
    ok = _flown(results, REFERENCE_PLANT)
    plants = [p for p in reproduction_plants() if any(p in r for r in results.values())]
    lines = ["# Reproduction of the thesis in MuJoCo and on its own models", "", header, "",
             "Every scenario of `scenarios/thesis/` is flown in MuJoCo (2 ms physics, control every 0.05 s) and "
             "on the thesis' own models, the linear (3.27)–(3.30) (exact zero-order hold) and the nonlinear "
             "(3.26) (RK4), at the same physics step, with the same controller; the thesis' models have no "
             "ground, no bodies and no rotors (docs/plant.md). Distances are measured at the physics rate on "
             "the plant's positions; contacts are physics steps with a MuJoCo contact quad–quad / quad–obstacle "
             "(0 on the thesis' models); safe = no pair closer than 2 r_s, no agent closer than r_s to an "
             "obstacle's surface and no contact; flipped = agents whose roll or pitch passed ±π/2; "
             "jittered starts = the same scenario flown again in MuJoCo with every start moved by a random x-y "
             f"offset (standard deviation {_jitter(ok) * 1e3:g} mm, seeds 1, 2, …), to show how robust an "
             "outcome is; consensus time = formation error ≤ 0.05 m from then on. Thesis values are from "
             "Table 6.2 and the text of Chapter 6 (— where it gives none).", ""]
    failed = [(n, p, m["error"]) for n, r in results.items() for p, m in r.items() if "error" in m]
    if failed:
        lines += ["**Runs that failed:**", ""] + [f"- {n} ({p}): {e}" for n, p, e in failed] + [""]
    if ok:
        lines += _mujoco_tables(ok)
    lines += _three_plants_table(results, plants)
    lines += _items_table(results, plants)
    lines += ["", "## Why results differ", "",
              "A difference is put down to physics only where the thesis' own models reproduce the thesis and "
              "MuJoCo does not; where they show the same failure, the cause is the controller as we read it. "
              "The thesis' models are flown once, as written (the jittered runs are MuJoCo's), so on the "
              "sensitive avoidance runs their outcome is one sample too.", ""] + [f"- {text}" for text in causes(results)]
    lines += ["", "## Figures", "",
              "MuJoCo runs: trajectories (circle: start, star: final position, red: closer than 2 r_s to another "
              "agent, green: closer than r_s to an obstacle's surface) and relative distances; every run folder "
              "also holds `trajectories_3d.png`, `inputs.png` and `angles.png`."
              + (" The runs on the thesis' models, with the same figures, are in "
                 + ", ".join(f"`{figure_dir}/{p}/`" for p in plants if p != REFERENCE_PLANT) + "."
                 if figure_dir == "runs" and len(plants) > (REFERENCE_PLANT in plants) else ""), ""]
    for name in ok:
        lines += [f"### {name}", ""] + [f"![{name} {fig}]({figure_dir}/{name}/{fig}.png)" for fig in figures] + [""]
    return "\n".join(lines) + "\n"


def _items_table(results: dict[str, dict[str, dict]], plants: list[str]) -> list[str]:
    """What the thesis reports, item by item, reproduced or not on each plant (`mjdmc.apps.thesis_items`)."""
    scored = {p: score({n: quantities(r[p]) if "error" not in r[p] else r[p] for n, r in results.items() if p in r})
              for p in plants}
    names = list(next(iter(scored.values()))) if scored else []
    lines = ["", "## What the thesis reports, item by item", "",
             "The items of `mjdmc/apps/thesis_items.py` (docs/readings.md scores every reading of the thesis' "
             "open passages by the same items): yes = reproduced, no = not, — = not flown or failed.", "",
             "| item | " + " | ".join(_label(p) for p in plants) + " |", "|---|" + "---|" * len(plants)]
    for name in names:
        cells = ["—" if scored[p][name][1] is None else ("yes" if scored[p][name][1] else "no") for p in plants]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    totals = []
    for p in plants:
        known = [ok for _, ok in scored[p].values() if ok is not None]
        totals.append(f"**{sum(known)} / {len(known)}**")
    return lines + ["| **reproduced** | " + " | ".join(totals) + " |"]


def _mujoco_tables(ok: dict[str, dict]) -> list[str]:
    """Table 6.2 and the safety table, MuJoCo beside the thesis."""
    lines = ["## Table 6.2: consensus and computation time (MuJoCo)", "",
             "| scenario | consensus [s] ours | thesis | verdict | solve mean x / y / z / ψ [ms] ours | thesis | "
             "softened / QP failures | wall [s] (× real time) |", "|---|---|---|---|---|---|---|---|"]
    for name, m in ok.items():
        r = ref(name)
        st = m["solve_time_ms"]
        ours = " / ".join(f"{st[a]['mean']:.2f}" for a in ("x", "y", "z", "psi"))
        theirs = " / ".join(f"{t:.1f}" for t in r.solve_ms) if r.solve_ms else "—"
        lines.append(f"| {name} | {_f(m['consensus_time_s'])} | {_f(r.consensus_s)} | "
                     f"{_verdict_consensus(m['consensus_time_s'], r.consensus_s)} | {ours} | {theirs} | "
                     f"{m['softened_problems']} / {m['qp_failures']} | {m['wall_time_s']:.1f} ({m['realtime_factor']:.0f}×) |")
    lines += ["", "## Safety: distances, contacts, angles (MuJoCo)", "",
              "| scenario | min pair [m] (pair, t [s]) | thesis | min obstacle clearance [m] | thesis | "
              "< 2 r_s [s] | contacts q–q / q–o | max roll [rad] | thesis | max pitch [rad] | thesis | flipped | "
              "outcome | safe with jittered starts | min pair, jittered [m] | thesis' words |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, m in ok.items():
        r = ref(name)
        pair = pair_label(*m["min_pair"]) if m["min_pair"] else "—"
        lines.append(
            f"| {name} | {_f(m['min_pair_distance_m'], 3)} ({pair}, {_f(m['min_pair_time_s'], 1)}) | "
            f"{_f(r.min_pair_m, 3)} | {_f(m['min_obstacle_clearance_m'], 3)} | {_f(r.min_obstacle_m, 3)} | "
            f"{m['safety_violation_s']:.2f} | {m['quad_contacts']} / {m['obstacle_contacts']} | "
            f"{m['max_abs_roll_rad']:.3f} | {_f(r.max_roll, 4)} | {m['max_abs_pitch_rad']:.3f} | "
            f"{_f(r.max_pitch, 4)} | {_flipped(m)} | {_verdict_safety(m, r.safe)} | {_robustness(m)} | "
            f"{_perturbed_pairs(m)} | {r.note} |")
    return lines + [""]


def _cells(by_plant: dict[str, dict], plants: list[str], value) -> str:
    """`a / b / c`: value(metrics) per plant ("failed" for a run that failed, — for none)."""
    out = []
    for p in plants:
        m = by_plant.get(p)
        out.append("—" if m is None else "failed" if "error" in m else value(m))
    return " / ".join(out)


def _three_plants_table(results: dict[str, dict[str, dict]], plants: list[str]) -> list[str]:
    """Every scenario on every plant flown, beside the thesis."""
    order = " / ".join(_label(p) for p in plants)
    lines = ["## Three plants: MuJoCo and the thesis' own models", "",
             f"Each cell: {order}. Closest pair and obstacle clearance at the physics rate; max tilt = the "
             "largest |roll| or |pitch|; lowest z = the lowest centre of mass (the thesis' models have no "
             "ground); outcome: safe or violated (2 r_s between agents, r_s to an obstacle's surface, contacts).",
             "", f"| scenario | consensus [s] thesis | {order} | closest pair [m] thesis | {order} | "
             f"obstacle clearance [m] thesis | {order} | max tilt [rad] thesis | {order} | lowest z [m] {order} | "
             f"outcome thesis | {order} |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, by_plant in results.items():
        r = ref(name)
        thesis_outcome = "—" if r.safe is None else "safe" if r.safe else "violated"
        lines.append(
            f"| {name} | {_f(r.consensus_s)} | {_cells(by_plant, plants, lambda m: _f(m['consensus_time_s'], 1))} | "
            f"{_f(r.min_pair_m, 3)} | {_cells(by_plant, plants, lambda m: _f(m['min_pair_distance_m']))} | "
            f"{_f(r.min_obstacle_m, 3)} | {_cells(by_plant, plants, lambda m: _f(m['min_obstacle_clearance_m']))} | "
            f"{_f(_thesis_tilt(r))} | {_cells(by_plant, plants, lambda m: f'{max_tilt(m):.2f}')} | "
            f"{_cells(by_plant, plants, lambda m: _f(m.get('min_altitude_m')))} | {thesis_outcome} | "
            f"{_cells(by_plant, plants, lambda m: 'safe' if is_safe(m) else 'violated')} |")
    return lines


#: what a difference between MuJoCo and the thesis rests on, by what the thesis' models do (`attribution`)
CAUSES = dict(REFERENCE["causes"])


def _models(by_plant: dict[str, dict]) -> list[dict]:
    """The metrics of the thesis' models flown (without failed runs)."""
    return [by_plant[p] for p in thesis_models() if p in by_plant and "error" not in by_plant[p]]


def attribution(by_plant: dict[str, dict], reproduces) -> str:
    """What a difference between MuJoCo and the thesis rests on (a key of CAUSES), from whether each of the
    thesis' models flown, `reproduces(metrics)`, reproduces the thesis: "physics" only where every model does
    and no MuJoCo run with jittered starts does (else MuJoCo's difference is not robust: "sensitive")."""
    models = {p: bool(reproduces(by_plant[p])) for p in thesis_models() if p in by_plant and "error" not in by_plant[p]}
    if not models:
        return "untested"
    if all(models.values()):
        jittered = by_plant.get(REFERENCE_PLANT, {}).get("perturbed", [])
        return "sensitive" if any(reproduces(r) for r in jittered if "error" not in r) else "physics"
    if not any(models.values()):
        return "controller"
    return "nonlinearity" if models.get("linear") else "unclear"


def _grouped(results: dict[str, dict[str, dict]], names: list[str], reproduces) -> dict[str, list[str]]:
    """{cause: names}: the scenarios grouped by `attribution` of `reproduces(name, metrics)`."""
    groups: dict[str, list[str]] = {}
    for name in names:
        groups.setdefault(attribution(results[name], lambda m, n=name: reproduces(n, m)), []).append(name)
    return groups


def _attributed(groups: dict[str, list[str]]) -> str:
    """`cause: names; cause: names`."""
    return "; ".join(f"{CAUSES[c]}: {', '.join(ns)}" for c, ns in groups.items())


def _consensus_ok(name: str, m: dict) -> bool:
    """The consensus time within CONSENSUS_MATCH of Table 6.2's."""
    return _verdict_consensus(m["consensus_time_s"], ref(name).consensus_s) == "reproduced"


def _safety_ok(name: str, m: dict) -> bool:
    """The safety outcome the thesis reports (safe where it reports none)."""
    return is_safe(m) == (ref(name).safe is not False)


def causes(results: dict[str, dict[str, dict]]) -> list[str]:
    """The differences the measured results show, each with its cause; every attribution to physics or to the
    controller comes from the three-plant comparison (`attribution`), every number from `results`."""
    out = []
    mj = _flown(results, REFERENCE_PLANT)
    plants = [p for p in reproduction_plants() if any(p in r for r in results.values())]
    labels = " / ".join(_label(p) for p in plants)

    def per_plant(name: str, value) -> str:
        return _cells(results[name], plants, value)

    ratios = [ref(n).solve_ms[k] / m["solve_time_ms"][a]["mean"] for n, m in mj.items() if ref(n).solve_ms
              for k, a in enumerate(("x", "y", "z", "psi"))]
    if ratios:
        out.append(f"Computation time: our mean per-axis time is {min(ratios):.0f}-{max(ratios):.0f}x below "
                   "Table 6.2's MATLAB numbers: all agents are stepped together in NumPy (`control.engine = "
                   "batched`, an axis' time is its share), each problem's damped Newton iteration runs "
                   "compiled with Numba (the default route, `control.solver = \"compiled\"`: the QP of a Newton "
                   "step by a dual active-set method, the relaxation LP by a primal one; on the NumPy route, "
                   "`\"proxqp\"`, by KKT-verified active-set guesses, enumeration or ProxSuite, and HiGHS), and "
                   "unconstrained problems need no QP. Runs share the CPU here (--jobs), so these times are upper "
                   "bounds; BENCHMARKS.md has single-core numbers.")

    def tilt_ok(name: str, m: dict) -> bool:
        return max_tilt(m) <= TILT_FACTOR * _thesis_tilt(ref(name))

    tilted = [n for n, m in mj.items() if _thesis_tilt(ref(n)) and not tilt_ok(n, m)]
    if tilted:
        values = "; ".join(f"{n} {per_plant(n, lambda m: f'{max_tilt(m):.2f}')} (thesis {_thesis_tilt(ref(n)):.2f})"
                           for n in tilted)
        out.append(f"Angles: the largest |roll| or |pitch| [rad], {labels}, is more than {TILT_FACTOR:g}× the "
                   f"thesis' quoted value in {values}. Cause — {_attributed(_grouped(results, tilted, tilt_ok))}.")

    slow = [n for n, m in mj.items() if _verdict_consensus(m["consensus_time_s"], ref(n).consensus_s) == "differs"]
    for label, names in (("on other graphs", [n for n in slow if n in GRAPH_STUDIES]),
                         ("on the ring", [n for n in slow if n not in GRAPH_STUDIES])):
        if not names:
            continue
        values = "; ".join(f"{n} {per_plant(n, lambda m: _f(m['consensus_time_s'], 1))} s (thesis "
                           f"{ref(n).consensus_s:.2f} s, MuJoCo's last output constraint at "
                           f"{_f(mj[n].get('last_constraint_active_s'), 0)} s)" for n in names)
        groups = _grouped(results, names, _consensus_ok)
        text = f"Consensus time {label}, {labels}: {values}. Cause — {_attributed(groups)}."
        if label == "on other graphs" and "controller" in groups:
            text += (" The reading of (4.3) in play: an Euler step from the current positions (docs/dmc.md); the "
                     "thesis does not say how in-degrees are weighted, which sets how the time depends on the graph.")
        out.append(text)
    if "baseline" in mj:
        out.append(_baseline_cause(results, plants, labels))
    for name, reading in (("case1", "Q3 and Q4 start inside r_a = 6 m of each other, so (5.12) caps their altitude "
                                    "below the height they start at"),
                          ("case3", "Table 5.2 holds x and y at the current position while z evades by (5.13)/(5.14)"),
                          ("case4", "Table 5.1 bounds the direction the prediction moves in, not the direction of the "
                                    "obstacle")):
        if name in mj and (not _safety_ok(name, mj[name])
                           or ref(name).consensus_s is not None and not _consensus_ok(name, mj[name])):
            out.append(_case_cause(results, name, reading, plants, labels))

    unsafe = [n for n, m in mj.items() if n.startswith("case2") and not is_safe(m) and ref(n).safe is not False]
    if unsafe:
        out.append(f"Case 2 family: {', '.join(unsafe)} violated the safety distance in MuJoCo (closest pair "
                   f"{labels}: " + "; ".join(f"{n} {per_plant(n, lambda m: _f(m['min_pair_distance_m']))} m"
                                             for n in unsafe)
                   + f"). Cause — {_attributed(_grouped(results, unsafe, _safety_ok))}. The bound in one "
                   "predetermined direction per agent is often infeasible together with the input limits (counted "
                   "as softened problems and relaxed by the least uniform relaxation), and the outcome is sensitive to "
                   "small changes of starts, alpha and lambda (docs/avoidance.md).")
    only_models = [n for n, m in mj.items() if is_safe(m) and ref(n).safe is not False
                   and any(not is_safe(x) for x in _models(results[n]))]
    if only_models:
        out.append("Violated on a thesis model but safe in MuJoCo: " + "; ".join(
            f"{n} (closest pair {labels} {per_plant(n, lambda m: _f(m['min_pair_distance_m']))} m)"
            for n in only_models) + ": the controller as we read it fails on the thesis' own model there.")
    timely = [n for n, m in mj.items()
              if _consensus_ok(n, m) and not all(_consensus_ok(n, x) for x in _models(results[n]))]
    if timely:
        out.append("Consensus time reproduced in MuJoCo but not on a thesis model: " + "; ".join(
            f"{n} {per_plant(n, lambda m: _f(m['consensus_time_s'], 1))} s (thesis {ref(n).consensus_s:.2f} s)"
            for n in timely) + ".")
    flips = [n for n, m in mj.items() if any(is_safe(r) != is_safe(m) for r in m.get("perturbed", []) if "error" not in r)]
    if flips:
        out.append(f"Sensitivity ({', '.join(flips)}): the outcome (safe or not) changes when every start moves by "
                   f"about {_jitter(mj) * 1e3:g} mm. The avoidance constraints switch on and off every few "
                   "samples, so the closed loop amplifies tiny differences (also those at the QP solver's "
                   "tolerance, 1e-7); each run is deterministic, but a single run's outcome is one sample of a "
                   "sensitive system (docs/avoidance.md).")
    if any("5agents" in n for n in results):
        out.append("Five agents: the thesis itself reports the strategy unreliable beyond four agents (§6.2.2) and "
                   "does not give its graphs; ours are in the scenario files.")
    return out


BASELINE_CONFLICT_S = (3.0, 6.0)  # the thesis' window of the baseline's conflicts [s]


def _baseline_cause(results: dict[str, dict[str, dict]], plants: list[str], labels: str) -> str:
    """The baseline's conflicts on every plant: how close (bodies) and when (the controller's transient)."""
    by_plant = results["baseline"]

    def pair(key: str):
        return lambda m: _f(m["pair_min_distance_m"].get(key), 3)

    lo, hi = BASELINE_CONFLICT_S
    q23, q14 = BASELINE_PAIRS
    text = (f"Baseline, {labels}: closest {q23} {_cells(by_plant, plants, pair(q23))} m, {q14} "
            f"{_cells(by_plant, plants, pair(q14))} m, closest approach at "
            f"{_cells(by_plant, plants, lambda m: _f(m['min_pair_time_s'], 1))} s (thesis 0.0573 m and 0.6462 m "
            f"between {lo:g} and {hi:g} s).")
    mj = by_plant[REFERENCE_PLANT]
    models = _models(by_plant)
    closest = mj["pair_min_distance_m"].get(q23)
    if mj["quad_contacts"] and models and closest is not None and all(
            m["pair_min_distance_m"].get(q23, closest) < closest for m in models):
        text += (f" How close: MuJoCo's bodies touch ({mj['quad_contacts']} physics steps with contact) and stop at "
                 f"{closest:.3f} m, where the thesis' models, which have no bodies, pass closer: that part is physics.")
    if not lo <= mj["min_pair_time_s"] <= hi:
        cause = CAUSES[attribution(by_plant, lambda m: lo <= m["min_pair_time_s"] <= hi)]
        text += f" When: outside the thesis' window; cause — {cause}."
    return text


def _case_cause(results: dict[str, dict[str, dict]], name: str, reading: str, plants: list[str],
                labels: str) -> str:
    """One avoidance case that MuJoCo does not fly as the thesis reports (safety or consensus), on every plant;
    each of the two attributed by the three plants."""
    by_plant = results[name]
    r = ref(name)
    mj = by_plant[REFERENCE_PLANT]
    clearance = (f", obstacle clearance {_cells(by_plant, plants, lambda m: _f(m['min_obstacle_clearance_m']))} m"
                 if mj["min_obstacle_clearance_m"] is not None else "")
    text = (f"Case {name[len('case'):]}, {labels}: "
            f"{_cells(by_plant, plants, lambda m: 'safe' if is_safe(m) else 'violated')}, consensus "
            f"{_cells(by_plant, plants, lambda m: _f(m['consensus_time_s'], 1))} s, closest pair "
            f"{_cells(by_plant, plants, lambda m: _f(m['min_pair_distance_m']))} m{clearance}, lowest z "
            f"{_cells(by_plant, plants, lambda m: _f(m.get('min_altitude_m')))} m, flipped "
            f"{_cells(by_plant, plants, lambda m: _flipped(m))} (thesis: {r.note}"
            + (f", consensus {r.consensus_s:.2f} s" if r.consensus_s is not None else "") + ").")
    found = []
    if not _safety_ok(name, mj):
        found.append(attribution(by_plant, lambda m: _safety_ok(name, m)))
        text += f" Safety: cause — {CAUSES[found[-1]]}."
    if r.consensus_s is not None and not _consensus_ok(name, mj):
        cause = attribution(by_plant, lambda m: _consensus_ok(name, m))
        found.append(cause)
        text += f" Consensus: cause — {CAUSES[cause]}."
        if cause == "physics" and name == "case1":
            sunk = _cells({p: m for p, m in by_plant.items() if p in thesis_models()},
                          [p for p in plants if p in thesis_models()], lambda m: _f(m.get("min_altitude_m")))
            text += (f" {reading}: the thesis' models have no ground and let the agents sink below it (to z = "
                     f"{sunk} m on the {' / '.join(p for p in plants if p in thesis_models())} model), after which the team "
                     "reaches consensus; in MuJoCo they stand on the ground.")
    if "controller" in found:
        text += f" The reading involved: {reading}."
    return text
