"""Why are some coupled problems "inexact"?  The control run of docs/avoidance.md, "The coupled problems' route".

    .venv/bin/python tools/inexact_probe.py [--agents 16] [--duration 10]

Records the coupled problems of the benchmark swap (`mjdmc.apps.bench.record_coupled`), solves each on the
compiled route, and for every "inexact" one (a Newton QP without a solution) prints the least relaxation
s* of its rows over the shrunk box (HiGHS, `RelaxationLp`), whether 1.000001 s* + 1e-4 is under the
kernel's threshold (so phase 1 did not relax them), and the status once the rows are relaxed by that much.
"""

from __future__ import annotations

import argparse

from mjdmc.apps.bench import record_coupled
from mjdmc.control.optimization.compiled import solve_moves_compiled
from mjdmc.control.optimization.kernel import KernelSettings
from mjdmc.control.optimization.problem import MoveBatch, Rows
from mjdmc.control.optimization.relaxation import RelaxationLp


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, default=16)
    parser.add_argument("--duration", type=float, default=10.0)
    args = parser.parse_args()
    settings, lp = KernelSettings(), RelaxationLp()
    problems = record_coupled(args.agents, 1 / 240, args.duration)
    inexact = under = fixed = 0
    for _, one in problems:
        if solve_moves_compiled(one, settings).status[0] != "inexact":
            continue
        inexact += 1
        margin = settings.interior * (one.upper[0] - one.lower[0])
        rows = one.rows
        s, _ = lp.solve(rows.matrix[0], rows.low[0], rows.high[0], one.lower[0] + margin, one.upper[0] - margin)
        relax = s * (1 + 1e-6) + 1e-4
        under += relax <= settings.relaxation_threshold
        relaxed = MoveBatch(one.hessian, one.linear, one.lower, one.upper,
                            Rows(rows.matrix, rows.low - relax, rows.high + relax))
        status = solve_moves_compiled(relaxed, settings).status[0]
        fixed += status == "optimal"
        print(f"s* = {s:.2e}  relaxation {relax:.2e} {'<=' if relax <= settings.relaxation_threshold else '>'} "
              f"threshold  relaxed: {status}")
    print(f"{len(problems)} coupled problems, {inexact} inexact; of these {under} under the threshold, "
          f"{fixed} optimal once relaxed")


if __name__ == "__main__":
    main()
