"""Benchmark: the two ProxSuite routes on the QPs a real Case 2 flight poses.

    .venv/bin/python tools/bench_solvers.py [--duration 10]

Flies `scenarios/thesis/case2.toml` for --duration seconds, records every QP
that the move optimisers hand to their backend (all agents and axes), then
replays the same sequence through (a) the persistent, warm-started
`ProxqpBackend` (the default) and (b) `qpsolvers.solve_qp(..., solver="proxqp")`
(a fresh ProxSuite problem per call).  Prints median and p99 time per QP,
the ratio, how many each failed, and how far apart their solutions are.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

import mjdmc.control.qp_backend as qp_backend
from mjdmc.run import load_scenario, simulate

ROOT = Path(__file__).resolve().parents[1]


def record(duration: float) -> list[tuple]:
    problems = []
    original = qp_backend.ProxqpBackend.solve

    def recording(self, H, g, l, u, lb=None, ub=None):
        problems.append((id(self), self.C, H.copy(), g.copy(), l.copy(), u.copy(),
                         None if lb is None else lb.copy(), None if ub is None else ub.copy()))
        return original(self, H, g, l, u, lb, ub)

    qp_backend.ProxqpBackend.solve = recording
    try:
        simulate(load_scenario(ROOT / "scenarios" / "thesis" / "case2.toml", [f"duration={duration}"]))
    finally:
        qp_backend.ProxqpBackend.solve = original
    return problems


def replay(problems, make):
    backends, times, xs = {}, [], []
    for key, C, H, g, l, u, lb, ub in problems:
        backend = backends.setdefault(key, make(C))
        t = time.perf_counter()
        x = backend.solve(H, g, l, u, lb, ub)
        times.append(time.perf_counter() - t)
        xs.append(x)
    return np.array(times), xs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0)
    args = parser.parse_args()
    problems = record(args.duration)
    routes = {
        "ProxqpBackend (persistent, warm start)": qp_backend.ProxqpBackend,
        "qpsolvers.solve_qp(solver='proxqp')": lambda C: qp_backend.QpsolversBackend("proxqp", C),
    }
    results = {name: replay(problems, make) for name, make in routes.items()}
    print(f"{len(problems)} QPs from {args.duration} s of case2; {platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}")
    print("| route | median [us] | p99 [us] | failed |")
    print("|---|---|---|---|")
    base = None
    for name, (times, xs) in results.items():
        failed = sum(x is None for x in xs)
        print(f"| {name} | {np.median(times) * 1e6:.0f} | {np.percentile(times, 99) * 1e6:.0f} | {failed} |")
        base = base if base is not None else np.median(times)
    (ta, xa), (tb, xb) = results.values()
    both = [(a, b) for a, b in zip(xa, xb) if a is not None and b is not None]
    diff = max((np.max(np.abs(a - b)) for a, b in both), default=float("nan"))
    print(f"\nmedian ratio qpsolvers / persistent: {np.median(tb) / np.median(ta):.1f}x; "
          f"largest solution difference where both solved: {diff:.2e}")


if __name__ == "__main__":
    main()
