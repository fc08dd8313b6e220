"""`mjdmc campaign`: one scenario flown over many seeds, and its success rates.

    mjdmc campaign thesis/case2 --seeds 1-20 --out out/case2-campaign
    mjdmc campaign thesis/case2 --seeds 1-20 --sweep avoidance.method=none,case2 --out out/case2-methods

One run per seed (and per sweep value): the scenario with `seed` = the seed
and `start_jitter` = σ (`--jitter`, default START_JITTER = 1 mm), so that each
seed moves every start by its own random x-y offset (`mjdmc.scenario`).  The
runs are flown in parallel, on local processes or as Ray tasks
(`mjdmc.apps.campaign_backends`).  Same campaign, same rows: the runs are
deterministic and the rows are sorted by sweep value, then seed (only the
measured times, `wall_time_s`, `realtime_factor`, `solve_time_ms.*` and
`solve_ms_per_agent_step`, differ between two campaigns).

Definitions, per run, from its metrics (`mjdmc.sim.metrics`; distances at the
physics rate):
- *safe*: no pair closer than 2 r_s (`safety_violation_s` = 0), no quad
  closer than r_s to an obstacle's surface (`obstacle_violation_s` = 0), and
  MuJoCo records no contact, quad-quad or quad-obstacle (`quad_contacts` =
  `obstacle_contacts` = 0), among the agents still flying (`safe_among_flying`:
  an agent with a `motor_out` fault is left out from its fault's time on; its
  fall and landing are counted in `fallen_agents` and `ground_contacts`);
- *completed*: the formation error (`mjdmc.sim.metrics.formation_error`)
  below COMPLETION_TOLERANCE = 0.1 m at the end of the run;
- *failed*: the run stopped with an mjdmc error (a `SimulationError`, for
  which `mjdmc run` exits 1, e.g. the physics diverged; or the scene refused
  its jittered starts): counted unsafe and not completed, its one-line error
  in runs.csv; the distance, tilt, time and compute statistics are over the
  runs that did not fail;
- *max tilt*: the larger of a run's largest |roll| and |pitch| [rad];
- *compute per agent-step*: the sum over the four axes of the mean solve time
  per agent and control step [ms] (`solve_time_ms`);
- `safe_rate_ci95`, `completion_rate_ci95`: Wilson score intervals at 95 %
  (`wilson_interval`); `p5`, `median`: numpy's linearly interpolated
  percentiles.

Outputs, in the folder `--out DIR`, staged like `mjdmc run`'s
(`mjdmc.apps.output`: a hidden sibling renamed into place; a folder that mjdmc
did not write is never replaced): `runs.csv` (one row per run: the sweep
value, seed, status, safe, completed, max tilt, compute per agent-step, error,
then every scalar metric, per-axis ones as `solve_time_ms.x.mean`, ...),
`runs.jsonl` (each run's full metrics, per pair too), `summary.json`
(`statistics`, overall and per sweep value, the command and the machine),
`closest_approach.png` (histogram and ECDF of each run's closest pair, with
the 2 r_s line), with a sweep `safe_rate.png` (safe and completion rates
with their 95 % intervals against the sweep values), and `plan.sha256` (the
planned runs' digest and the plug-ins, `mjdmc.apps.campaign_resume`).

Plug-ins (`--plugin`, `mjdmc.apps.plugins`): every worker, local or Ray,
activates the campaign's plug-ins before its first run; summary.json lists
them (`plugins`) and a resume must name the same ones.

Interruption: each finished run is appended to `runs.partial.jsonl` in the
stage as it comes in (flushed and synced).  On SIGINT / SIGTERM (noted by
`mjdmc.interrupt`, acted on between two waits for a finished run) or a worker
that dies, the runs still flying are stopped, and the finished ones are
finalised like a complete campaign, with `"interrupted": true`, `stopped_by`
and `runs_planned` in summary.json; the folder is then put in place (exit
130 / 143, or 1), and the same command with `--resume` flies the rest.  If
no run had finished, the stage is removed and an earlier folder stays.  A
process killed outright (SIGKILL), or outputs that cannot be written (a full
disk), leave the stage `.DIR.XXXXXXXX/` with `runs.partial.jsonl`.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import re
import signal
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjdmc.apps import strict_json
from mjdmc.apps.campaign_backends import Backend, open_backend
from mjdmc.apps.campaign_resume import PLAN, check_plugins, finished_runs, plan_digest, plan_text
from mjdmc.apps.output import StagedFolder, check_output_folder, signals_deferred, write_json
from mjdmc.errors import ConfigError, MjdmcError
from mjdmc.interrupt import Stopped, catch_stop_signals
from mjdmc.scenario import Scenario, load_scenario, parse_override
from mjdmc.sim.metrics import COMPLETION_TOLERANCE

START_JITTER = 0.001  # [m] default standard deviation of the x-y start offsets
MAX_SEEDS = 1_000_000  # runs per sweep value (a bound on a typo, not on the machine)
PARTIAL = "runs.partial.jsonl"
STOPS = (Stopped, KeyboardInterrupt)  # what stops a campaign and keeps its finished runs (mjdmc.interrupt)
SWEEP_SCENARIO = "scenario"  # `--sweep scenario=A,B`: fly scenario files instead of SCENARIO
RESERVED = {"seed": "--seeds", "start_jitter": "--jitter"}  # keys the campaign sets itself
LEAD_COLUMNS = ("seed", "n_agents", "status", "safe", "completed", "max_tilt_rad", "solve_ms_per_agent_step", "error",
                "not_completed")
PER_ITEM = ("pair_min_distance_m", "pair_min_time_s")  # metrics per pair: in runs.jsonl only
CLOSEST_LABEL = "closest pair distance of a run [m]"
FIGSIZE = (11.0, 4.5)  # [in]
DPI = 100


# -- what a run's outcome is -------------------------------------------------------------------------------------

def is_safe(m: dict) -> bool:
    """No pair closer than 2 r_s, no agent closer than r_s to an obstacle's surface, no contact (every plant),
    among the agents still flying: an agent whose rotor failed (a `motor_out` fault) is left out from its
    fault on (`safe_among_flying`, `mjdmc.realism`; without such a fault, every agent)."""
    if "safe_among_flying" in m:
        return bool(m["safe_among_flying"])
    return (m["safety_violation_s"] == 0 and m.get("obstacle_violation_s", 0) == 0 and m["quad_contacts"] == 0
            and m["obstacle_contacts"] == 0)


def is_completed(m: dict) -> bool:
    """The formation error below COMPLETION_TOLERANCE at the end of the run."""
    return m["final_formation_error_m"] < COMPLETION_TOLERANCE


def why_not_completed(m: dict) -> str | None:
    """Why a run that did not fail is not completed (None: it is): its duration ended with the formation
    error still at or above COMPLETION_TOLERANCE."""
    if is_completed(m):
        return None
    return (f"the run's {m['duration_s']:g} s ended with the formation error at {m['final_formation_error_m']:.2f} m "
            f"(completed: below {COMPLETION_TOLERANCE:g} m)")


def max_tilt(m: dict) -> float:
    """Largest |roll| or |pitch| of a run [rad]."""
    return max(m["max_abs_roll_rad"], m["max_abs_pitch_rad"])


def solve_ms_per_agent_step(m: dict) -> float | None:
    """Compute per agent and control step [ms]: the four axes' mean solve times summed (None: not reported)."""
    stats = m.get("solve_time_ms")
    return None if not stats else float(sum(axis["mean"] for axis in stats.values()))


def wilson_interval(successes: int, runs: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of the rate successes / runs at `confidence`, (low, high) in [0, 1]
    (`scipy.stats.binomtest(...).proportion_ci(method="wilson")`)."""
    if not (0 <= successes <= runs) or runs < 1:
        raise ValueError(f"wilson_interval: expected 0 <= successes <= runs and runs >= 1, got {successes}, {runs}")
    from scipy.stats import binomtest

    ci = binomtest(int(successes), int(runs)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


# -- the command line's values ---------------------------------------------------------------------------------

def parse_seeds(text: str) -> Sequence[int]:
    """`1-20`, `7`, or numbers and inclusive ranges separated by commas, `1,5,9-12`, as the seeds in that
    order (a range for one range); each seed once, at most MAX_SEEDS; else a one-line ConfigError
    naming --seeds."""
    expected = "numbers and inclusive ranges A-B with 0 <= A <= B, separated by commas (e.g. 1-20 or 1,5,9-12)"
    parts = []
    for part in str(text).split(","):
        match = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", part)
        if not match or int(match[2] or match[1]) < int(match[1]):
            raise ConfigError(f"--seeds: expected {expected}, got {str(text)!r}")
        parts.append(range(int(match[1]), int(match[2] or match[1]) + 1))
    count = sum(map(len, parts))
    if count > MAX_SEEDS:
        raise ConfigError(f"--seeds: expected at most {MAX_SEEDS} seeds, got {count}")
    if len(parts) == 1:
        return parts[0]
    seeds = [seed for part in parts for seed in part]
    seen: set[int] = set()
    for seed in seeds:
        if seed in seen:
            raise ConfigError(f"--seeds: expected each seed once, got {seed} twice in {str(text)!r}")
        seen.add(seed)
    return seeds


def seeds_text(seeds: Sequence[int]) -> str:
    """The seeds as `parse_seeds` reads them, runs of consecutive seeds as ranges: `1,5,9-12`."""
    runs: list[list[int]] = []
    for seed in seeds:
        if runs and seed == runs[-1][1] + 1:
            runs[-1][1] = seed
        else:
            runs.append([seed, seed])
    return ",".join(str(a) if a == b else f"{a}-{b}" for a, b in runs)


def split_values(text: str) -> list[str]:
    """`a,[1, 2],b` -> ['a', '[1, 2]', 'b']: commas inside brackets or quotes do not split."""
    values, depth, quote, start = [], 0, None, 0
    for k, c in enumerate(text):
        if quote:
            quote = None if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == "," and depth == 0:
            values.append(text[start:k].strip())
            start = k + 1
    return values + [text[start:].strip()]


def parse_sweep(text: str) -> tuple[str, list[str]]:
    """`KEY=V1,V2,...` -> (KEY, [V1, V2, ...]); a one-line ConfigError naming --sweep."""
    key, _, raw = str(text).partition("=")
    key = key.strip()
    values = split_values(raw) if raw.strip() else []
    if not key or not values or not all(values):
        raise ConfigError(f"--sweep: expected KEY=V1,V2,... with at least one value (e.g. "
                          f"avoidance.method=none,case2), got {str(text)!r}")
    if key in RESERVED:
        raise ConfigError(f"--sweep {key}: set by {RESERVED[key]}; expected another scenario key")
    repeated = [v for k, v in enumerate(values) if v in values[:k]]
    if repeated:
        raise ConfigError(f"--sweep: expected each value once, got {repeated[0]!r} twice")
    return key, values


@dataclass(frozen=True, slots=True)
class Task:
    """One run of a campaign: its labels (e.g. the sweep value), its seed, and `base`, the scenario it
    flies with `seed` set (shared by the runs of one sweep value: a task is a few dozen bytes)."""

    labels: tuple[tuple[str, str], ...]
    seed: int
    base: Scenario

    @property
    def scenario(self) -> Scenario:
        """The scenario flown: `base` with this seed."""
        return self.base if self.base.seed == self.seed else dataclasses.replace(self.base, seed=self.seed)


def seeded_runs(scenario: str | Path, seeds: Sequence[int], jitter: float, overrides: Iterable[str] = (),
                labels: tuple[tuple[str, str], ...] = ()) -> list[Task]:
    """The runs of one scenario over `seeds`: loaded once with `overrides` (validated, one-line ConfigError)
    and flown with `seed` = each seed, `start_jitter` = `jitter` [m] (as `--set seed=.. --set start_jitter=..`)."""
    if not (isinstance(jitter, (int, float)) and math.isfinite(jitter) and jitter >= 0):
        raise ConfigError(f"--jitter: expected a number of metres >= 0, got {jitter!r}")
    for text in overrides:
        parts, _ = parse_override(text)
        if parts[0] in RESERVED:
            raise ConfigError(f"--set {text}: the campaign sets {parts[0]} ({RESERVED[parts[0]]}); expected "
                              f"another key")
    base = load_scenario(scenario, [*overrides, f"seed={seeds[0]}", f"start_jitter={float(jitter)!r}"])
    return [Task(labels, seed, base) for seed in seeds]


# -- a run, in a worker --------------------------------------------------------------------------------------------

def fly(scenario: Scenario, plugins: Sequence[str] = ()) -> dict:
    """Worker: the metrics of one run, or {"error": one line} if it stopped with an mjdmc error; the entry
    points and `plugins` are activated first (once per process, `mjdmc.apps.plugins.activate`)."""
    from mjdmc.apps.plugins import activate
    from mjdmc.run import simulate

    try:
        activate(plugins)
        return simulate(scenario).metrics
    except MjdmcError as err:
        kind = "error" if isinstance(err, ConfigError) else "failed"
        return {"error": f"{kind}: {' '.join(str(err).split())}"}


def fly_job(job: tuple[tuple[str, ...], Scenario]) -> dict:
    """Worker: `fly(scenario, plugins)` of a job `(plugins, scenario)`."""
    plugins, scenario = job
    return fly(scenario, plugins)


def make_record(index: int, task: Task, result: dict) -> dict:
    """What runs.jsonl keeps of a run: labels, seed, outcome, and the full metrics (none for a failed run)."""
    failed = "error" in result
    return {"index": index, "labels": dict(task.labels), "seed": task.seed, "n_agents": len(task.base.starts),
            "status": "failed" if failed else "ok", "safe": not failed and is_safe(result),
            "completed": not failed and is_completed(result),
            "max_tilt_rad": None if failed else max_tilt(result),
            "solve_ms_per_agent_step": None if failed else solve_ms_per_agent_step(result),
            "error": result["error"] if failed else None,
            "not_completed": None if failed else why_not_completed(result), "metrics": None if failed else result}


def scalar_metrics(metrics: dict, prefix: str = "") -> dict:
    """The scalar metrics, per-axis tables flattened (`solve_time_ms.x.mean`); lists and per-pair tables left out."""
    out = {}
    for key, value in metrics.items():
        if key in PER_ITEM or isinstance(value, list):
            continue
        if isinstance(value, dict):
            out.update(scalar_metrics(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def csv_rows(records: list[dict]) -> tuple[list[str], list[dict]]:
    """(columns, rows) of runs.csv: labels, LEAD_COLUMNS, then every scalar metric not among them."""
    labels = list(dict.fromkeys(k for r in records for k in r["labels"]))
    rows, columns = [], {}
    for r in records:
        row = {**r["labels"], **{k: r.get(k) for k in LEAD_COLUMNS}}
        row.update({k: v for k, v in scalar_metrics(r["metrics"] or {}).items() if k not in row})
        rows.append(row)
        columns.update(dict.fromkeys(row))
    return [*labels, *LEAD_COLUMNS, *(c for c in columns if c not in labels and c not in LEAD_COLUMNS)], rows


def write_runs(folder: Path, records: list[dict]) -> None:
    """runs.csv and runs.jsonl in `folder` (records in their order)."""
    columns, rows = csv_rows(records)
    with open(folder / "runs.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, columns, restval="")
        writer.writeheader()
        writer.writerows({k: "" if v is None else v for k, v in row.items()} for row in rows)
    (folder / "runs.jsonl").write_text("".join(strict_json.dumps(r) + "\n" for r in records), encoding="utf-8")


# -- statistics ----------------------------------------------------------------------------------------------------

def _spread(values: list[float], *names: str) -> dict | None:
    """{name: statistic} of `values` for names among min, p5, median, max (None without values)."""
    if not values:
        return None
    stats = {"min": np.min, "p5": lambda v: np.percentile(v, 5), "median": np.median, "max": np.max}
    return {name: float(stats[name](values)) for name in names}


def statistics(records: list[dict]) -> dict:
    """The outcome of a set of runs (see the module docstring): counts, rates with their Wilson intervals,
    closest approach, obstacle clearance, tilt, consensus time and compute of the runs that did not fail."""
    n = len(records)
    flown = [r["metrics"] for r in records if r["status"] == "ok"]
    safe, completed = sum(r["safe"] for r in records), sum(r["completed"] for r in records)

    def values(key: str) -> list[float]:
        return [m[key] for m in flown if m.get(key) is not None]

    return {
        "runs": n, "safe_runs": safe, "completed_runs": completed, "failed_runs": n - len(flown),
        "safe_rate": safe / n if n else None, "safe_rate_ci95": list(wilson_interval(safe, n)) if n else None,
        "completion_rate": completed / n if n else None,
        "completion_rate_ci95": list(wilson_interval(completed, n)) if n else None,
        "min_pair_distance_m": _spread(values("min_pair_distance_m"), "min", "p5", "median"),
        "min_obstacle_clearance_m": _spread(values("min_obstacle_clearance_m"), "min", "p5", "median"),
        "max_tilt_rad": _spread([max_tilt(m) for m in flown], "max", "median"),
        "consensus_time_s": _spread(values("consensus_time_s"), "median", "max"),
        "runs_with_consensus": len(values("consensus_time_s")),
        "solve_ms_per_agent_step": _spread([v for v in map(solve_ms_per_agent_step, flown) if v is not None],
                                           "median", "max"),
        "not_completed": _not_completed([m for m in flown if not is_completed(m)]),
    }


def _not_completed(flown: list[dict]) -> dict | None:
    """Of the runs that flew but did not complete: how many, how long they flew, their final formation errors."""
    if not flown:
        return None
    return {"runs": len(flown), "duration_s": _spread([m["duration_s"] for m in flown], "min", "max"),
            "final_formation_error_m": _spread([m["final_formation_error_m"] for m in flown], "min", "median")}


# -- figures -------------------------------------------------------------------------------------------------------

def number_text(value, digits: int = 2, scale: float = 1.0) -> str:
    """`value * scale` with `digits` decimals for a table, "—" for None."""
    return "—" if value is None else f"{value * scale:.{digits}f}"


def new_figure():
    """A Matplotlib figure of FIGSIZE drawn by Agg (no pyplot: nothing global changes)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=FIGSIZE)
    FigureCanvasAgg(fig)
    return fig


def distribution_figure(path: Path, groups: dict[str, list[float]], marks: dict[str, float], xlabel: str,
                        title: str) -> None:
    """Histogram and ECDF of each group's values, with a dashed red line at each mark ({label: x})."""
    fig = new_figure()
    hist, ecdf = fig.subplots(1, 2)
    everything = [v for vs in groups.values() for v in vs]
    if everything:  # the bins span the marks too
        span = everything + list(marks.values())
        edges = np.linspace(min(span), max(span), min(40, max(5, len(everything) // 2)) + 1)
        for label, vs in groups.items():
            if vs:
                hist.hist(vs, bins=edges, histtype="step", linewidth=1.5, label=f"{label} ({len(vs)})")
                x = np.sort(vs)
                ecdf.step(np.r_[x[0], x], np.arange(len(x) + 1) / len(x), where="post", label=label)
    else:
        hist.text(0.5, 0.5, "no run finished without failing", ha="center", transform=hist.transAxes)
    for label, x in marks.items():
        for ax in (hist, ecdf):
            ax.axvline(x, color="red", linestyle="--", linewidth=1, label=label if ax is hist else None)
    hist.set(xlabel=xlabel, ylabel="runs", title="histogram")
    ecdf.set(xlabel=xlabel, ylabel="fraction of runs", title="ECDF", ylim=(0, 1.02))
    hist.legend(fontsize=8)
    if len(groups) > 1:
        ecdf.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)


def safety_marks(tasks: Iterable[Task]) -> dict[str, float]:
    """{label: 2 r_s [m]} of the scenarios flown, for `distribution_figure`."""
    return {f"2 r_s = {d:g} m": d for d in sorted({2 * t.base.avoidance.safety_radius for t in tasks})}


def closest_pairs(records: Iterable[dict]) -> list[float]:
    """The closest pair distance [m] of each run that did not fail (and has a pair)."""
    return [r["metrics"]["min_pair_distance_m"] for r in records
            if r["metrics"] and r["metrics"]["min_pair_distance_m"] is not None]


def rate_figure(path: Path, xs: list[str], series: dict[str, list[tuple[int, int]]], xlabel: str, title: str) -> None:
    """Rates k / n with their Wilson 95 % intervals against `xs`: points joined by lines on a numeric axis
    when every x is a number, else grouped bars, one group per value (the values are categories: nothing
    lies between two of them)."""
    fig = new_figure()
    ax = fig.subplots()
    try:
        positions = [float(x) for x in xs]
        numeric = True
    except ValueError:
        positions = list(range(len(xs)))
        numeric = False
        ax.set_xticks(positions, xs, rotation=20 if sum(map(len, xs)) > 60 else 0, fontsize=8)
    width = 0.8 / max(len(series), 1)  # of a bar, in category units
    for offset, (label, counts) in enumerate(series.items()):
        points = [(p, k / n, *wilson_interval(k, n)) for p, (k, n) in zip(positions, counts) if n]
        if not points:
            continue
        p, rate, low, high = map(np.array, zip(*points))
        if numeric:
            shift = (offset - (len(series) - 1) / 2) * 0.04 * (max(positions) - min(positions) or 1)
            ax.errorbar(p + shift, rate, yerr=[rate - low, high - rate], marker="o", capsize=4, label=label)
        else:
            shift = (offset - (len(series) - 1) / 2) * width
            ax.bar(p + shift, rate, width * 0.9, yerr=[rate - low, high - rate], capsize=4, label=label, alpha=0.85)
    ax.set(xlabel=xlabel, ylabel="rate (95 % Wilson interval)", ylim=(-0.03 if numeric else 0, 1.03), title=title)
    ax.grid(alpha=0.3, axis="both" if numeric else "y")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)


# -- flying and keeping the runs -----------------------------------------------------------------------------------

@dataclass
class Outcome:
    """What a campaign (or a grid of them) did: the records of the finished runs (in task order), how many were
    planned, what stopped it early (None: every run finished), its wall time [s] and summary."""

    out: Path
    records: list[dict]
    planned: int
    stopped: BaseException | None
    wall_time_s: float
    summary: dict | None = None

    @property
    def stop_signal(self) -> int | None:
        """The signal that stopped it (SIGINT for a KeyboardInterrupt), None if none did."""
        if self.stopped is None or isinstance(self.stopped, MjdmcError):
            return None
        return int(getattr(self.stopped, "signum", signal.SIGINT))


def stopped_by(stop: BaseException | None) -> str | None:
    """How summary.json names what stopped a campaign early: `SIGINT`, `SIGTERM`, or `error: ...`."""
    if stop is None:
        return None
    if isinstance(stop, MjdmcError):
        return f"error: {' '.join(str(stop).split())}"
    return signal.Signals(getattr(stop, "signum", signal.SIGINT)).name


def execute(tasks: list[Task], backend: Backend, out: Path, protected: Iterable[Path],
            finish: Callable[[Path, list[dict], BaseException | None, float], dict], desc: str = "campaign",
            quiet: bool = False, stops: tuple[type[BaseException], ...] = STOPS, resume: bool = False,
            plugins: Sequence[str] = ()) -> Outcome:
    """Fly `tasks` on `backend` into a staged `out`, every worker with the plug-ins `plugins` (ids,
    `mjdmc.apps.plugins.plugin_id`): each finished run appended to PARTIAL, then
    `finish(folder, records, stopped, wall)` writes the outputs (returning the summary) and the folder is put in
    place, with PLAN.  A stop (`stops`, or an MjdmcError of the backend) after some run finished keeps those runs
    (`Outcome.stopped`); before any, the stage is removed and the stop raised.  SIGINT and SIGTERM are caught as
    a flag meanwhile (`mjdmc.interrupt.catch_stop_signals`, also when called from Python).  With `resume`, the
    runs that the interrupted campaign in `out` finished are kept and only the others flown
    (`mjdmc.apps.campaign_resume`)."""
    with catch_stop_signals():
        return _execute(tasks, backend, out, protected, finish, desc, quiet, stops, resume, tuple(plugins))


def _execute(tasks: list[Task], backend: Backend, out: Path, protected: Iterable[Path],
             finish: Callable[[Path, list[dict], BaseException | None, float], dict], desc: str, quiet: bool,
             stops: tuple[type[BaseException], ...], resume: bool, plugins: tuple[str, ...]) -> Outcome:
    protected = list(protected)
    check_output_folder(out, protected)
    digest = plan_digest(tasks)
    if resume:
        check_plugins(out, plugins)
    records: list[dict] = finished_runs(out, tasks, digest) if resume else []
    done = {r["index"] for r in records}
    todo = [k for k in range(len(tasks)) if k not in done]
    wall = time.perf_counter()
    stopped = stage = None
    try:
        with open_backend(backend) as session:
            with signals_deferred():  # a stage exists only once it is known for removal
                stage = StagedFolder(out, protected)
            (stage.tmp / PLAN).write_text(plan_text(digest, plugins), encoding="utf-8")
            stopped = _collect(session, tasks, todo, stage.tmp, records, desc, quiet, stops, plugins)
    except (*stops, MjdmcError) as stop:  # while the backend starts or shuts down
        if stage is None:
            raise
        stopped = stopped or stop
    except BaseException:
        if stage is not None:
            stage.discard()
        raise
    if not records:  # stopped before any run finished: nothing to keep
        stage.discard()
        raise stopped if stopped is not None else MjdmcError("campaign: no run to fly")
    records.sort(key=lambda r: r["index"])
    summary = None
    try:
        with signals_deferred():  # a signal now is delivered once the folder is in place
            summary = finish(stage.tmp, records, stopped, time.perf_counter() - wall)
            (stage.tmp / PARTIAL).unlink()
            stage.commit()
    except stops as late:  # outside mjdmc.interrupt's block: the deferred signal, once the folder is in place
        stopped = stopped or late
    except OSError as err:  # e.g. a full disk: the finished runs stay in the stage's PARTIAL
        raise MjdmcError(f"outputs: could not write {err.filename or out} ({err.strerror or err}); the "
                         f"{len(records)} finished runs are in {stage.tmp / PARTIAL}") from None
    except BaseException:
        stage.discard()
        raise
    return Outcome(Path(out), records, len(tasks), stopped, time.perf_counter() - wall, summary)


class _Flown(Sequence):
    """The jobs `(plugins, scenario)` of the tasks numbered `todo` (`fly_job`), each made when it is handed to
    a worker."""

    def __init__(self, tasks: list[Task], todo: list[int], plugins: tuple[str, ...]):
        self.tasks, self.todo, self.plugins = tasks, todo, plugins

    def __len__(self) -> int:
        return len(self.todo)

    def __getitem__(self, k: int) -> tuple[tuple[str, ...], Scenario]:
        return self.plugins, self.tasks[self.todo[k]].scenario


def _collect(session, tasks: list[Task], todo: list[int], folder: Path, records: list[dict], desc: str,
             quiet: bool, stops: tuple[type[BaseException], ...], plugins: tuple[str, ...]) -> BaseException | None:
    """Fly the tasks numbered `todo`, appending each finished run to `records` and, with those already there, to
    PARTIAL; returns what stopped it early."""
    from mjdmc.apps.progress import Progress

    def safe_so_far() -> str:
        return f"safe {sum(r['safe'] for r in records)}/{len(records)}"

    with open(folder / PARTIAL, "a", encoding="utf-8") as partial, \
            Progress(len(tasks), desc, "runs", quiet=quiet, initial=len(records), extra=safe_so_far) as bar:
        partial.write("".join(strict_json.dumps(record) + "\n" for record in records))
        runs = session.run_all(fly_job, _Flown(tasks, todo, plugins))
        try:
            for k, result in runs:
                record = make_record(todo[k], tasks[todo[k]], result)
                with signals_deferred():  # the line and the list stay in step
                    partial.write(strict_json.dumps(record) + "\n")
                    partial.flush()
                    os.fsync(partial.fileno())
                    records.append(record)
                bar.update()
        except (*stops, MjdmcError) as stop:
            return stop
        finally:
            runs.close()  # stops the runs still flying
    return None


# -- the campaign --------------------------------------------------------------------------------------------------

def run_campaign(scenario: str | Path | None, seeds: str | Sequence[int], out: Path, jitter: float = START_JITTER,
                 duration: float | None = None, overrides: Sequence[str] = (), sweep: str | None = None,
                 backend: Backend = Backend(), command: str = "", quiet: bool = False,
                 stops: tuple[type[BaseException], ...] = STOPS, resume: bool = False,
                 plugins: Sequence[str] = ()) -> Outcome:
    """Fly `scenario` once per seed (and per sweep value `KEY=V1,V2,...`) on `backend` and write `out`
    (module docstring), every worker with the plug-ins `plugins` (`mjdmc.apps.plugins`: activated here
    first).  Every input is checked before the first run (one-line ConfigError); a stop (`stops`) keeps
    the finished runs (`Outcome.stopped`); `resume` continues the interrupted campaign in `out`
    (`mjdmc.apps.campaign_resume`)."""
    from mjdmc.apps.plugins import activate

    seeds = parse_seeds(seeds) if isinstance(seeds, str) else seeds
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ConfigError(f"--duration: expected a positive number of seconds, got {duration}")
    key, values = parse_sweep(sweep) if sweep is not None else (None, [None])
    if key == SWEEP_SCENARIO and scenario is not None:
        raise ConfigError(f"SCENARIO {scenario}: not with --sweep scenario=... (the sweep names the scenarios)")
    if key != SWEEP_SCENARIO and scenario is None:
        raise ConfigError("SCENARIO: expected a scenario file or a shipped name such as thesis/case2 (or --sweep "
                          "scenario=A,B,...)")
    backend.check()
    plugins = activate(plugins)
    if resume:
        check_plugins(out, plugins)  # before the scenarios, whose names the plug-ins may define
    extra = [*overrides, *([] if duration is None else [f"duration={float(duration)!r}"])]
    tasks = []
    for value in values:
        flown = value if key == SWEEP_SCENARIO else scenario
        swept = [] if key in (None, SWEEP_SCENARIO) else [f"{key}={value}"]
        try:
            tasks += seeded_runs(flown, seeds, jitter, [*extra, *swept], (("sweep", value),) if key else ())
        except ConfigError as err:
            raise ConfigError(f"--sweep {key}={value}: {err}" if key else str(err)) from None
    from mjdmc.resources import resolve_scenario

    sources = list(dict.fromkeys(resolve_scenario(v if key == SWEEP_SCENARIO else scenario) for v in values))
    names = list(dict.fromkeys(t.base.name for t in tasks))
    settings = {"scenario": names[0] if len(names) == 1 else names, "command": command,
                "backend": backend.kind, "jobs": backend.concurrency, "ray_address": backend.address,
                "seeds": [seeds[0], seeds[-1]], "seed_list": seeds_text(seeds), "jitter_m": float(jitter),
                "duration_s": duration,
                "overrides": list(overrides), "plugins": list(plugins), "completion_tolerance_m": COMPLETION_TOLERANCE}

    def finish(folder: Path, records: list[dict], stopped: BaseException | None, wall: float) -> dict:
        return write_campaign(folder, tasks, records, stopped, wall, settings, key, values)

    return execute(tasks, backend, out, sources, finish, desc=names[0] if len(names) == 1 else "campaign",
                   quiet=quiet, stops=stops, resume=resume, plugins=plugins)


def write_campaign(folder: Path, tasks: list[Task], records: list[dict], stopped: BaseException | None, wall: float,
                   settings: dict, key: str | None, values: list[str | None]) -> dict:
    """runs.csv, runs.jsonl, summary.json and the figures of a campaign in `folder`; returns the summary."""
    from mjdmc.apps.bench import machine

    write_runs(folder, records)
    summary = {**settings, "interrupted": stopped is not None, "stopped_by": stopped_by(stopped),
               "runs_planned": len(tasks), **statistics(records), "wall_time_s": wall, "machine": machine()}
    groups = {v: [r for r in records if r["labels"].get("sweep") == v] for v in values}
    if key is not None:
        summary["sweep"] = {"key": key, "values": values,
                            "groups": [{"value": v, **statistics(rs)} for v, rs in groups.items()]}
    write_json(folder / "summary.json", summary)
    pairs = {("all runs" if v is None else str(v)): closest_pairs(rs) for v, rs in groups.items()}
    title = f"{summary['scenario']}: closest approach of {sum(map(len, pairs.values()))} runs" + \
        (f" ({summary['failed_runs']} failed, not shown)" if summary["failed_runs"] else "") + \
        (" (interrupted)" if stopped is not None else "")
    distribution_figure(folder / "closest_approach.png", pairs, safety_marks(tasks), CLOSEST_LABEL, title)
    if key is not None:
        stats = summary["sweep"]["groups"]
        rate_figure(folder / "safe_rate.png", [str(v) for v in values],
                    {"safe": [(g["safe_runs"], g["runs"]) for g in stats],
                     "completed": [(g["completed_runs"], g["runs"]) for g in stats]},
                    key, f"{summary['scenario']}: rates against {key}")
    return summary


def one_line_summary(summary: dict) -> str:
    """`18 of 20 runs safe (90 %, 95 % CI 70-97 %), 19 completed, 1 failed`, and why runs did not complete."""
    low, high = summary["safe_rate_ci95"]
    line = (f"{summary['safe_runs']} of {summary['runs']} runs safe ({100 * summary['safe_rate']:.0f} %, 95 % CI "
            f"{100 * low:.0f}-{100 * high:.0f} %), {summary['completed_runs']} completed, "
            f"{summary['failed_runs']} failed")
    why = not_completed_text(summary.get("not_completed"))
    return line + (f"; {why}" if why else "")


def not_completed_text(part: dict | None) -> str | None:
    """`3 not completed: their 5 s ended before the formation formed (final formation error 1.2-3.4 m, median
    2.1 m; completed: below 0.1 m at the end; a longer --duration lets them finish)`; None if every run completed."""
    if not part:
        return None
    d, e = part["duration_s"], part["final_formation_error_m"]
    span = f"{d['min']:g} s" if d["min"] == d["max"] else f"{d['min']:g}-{d['max']:g} s"
    return (f"{part['runs']} not completed: the run's {span} ended before the formation formed (final formation "
            f"error {e['min']:.2f} m or more, median {e['median']:.2f} m; completed: below "
            f"{COMPLETION_TOLERANCE:g} m at the end; a longer --duration lets them finish)")


def sweep_table(summary: dict) -> str:
    """The per-value results of a sweep as an aligned text table (value, runs, safe with its 95 % interval,
    completed, failed, closest pair, largest tilt)."""
    header = ("value", "runs", "safe", "safe 95 % CI", "completed", "failed", "closest pair [m]", "max tilt [rad]")
    rows = [header]
    for g in summary["sweep"]["groups"]:
        ci = g["safe_rate_ci95"]
        pair, tilt = g["min_pair_distance_m"], g["max_tilt_rad"]
        rows.append((str(g["value"]), str(g["runs"]), f"{g['safe_runs']} ({100 * (g['safe_rate'] or 0):.0f} %)",
                     f"{100 * ci[0]:.0f}-{100 * ci[1]:.0f} %" if ci else "-", str(g["completed_runs"]),
                     str(g["failed_runs"]), f"{pair['min']:.3f}" if pair else "-", f"{tilt['max']:.2f}" if tilt else "-"))
    widths = [max(len(r[k]) for r in rows) for k in range(len(header))]
    lines = ["  ".join(c.ljust(w) if k == 0 else c.rjust(w) for k, (c, w) in enumerate(zip(r, widths))).rstrip()
             for r in rows]
    return "\n".join([f"{summary['sweep']['key']}:", *lines])
