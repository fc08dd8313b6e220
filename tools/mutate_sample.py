"""Mutation score of the core modules from a seeded random sample of mutmut's mutants.

    .venv/bin/python tools/mutate_sample.py run [--size 600] [--seed 16] [--chunk 20]
    .venv/bin/python tools/mutate_sample.py report [--size 600] [--seed 16]

`make mutate` generates every mutant of the modules in `[tool.mutmut]` (pyproject.toml) and
tests them all, one process at a time: for the ~2800 mutants of the core that takes longer than
one working session on two cores.  This tool estimates the score honestly in less: `run` draws
`--size` mutant names uniformly at random (seeded: the same sample every time) from all of
them and has mutmut test exactly those, in the order drawn and in chunks (an interrupted run
keeps what it finished, and what it finished is a random sample too; `mutants/` holds the
results, as for `make mutate`).  `report` prints, per module and in
total, the sampled mutants killed / survived / without tests and the kill rate with its 95 %
Wilson interval, and lists every sampled survivor (`mutmut show NAME` shows one).

A survivor counts against the score; so do mutants that no selected test executes ("no
tests"); timeouts count as killed (the suite noticed); mutants not yet run are left out and
counted.  Run from the checkout's root after `make mutate` has installed the `mutate` extra
(`mutmut run` with a name that matches nothing only generates the mutants and their test map).
"""

from __future__ import annotations

import argparse
import random
import subprocess
import sys
from collections import Counter, defaultdict

from mjdmc.apps.campaign import wilson_interval

MUTMUT = [sys.executable, "-m", "mutmut"]
KILLED = {"killed", "timeout"}
AGAINST = {"survived", "no tests"}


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


def sample(names: list[str], size: int, seed: int) -> list[str]:
    """`size` names drawn at random (seeded), in the order drawn: any first part of it is itself a
    random sample, so a run stopped early still estimates the score without bias."""
    return random.Random(seed).sample(sorted(names), min(size, len(names)))


def module_of(name: str) -> str:
    """mjdmc.control.avoidance.thesis_cases.xǁCase3ǁrows__mutmut_24 -> control/avoidance/thesis_cases.py"""
    return "/".join(name.split(".")[1:-1]) + ".py"


def run(size: int, seed: int, chunk: int) -> None:
    status = all_mutants()
    chosen = [m for m in sample(list(status), size, seed) if status[m] == "not checked"]
    print(f"{len(chosen)} of the {size} sampled mutants still to test", flush=True)
    for start in range(0, len(chosen), chunk):
        names = chosen[start:start + chunk]
        subprocess.run([*MUTMUT, "run", "--max-children", "1", *names], check=False,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        print(f"tested {min(start + chunk, len(chosen))} / {len(chosen)}", flush=True)


def report(size: int, seed: int) -> None:
    status = all_mutants()
    chosen = sample(list(status), size, seed)
    per_module: dict[str, Counter] = defaultdict(Counter)
    population = Counter(module_of(m) for m in status)
    for m in chosen:
        per_module[module_of(m)][status[m]] += 1
    print(f"{len(status)} mutants generated; a seeded sample of {len(chosen)} (seed {seed}):\n")
    print("| module | mutants | sampled | killed | survived | no tests | not run | kill rate [95 % CI] |")
    print("|---|---|---|---|---|---|---|---|")
    total = Counter()
    for module in sorted(population):
        c = per_module[module]
        total.update(c)
        killed, against = sum(c[s] for s in KILLED), sum(c[s] for s in AGAINST)
        tested = killed + against
        low, high = wilson_interval(killed, tested) if tested else (0.0, 1.0)
        rate = f"{killed / tested:.0%} [{low:.0%}, {high:.0%}]" if tested else "–"
        print(f"| `{module}` | {population[module]} | {sum(c.values())} | {killed} | {c['survived']} | "
              f"{c['no tests']} | {c['not checked']} | {rate} |")
    killed, against = sum(total[s] for s in KILLED), sum(total[s] for s in AGAINST)
    low, high = wilson_interval(killed, killed + against) if killed + against else (0.0, 1.0)
    print(f"| **all** | {len(status)} | {len(chosen)} | {killed} | {total['survived']} | {total['no tests']} | "
          f"{total['not checked']} | **{killed / max(1, killed + against):.1%} [{low:.1%}, {high:.1%}]** |")
    other = {s: n for s, n in total.items() if s not in KILLED | AGAINST | {"not checked"}}
    if other:
        print(f"\nother statuses (left out of the rate): {other}")
    print("\nsampled survivors and mutants without tests:\n")
    for m in chosen:
        if status[m] in AGAINST:
            print(f"- `{m}` ({status[m]})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("command", choices=("run", "report"))
    parser.add_argument("--size", type=int, default=600)
    parser.add_argument("--seed", type=int, default=16)
    parser.add_argument("--chunk", type=int, default=20)
    args = parser.parse_args()
    if args.size < 1:
        raise SystemExit("mutate_sample: --size: expected a positive number of mutants")
    if args.command == "run":
        run(args.size, args.seed, args.chunk)
    else:
        report(args.size, args.seed)


if __name__ == "__main__":
    main()
