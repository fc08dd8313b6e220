"""The compiled kernel of two checkouts side by side on the same recorded problems (alternating subprocesses).

    .venv/bin/python tools/bench_kernel_versions.py OLD_CHECKOUT NEW_CHECKOUT [--agents 16] [--duration 10]
        [--repeats 5]

Records the per-axis problems with an active output constraint of the crowded ring
(`mjdmc.apps.bench.record_constrained`, N agents, 240 Hz, flown by this process's mjdmc) once, then
replays all of them, one at a time, through each checkout's `solve_moves_compiled` in a subprocess with
PYTHONPATH set to it; the checkouts take turns `--repeats` times, so machine load affects both alike.
Prints each checkout's median time per problem (wrapped: the Python call included, as `mjdmc bench`'s
solver table measures it; and the compiled loop `_solve_batch` alone, which the difference leaves to the
call), the ratio new / old, and how far the two checkouts' answers part: problems
whose status differs, the largest difference of the moves, and the Newton iterations and QP calls in all.
A closed loop cannot compare two kernels this way: rounding differences grow along a crowded flight
(docs/routes.md), so the two would fly different problems.
"""

from __future__ import annotations

import argparse
import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

PROBE = """
import pickle, sys, time
import numpy as np
import mjdmc
from mjdmc.control.dmc.config import DmcConfig
from mjdmc.control.optimization.compiled import _solve_batch, solve_moves_compiled
problems = pickle.loads(open(sys.argv[1], "rb").read())
settings = DmcConfig().kernel
for batch in problems[:20]:
    solve_moves_compiled(batch, settings)
times, answers = [], []
for batch in problems:
    tic = time.perf_counter()
    solution = solve_moves_compiled(batch, settings)
    times.append(time.perf_counter() - tic)
    answers.append((solution.moves, solution.status, solution.newton_iterations, solution.qp_calls))
s, f = settings, np.ascontiguousarray  # the compiled loop alone, called as solve_moves_compiled calls it
rest = (float(s.barrier_weight), float(s.tolerance), int(s.max_newton), float(s.interior),
        float(s.fraction_to_boundary), float(s.armijo), float(s.feasibility), float(s.relaxation_threshold))
loop = []
for b in problems:
    arrays = [f(a, dtype=float) for a in (b.hessian, b.linear, b.lower, b.upper, b.rows.matrix, b.rows.low, b.rows.high)]
    tic = time.perf_counter()
    _solve_batch(*arrays, *rest)
    loop.append(time.perf_counter() - tic)
open(sys.argv[2], "wb").write(pickle.dumps((mjdmc.__file__, (float(np.median(times)), float(np.median(loop))), answers)))
"""


def replay(checkout: Path, problems: Path, out: Path) -> tuple[tuple[float, float], list]:
    env = dict(os.environ, PYTHONPATH=str(checkout))
    # run outside any checkout: `python -c` puts the working directory first on sys.path
    subprocess.run([sys.executable, "-c", PROBE, str(problems), str(out)], env=env, check=True, cwd=out.parent)
    where, median, answers = pickle.loads(out.read_bytes())
    if Path(where).resolve() != (checkout / "mjdmc" / "__init__.py").resolve():
        raise SystemExit(f"bench_kernel_versions: {checkout} imported mjdmc from {where}")
    return median, answers


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--agents", type=int, default=16)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    from mjdmc.apps.bench import record_constrained

    problems = [batch for _, batch in record_constrained(args.agents, 1 / 240, args.duration, "crowded")]
    with tempfile.TemporaryDirectory() as tmp:
        recorded, out = Path(tmp) / "problems.pkl", Path(tmp) / "answers.pkl"
        recorded.write_bytes(pickle.dumps(problems))
        medians = {"old": [], "new": []}
        answers = {}
        for _ in range(args.repeats):
            for name in ("old", "new"):
                median, answers[name] = replay(getattr(args, name), recorded, out)
                medians[name].append(np.array(median) * 1e6)
    (old, old_loop), (new, new_loop) = (np.median(medians[k], axis=0) for k in ("old", "new"))
    status = sum(a[1] != b[1] for a, b in zip(answers["old"], answers["new"]))
    moves = max(float(np.abs(a[0] - b[0]).max()) for a, b in zip(answers["old"], answers["new"]))
    totals = {name: (int(sum(a[2].sum() for a in answers[name])), int(sum(a[3].sum() for a in answers[name])))
              for name in answers}
    print(f"{len(problems)} constrained per-axis problems of the crowded ring, N = {args.agents}, "
          f"{args.duration:g} s at 240 Hz; medians of {args.repeats} alternating replays")
    for name, wrapped, alone in (("old", old, old_loop), ("new", new, new_loop)):
        runs = ", ".join(f"{m[0]:.1f}" for m in medians[name])
        print(f"{name} {getattr(args, name)}: median {wrapped:.1f} us per problem (runs: {runs}); the compiled loop "
              f"alone {alone:.1f} us, the Python call {wrapped - alone:.1f} us")
    print(f"new / old: {new / old:.3f} (the compiled loop alone {new_loop / old_loop:.3f})")
    print(f"status differs in {status} problems; largest |moves new - old|: {moves:.2e}")
    print(f"Newton iterations old / new: {totals['old'][0]} / {totals['new'][0]}; "
          f"QP calls old / new: {totals['old'][1]} / {totals['new'][1]}")


if __name__ == "__main__":
    main()
