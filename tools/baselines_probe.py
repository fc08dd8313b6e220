"""The arena's small study: the field's baselines and ours on one antipodal swap, method only.

    nice -n 10 .venv/bin/python tools/baselines_probe.py [--scenario swarm/circle8] [--seeds 1-5] [--jobs 2]
        [--methods orca,cbf,bvc,separating,case2] [--out out/baselines_probe.json]
    .venv/bin/python tools/baselines_probe.py --table out/baselines_probe.json   # the table again, no flight

Flies the scenario once per method and seed with `--set avoidance.method=METHOD`
and nothing else (the method's own defaults apply, as for `mjdmc run`), every
start moved by the campaigns' seeded x-y jitter (`start_jitter`, 1 mm), in
MuJoCo, and prints the Markdown table of docs/arena.md: safe runs (no pair
closer than 2 r_s, no obstacle closer than r_s, no contact: the campaigns'
`is_safe`), the closest pair, the largest tilt, completed runs (final
formation error below 0.1 m), the final formation error and the wall time
of a run (`--out` keeps every run's metrics; `--table` prints the table
from such a file).  A
method that cannot fly the scenario with nothing else set (a one-line
ConfigError, e.g. Case 2 without `avoidance.directions`) gets a row saying so.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
from pathlib import Path

import numpy as np

from mjdmc.apps.campaign import START_JITTER, fly, is_completed, is_safe, max_tilt, parse_seeds, seeded_runs
from mjdmc.errors import ConfigError

METHODS = ("orca", "cbf", "bvc", "separating", "case2")


def _fly(task: tuple[str, object]) -> tuple[str, int, dict]:
    method, run = task
    return method, run.seed, fly(run.scenario)


def row(method: str, runs: list[dict]) -> str:
    """The table's row of one method over its runs' metrics."""
    flown = [m for m in runs if "error" not in m]
    n = len(runs)
    if not flown:
        return f"| `{method}` | failed: {runs[0]['error']} | | | | | |"
    closest = min(m["min_pair_distance_m"] for m in flown)
    tilt = max(max_tilt(m) for m in flown)
    wall = np.median([m["wall_time_s"] for m in flown])
    errors = [m["final_formation_error_m"] for m in flown]
    failed = n - len(flown)
    return (f"| `{method}` | {sum(is_safe(m) for m in flown)} / {n}{f' ({failed} failed)' if failed else ''} "
            f"| {closest:.2f} m | {tilt:.2f} rad | {sum(is_completed(m) for m in flown)} / {n} "
            f"| {np.median(errors):.2f} m (max {max(errors):.2f}) | {wall:.0f} s |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="swarm/circle8")
    parser.add_argument("--seeds", default="1-5")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--out", type=Path, default=None, help="also write every run's metrics to this JSON file")
    parser.add_argument("--table", type=Path, default=None, help="print the table of a file --out wrote; no flight")
    args = parser.parse_args(argv)
    if args.table is not None:
        saved = json.loads(args.table.read_text())
        print_table(saved["heading"], saved["methods"], saved["results"], saved["lines"])
        return 0
    seeds = parse_seeds(args.seeds)
    tasks, lines = [], {}
    methods = args.methods.split(",")
    for method in methods:
        try:
            tasks += [(method, run) for run in seeded_runs(args.scenario, seeds, START_JITTER,
                                                              [f"avoidance.method={method}"])]
        except ConfigError as err:
            lines[method] = f"| `{method}` | does not apply: {err} | | | | | |"
    results: dict[str, list[dict]] = {}
    with multiprocessing.get_context("spawn").Pool(max(1, args.jobs)) as pool:
        for method, seed, metrics in pool.imap(_fly, tasks):
            results.setdefault(method, []).append(metrics)
            print(f"{method} seed {seed}: {metrics.get('error') or round(metrics['min_pair_distance_m'], 3)}",
                  file=sys.stderr, flush=True)
    heading = (f"{args.scenario}, seeds {args.seeds}, start jitter {START_JITTER:g} m, MuJoCo, "
               f"`--set avoidance.method=METHOD` only")
    print_table(heading, methods, results, lines)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"heading": heading, "methods": methods, "results": results, "lines": lines},
                                       indent=1, default=float))
    return 0


def print_table(heading: str, methods: list[str], results: dict[str, list[dict]], lines: dict[str, str]) -> None:
    """The Markdown table of docs/arena.md: a row per method (`lines`: the rows of methods that did not apply)."""
    print(heading + "\n")
    print("| method | safe | closest pair | largest tilt | completed | final formation error (median) | wall time "
          "per run (median) |")
    print("|---|---|---|---|---|---|---|")
    for method in methods:
        print(lines[method] if method in lines else row(method, results[method]))


if __name__ == "__main__":
    sys.exit(main())
