"""Mutation score of every mutated module from a seeded, stratified random sample of mutmut's mutants.

    .venv/bin/python tools/mutate_sample.py run [--size 1500] [--seed 28] [--floor 12] [--chunk 100] [--limit K] [--children 1]
    .venv/bin/python tools/mutate_sample.py report

`make mutate` generates every mutant of the modules in `[tool.mutmut]` (pyproject.toml) and tests them
all, one process at a time: for the whole of mjdmc/control, mjdmc/sim and mjdmc/plant that takes days on
two cores.  This tool estimates each module's score in less.  `run` draws the sample once and records
it in `mutants/mutate_sample.json` (its size, seed, floor, the commit, every module's number of mutants
and the names drawn, in the order they are tested); later runs continue that recorded sample (a run with
other `--size`, `--seed` or `--floor` is refused: delete the file to draw anew) and test, in chunks, the
drawn mutants mutmut has not checked yet, at most `--limit` of them per run, `--children` at a time (each
mutant's tests are one process; mutmut's timeouts are limits on its CPU time, so load does not cause them).  `mutants/` keeps mutmut's
results, each saved as it comes, so a run that is stopped loses only the mutant under test (each chunk
first runs the tests of its mutants on the clean code, most of the selection: chunks are large).

The sample: from each module, `max(floor, size x its share of all mutants)` mutants (all of them if it
has fewer), drawn at random (seeded); the modules are interleaved, the first mutant drawn of each, then
the second, ..., so that a run stopped early has tested a random sample of every module.  `report`
prints per module the sampled mutants killed / survived / without tests / not yet run and the kill rate
with its 95 % Wilson interval, the total pooled and weighted by each module's number of mutants (the
modules are sampled at different rates), and lists every sampled survivor (`mutmut show NAME`).

A survivor counts against the score; so do mutants that no selected test executes ("no tests");
timeouts count as killed (the suite noticed); mutants not yet run are left out and counted; a
recorded mutant that mutmut no longer generates (its code changed) is listed as "gone".  Run from the
checkout's root after `make mutate` has installed the `mutate` extra (`mutmut run` with a name that
matches nothing only generates the mutants and their test map).
"""

from __future__ import annotations

import argparse
import json
import math
import random
import subprocess
import sys
from collections import Counter, defaultdict
from pathlib import Path

from mjdmc.apps.campaign import wilson_interval

MUTMUT = [sys.executable, "-m", "mutmut"]
RECORD = Path("mutants") / "mutate_sample.json"
KILLED = {"killed", "timeout"}
AGAINST = {"survived", "no tests"}
#: the sample of docs/testing.md
SIZE, SEED, FLOOR = 1500, 28, 12


def all_mutants() -> dict[str, str]:
    """{mutant name: status} of every generated mutant (`mutmut results --all true`)."""
    out = subprocess.run([*MUTMUT, "results", "--all", "true"], capture_output=True, text=True, check=True).stdout
    found = {}
    for line in out.splitlines():
        name, sep, status = line.strip().partition(": ")
        if sep and "__mutmut_" in name:
            found[name] = status.strip()
    if not found:
        raise SystemExit("mutate_sample: no mutants found: run `make mutate` (or `mutmut run nomatch`) first")
    return found


def module_of(name: str) -> str:
    """mjdmc.control.avoidance.thesis_cases.xǁCase3ǁrows__mutmut_24 -> control/avoidance/thesis_cases.py"""
    return "/".join(name.split(".")[1:-1]) + ".py"


def draw(names: list[str], size: int, seed: int, floor: int) -> list[str]:
    """The stratified sample (module docstring), in the order it is tested."""
    rng = random.Random(seed)
    by_module: dict[str, list[str]] = defaultdict(list)
    for name in sorted(names):
        by_module[module_of(name)].append(name)
    drawn = []
    for module in sorted(by_module):
        members = by_module[module]
        k = min(len(members), max(floor, math.ceil(size * len(members) / len(names))))
        drawn.append(rng.sample(members, k))
    order = []
    for rank in range(max(len(d) for d in drawn)):
        order += [d[rank] for d in drawn if rank < len(d)]
    return order


def git_commit() -> str:
    run = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    return run.stdout.strip() or "unknown"


def recorded_sample(size: int, seed: int, floor: int, status: dict[str, str]) -> dict:
    """The recorded sample, or a new one drawn and recorded; refuses other parameters than the record's."""
    if RECORD.exists():
        record = json.loads(RECORD.read_text())
        if (record["size"], record["seed"], record["floor"]) != (size, seed, floor):
            raise SystemExit(f"mutate_sample: {RECORD} holds the sample of --size {record['size']} --seed "
                             f"{record['seed']} --floor {record['floor']}: continue it with those, or delete the "
                             f"file to draw anew")
        return record
    population = Counter(module_of(m) for m in status)
    record = {"size": size, "seed": seed, "floor": floor, "commit": git_commit(), "mutants": len(status),
              "population": dict(sorted(population.items())), "names": draw(list(status), size, seed, floor)}
    RECORD.write_text(json.dumps(record, indent=1) + "\n")
    return record


def run(size: int, seed: int, floor: int, chunk: int, limit: int | None, children: int = 1) -> None:
    status = all_mutants()
    record = recorded_sample(size, seed, floor, status)
    chosen = [m for m in record["names"] if status.get(m) == "not checked"]
    print(f"sample of {len(record['names'])} (seed {seed}, recorded at {record['commit']}): {len(chosen)} still to "
          f"test", flush=True)
    if limit is not None:
        chosen = chosen[:limit]
    for start in range(0, len(chosen), chunk):
        names = chosen[start:start + chunk]
        subprocess.run([*MUTMUT, "run", "--max-children", str(children), *names], check=False,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        print(f"tested {min(start + chunk, len(chosen))} / {len(chosen)}", flush=True)


def _rate(killed: int, tested: int, digits: int = 0) -> str:
    if not tested:
        return "–"
    low, high = wilson_interval(killed, tested)
    return f"{killed / tested:.{digits}%} [{low:.{digits}%}, {high:.{digits}%}]"


def report() -> None:
    if not RECORD.exists():
        raise SystemExit(f"mutate_sample: no recorded sample ({RECORD}): run `tools/mutate_sample.py run` first")
    record = json.loads(RECORD.read_text())
    status = all_mutants()
    population = record["population"]
    per_module: dict[str, Counter] = defaultdict(Counter)
    for m in record["names"]:
        per_module[module_of(m)][status.get(m, "gone")] += 1
    print(f"{record['mutants']} mutants at {record['commit']}; the sample of --size {record['size']} --seed "
          f"{record['seed']} --floor {record['floor']}: {len(record['names'])} mutants\n")
    print("| module | mutants | sampled | killed | survived | no tests | not run | kill rate [95 % CI] |")
    print("|---|---|---|---|---|---|---|---|")
    total, weighted, weight = Counter(), 0.0, 0
    for module in sorted(population):
        c = per_module[module]
        total.update(c)
        killed, tested = sum(c[s] for s in KILLED), sum(c[s] for s in KILLED | AGAINST)
        if tested:
            weighted += population[module] * killed / tested
            weight += population[module]
        print(f"| `{module}` | {population[module]} | {sum(c.values())} | {killed} | {c['survived']} | "
              f"{c['no tests']} | {c['not checked']} | {_rate(killed, tested)} |")
    killed, tested = sum(total[s] for s in KILLED), sum(total[s] for s in KILLED | AGAINST)
    print(f"| **all** | {record['mutants']} | {len(record['names'])} | {killed} | {total['survived']} | "
          f"{total['no tests']} | {total['not checked']} | **{_rate(killed, tested, 1)}** |")
    if weight:
        print(f"\nweighted by each module's mutants (the {weight} of the modules tested so far): "
              f"{weighted / weight:.1%}")
    other = {s: n for s, n in total.items() if s not in KILLED | AGAINST | {"not checked"}}
    if other:
        print(f"\nother statuses (left out of the rate): {other}")
    print("\nsampled survivors and mutants without tests:\n")
    for m in record["names"]:
        if status.get(m) in AGAINST:
            print(f"- `{m}` ({status[m]})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("command", choices=("run", "report"))
    parser.add_argument("--size", type=int, default=SIZE, help="about how many mutants to draw in all")
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--floor", type=int, default=FLOOR, help="at least this many mutants of every module")
    parser.add_argument("--chunk", type=int, default=100, help="mutants per `mutmut run`")
    parser.add_argument("--limit", type=int, default=None, help="test at most this many more in this run")
    parser.add_argument("--children", type=int, default=1, help="mutants tested at once (one process each)")
    args = parser.parse_args()
    for key in ("size", "chunk", "children"):
        if getattr(args, key) < 1:
            raise SystemExit(f"mutate_sample: --{key}: expected a positive number, got {getattr(args, key)}")
    if args.floor < 0 or (args.limit is not None and args.limit < 0):
        raise SystemExit("mutate_sample: --floor and --limit: expected numbers >= 0")
    if args.command == "run":
        run(args.size, args.seed, args.floor, args.chunk, args.limit, args.children)
    else:
        report()


if __name__ == "__main__":
    main()
