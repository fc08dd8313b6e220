"""`mjdmc arena SUITE`: avoidance methods flown side by side on a suite of scenarios, and their leaderboard.

    mjdmc arena standard --methods none,separating,case2 --seeds 1-5 --jobs 2 --out out/arena

SUITE is a shipped suite (`standard`: the scenarios of `scenarios/arena/`), a folder of scenario
files, or a glob.  Every method is flown on every scenario of the suite where it applies, over the
seeds, on the campaign machinery (`mjdmc.apps.campaign`: local processes or Ray, resumable with
`--resume`, interrupt-safe; the same definitions of safe, completed and failed), every worker with
the command's `--plugin` plug-ins, so that a user's method flies beside the others.  A method is a
registered avoidance rule (flown as `avoidance.method = NAME` by the scenario's controller, the DMC
team) or a registered controller (`controller = NAME`, `avoidance.method = "none"`); a name that is
both is the rule.  A method *applies* to a scenario when the scenario loads with it (e.g. the
thesis' Case 2 needs a direction per agent): where it does not, its row says so with the one-line
reason, and nothing is flown.

Outputs in `--out DIR` (staged as a campaign's): `leaderboard.json` (one row per method and
scenario), `leaderboard.md`, `safe_rate.png` and `time_to_goal.png` (per scenario and method, with
intervals), and the campaign's `runs.csv`, `runs.jsonl`, `summary.json`.  A row's fields:
`method`, `scenario`, `applies` (and `why_not`), `runs`, `safe_rate` and `safe_rate_ci95` (Wilson,
95 %), `completion_rate` and its interval, `time_to_goal_s` (median over the completed runs of
`time_to_goal_s`, with its interquartile range), `path_ratio` (median over the runs that did not
fail), `min_pair_distance_m` (the least over the runs), `max_tilt_rad` (the largest over the
runs), `compute_us_per_agent_step` (median of `solve_ms_per_agent_step`, in microseconds) and
`failed_runs`.
"""

from __future__ import annotations

import glob
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjdmc.apps.campaign import (DPI, START_JITTER, STOPS, Outcome, Task, execute, is_completed, max_tilt,
                                 new_figure, number_text, parse_seeds, rate_figure, seeded_runs, seeds_text,
                                 solve_ms_per_agent_step, statistics, stopped_by, write_runs)
from mjdmc.apps.campaign_backends import Backend
from mjdmc.apps.output import write_json
from mjdmc.errors import ConfigError
from mjdmc.resources import scenarios_dir

#: the shipped suites: name -> folder under scenarios/
SUITES = {"standard": "arena"}
LABELS = ("arena.scenario", "arena.method")


@dataclass(frozen=True)
class Cell:
    """One method on one scenario: its overrides, and why it does not apply (None: it does)."""

    scenario: str
    method: str
    overrides: tuple[str, ...]
    why_not: str | None = None


def suite_files(suite: str) -> dict[str, Path]:
    """{scenario label: file} of SUITE: a shipped suite's name, a folder of .toml files, or a glob (sorted)."""
    if suite in SUITES:
        folder = scenarios_dir() / SUITES[suite]
        files = sorted(folder.glob("*.toml"))
    elif Path(suite).is_dir():
        files = sorted(Path(suite).glob("*.toml"))
    else:
        files = sorted(Path(p) for p in glob.glob(suite) if p.endswith(".toml"))
    if not files:
        raise ConfigError(f"SUITE: expected a shipped suite ({', '.join(SUITES)}), a folder of scenario files or a "
                          f"glob of them, got {suite!r}, which names none")
    return {f.stem: f for f in files}


def method_overrides(name: str) -> tuple[str, ...]:
    """The overrides that fly method `name`: a registered avoidance rule, or a registered controller."""
    from mjdmc.control.avoidance import avoidance_rule_names
    from mjdmc.control.protocol import controller_names

    rules = ["none", *avoidance_rule_names()]  # "none": the team without avoidance, a baseline too
    if name in rules:
        return (f"avoidance.method={name}",)
    if name in controller_names():
        return (f"controller={name}", "avoidance.method=none")
    raise ConfigError(f"--methods: expected registered avoidance rules {rules} or controllers {controller_names()}, "
                      f"got {name!r}")


def parse_methods(text: str) -> list[str]:
    """`a,b,c` -> the method names, each once and registered (`method_overrides`)."""
    names = [part.strip() for part in str(text).split(",")]
    if not names or any(not n for n in names):
        raise ConfigError(f"--methods: expected names separated by commas, got {text!r}")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ConfigError(f"--methods: expected each method once, got {twice[0]!r} twice")
    for name in names:
        method_overrides(name)
    return names


def arena_tasks(files: dict[str, Path], methods: Sequence[str], seeds: Sequence[int], jitter: float,
                duration: float | None) -> tuple[list[Cell], list[Task]]:
    """Every cell (scenario x method, scenario-major) and the runs of those that apply."""
    extra = [] if duration is None else [f"duration={duration!r}"]
    cells, tasks = [], []
    for label, file in files.items():
        for method in methods:
            overrides = method_overrides(method)
            try:
                runs = seeded_runs(file, seeds, jitter, [*overrides, *extra], ((LABELS[0], label), (LABELS[1], method)))
            except ConfigError as err:
                cells.append(Cell(label, method, overrides, " ".join(str(err).split())))
                continue
            cells.append(Cell(label, method, overrides))
            tasks += runs
    if not tasks:
        raise ConfigError("--methods: no method applies to any scenario of the suite (see each scenario's error: "
                          + "; ".join(f"{c.scenario} x {c.method}: {c.why_not}" for c in cells[:3]) + ")")
    return cells, tasks


def run_arena(suite: str, methods: str | Sequence[str], seeds: str | Sequence[int], out: Path,
              jitter: float = START_JITTER, duration: float | None = None, backend: Backend = Backend(),
              command: str = "", quiet: bool = False, stops: tuple[type[BaseException], ...] = STOPS,
              resume: bool = False, plugins: Sequence[str] = ()) -> Outcome:
    """Fly every method of `methods` on every scenario of `suite` where it applies, over `seeds`, on
    `backend`, into `out` (module docstring); every worker imports the plug-ins `plugins` first (ids,
    `mjdmc.apps.plugins.plugin_id`: activated in this process already)."""
    files = suite_files(suite)
    names = parse_methods(methods) if isinstance(methods, str) else [*methods]
    seed_list = parse_seeds(seeds) if isinstance(seeds, str) else list(seeds)
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ConfigError(f"--duration: expected a positive number of seconds, got {duration}")
    backend.check()
    cells, tasks = arena_tasks(files, names, seed_list, jitter, duration)

    def finish(folder: Path, records: list[dict], stopped: BaseException | None, wall: float) -> dict:
        return write_arena(folder, suite, names, seed_list, jitter, cells, tasks, records, stopped, wall, command,
                           backend, plugins)

    return execute(tasks, backend, out, list(files.values()), finish, desc=f"arena {suite}", quiet=quiet,
                   stops=stops, resume=resume, plugins=plugins)


def _median(values: list[float]) -> float | None:
    return float(np.median(values)) if values else None


def leaderboard_row(cell: Cell, records: list[dict]) -> dict:
    """The leaderboard's row of one cell from its runs' records (module docstring)."""
    row = {"method": cell.method, "scenario": cell.scenario, "applies": cell.why_not is None}
    if cell.why_not is not None:
        return {**row, "why_not": cell.why_not, "runs": 0}
    stats = statistics(records)
    flown = [r["metrics"] for r in records if r["status"] == "ok"]
    reached = [m["time_to_goal_s"] for m in flown if m.get("time_to_goal_s") is not None and is_completed(m)]
    pairs = [m["min_pair_distance_m"] for m in flown if m.get("min_pair_distance_m") is not None]
    compute = [v for v in map(solve_ms_per_agent_step, flown) if v is not None]
    ratios = [m["path_ratio"] for m in flown if m.get("path_ratio") is not None]
    return {**row, "runs": stats["runs"], "failed_runs": stats["failed_runs"],
            "safe_runs": stats["safe_runs"], "safe_rate": stats["safe_rate"], "safe_rate_ci95": stats["safe_rate_ci95"],
            "completed_runs": stats["completed_runs"], "completion_rate": stats["completion_rate"],
            "completion_rate_ci95": stats["completion_rate_ci95"],
            "time_to_goal_s": _median(reached),
            "time_to_goal_iqr_s": [float(np.percentile(reached, 25)), float(np.percentile(reached, 75))]
            if reached else None,
            "path_ratio": _median(ratios),
            "min_pair_distance_m": float(min(pairs)) if pairs else None,
            "max_tilt_rad": float(max(max_tilt(m) for m in flown)) if flown else None,
            "compute_us_per_agent_step": None if not compute else 1e3 * float(np.median(compute))}


def write_arena(folder: Path, suite: str, methods: list[str], seeds: list[int], jitter: float, cells: list[Cell],
                tasks: list[Task], records: list[dict], stopped: BaseException | None, wall: float, command: str,
                backend: Backend, plugins: Sequence[str] = ()) -> dict:
    """The campaign's files, leaderboard.json, leaderboard.md and the figures in `folder`; returns the summary."""
    from mjdmc.apps.bench import machine

    write_runs(folder, records)
    by_cell: dict[tuple[str, str], list[dict]] = {}
    for r in records:
        by_cell.setdefault((r["labels"][LABELS[0]], r["labels"][LABELS[1]]), []).append(r)
    rows = [leaderboard_row(c, by_cell.get((c.scenario, c.method), [])) for c in cells]
    rows = [r for r in rows if not r["applies"] or r["runs"]]  # an interrupted arena: the cells flown
    board = {"suite": suite, "methods": methods, "seeds": seeds_text(seeds), "jitter_m": jitter,
             "command": command, "backend": backend.kind, "plugins": list(plugins), "interrupted": stopped is not None,
             "stopped_by": stopped_by(stopped), "runs_planned": len(tasks), "runs": len(records),
             "wall_time_s": wall, "machine": machine(), "rows": rows}
    write_json(folder / "leaderboard.json", board)
    write_json(folder / "summary.json", {**{k: v for k, v in board.items() if k != "rows"}, **statistics(records)})
    (folder / "leaderboard.md").write_text(markdown(board), encoding="utf-8")
    _figures(folder, methods, rows)
    return board


def _rate(row: dict, key: str) -> str:
    if row.get(key) is None:
        return "—"
    low, high = row[f"{key}_ci95"]
    return f"{row[key]:.2f} [{low:.2f}, {high:.2f}]"


def markdown(board: dict) -> str:
    """leaderboard.md: per scenario, one row per method (those that do not apply say why)."""
    lines = [f"# Arena: suite `{board['suite']}`", "",
             f"Methods {', '.join(board['methods'])}; seeds {board['seeds']} (start jitter "
             f"{board['jitter_m']:g} m); {board['runs']} runs of {board['runs_planned']} planned"
             + (f", **interrupted** ({board['stopped_by']})" if board["interrupted"] else "") + ". "
             "Safe: no pair closer than 2 r_s, no agent within r_s of an obstacle, no MuJoCo contact (among the "
             "agents still flying); completed: formation error below 0.1 m at the end; rates with Wilson 95 % "
             "intervals; time to goal: median over the completed runs; compute: median per agent and control "
             "step. Command: `" + board["command"] + "`.", ""]
    scenarios = list(dict.fromkeys(r["scenario"] for r in board["rows"]))
    header = ("| method | runs | safe rate | completion | time to goal [s] | path ratio | closest pair [m] | "
              "max tilt [rad] | compute [µs] |")
    for scenario in scenarios:
        lines += [f"## {scenario}", "", header, "|" + "---|" * 9]
        for r in (r for r in board["rows"] if r["scenario"] == scenario):
            if not r["applies"]:
                lines.append(f"| {r['method']} | does not apply: {r['why_not']} |" + " |" * 7)
                continue
            lines.append(f"| {r['method']} | {r['runs']} | {_rate(r, 'safe_rate')} | {_rate(r, 'completion_rate')} | "
                         f"{number_text(r['time_to_goal_s'], 1)} | {number_text(r['path_ratio'])} | {number_text(r['min_pair_distance_m'])} | "
                         f"{number_text(r['max_tilt_rad'])} | {number_text(r['compute_us_per_agent_step'], 0)} |")
        lines.append("")
    lines += ["![safe rate](safe_rate.png)", "", "![time to goal](time_to_goal.png)", ""]
    return "\n".join(lines)


def _figures(folder: Path, methods: list[str], rows: list[dict]) -> None:
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    cell = {(r["scenario"], r["method"]): r for r in rows}
    series = {m: [((cell[(s, m)]["safe_runs"], cell[(s, m)]["runs"]) if cell.get((s, m), {}).get("runs") else (0, 0))
                  for s in scenarios] for m in methods}
    rate_figure(folder / "safe_rate.png", scenarios, series, "scenario", "safe rate per method (95 % Wilson interval)")
    fig = new_figure()
    ax = fig.subplots()
    width = 0.8 / max(len(methods), 1)
    for k, m in enumerate(methods):
        xs, ys, lows, highs = [], [], [], []
        for i, s in enumerate(scenarios):
            r = cell.get((s, m))
            if r is None or r.get("time_to_goal_s") is None:
                continue
            low, high = r["time_to_goal_iqr_s"]
            xs.append(i + (k - (len(methods) - 1) / 2) * width)
            ys.append(r["time_to_goal_s"])
            lows.append(r["time_to_goal_s"] - low)
            highs.append(high - r["time_to_goal_s"])
        if xs:
            ax.bar(xs, ys, width * 0.9, yerr=[lows, highs], capsize=4, label=m, alpha=0.85)
    ax.set_xticks(range(len(scenarios)), scenarios, fontsize=8)
    ax.set(xlabel="scenario", ylabel="time to goal [s] (median, interquartile range)",
           title="time to goal of the completed runs per method")
    ax.grid(alpha=0.3, axis="y")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(folder / "time_to_goal.png", dpi=DPI)


__all__ = ["SUITES", "arena_tasks", "leaderboard_row", "markdown", "method_overrides", "parse_methods", "run_arena",
           "suite_files"]
