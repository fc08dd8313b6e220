"""The constrained per-axis problems of a thesis flight, recorded and solved again by both kernels.

    .venv/bin/python tools/recorded_axis_problems.py case1 case2 [--duration 3] [--feasibility 1e-7]

Each file of `scenarios/thesis/` is flown `--duration` seconds (its own readings, MuJoCo); every constrained
per-axis problem is recorded through the DMC team's problem hook and solved by the compiled kernel and by the
NumPy kernel with ProxSuite, under `KernelSettings(feasibility=...)`.  Prints per file: problems, how many
have the same barrier cost to 1e-8 (relative), in how many the compiled one's is higher, and the largest
first-move and median move differences (docs/routes.md, "The same optima").
"""

from __future__ import annotations

import argparse

import numpy as np

from mjdmc.control.multiagent.team import dmc_controller
from mjdmc.control.optimization import compiled
from mjdmc.control.optimization.kernel import KernelSettings, ProblemSlot, solve_moves
from mjdmc.run import load_scenario, simulate


def barrier_cost(batch, b: int, x: np.ndarray, mu: float) -> float:
    """J(du) of (5.6): 1/2 x'Hx + c'x - mu sum ln(ub - x) + ln(x - lb)."""
    H, c, lower, upper = batch.hessian[b], batch.linear[b], batch.lower[b], batch.upper[b]
    return float(0.5 * x @ H @ x + c @ x - mu * np.sum(np.log(upper - x) + np.log(x - lower)))


def compare(name: str, duration: float, feasibility: float) -> str:
    recorded = []

    def record(group, agents):
        if not group.coupled:
            recorded.append(group.batch)

    scenario = load_scenario(f"thesis/{name}", [f"duration={duration}"])
    simulate(scenario, controller=lambda flown, built, links: dmc_controller(flown, built, links,
                                                                             problem_hook=record))
    mu = scenario.control.barrier_weight
    settings = KernelSettings(barrier_weight=mu, feasibility=feasibility)
    same = higher = 0
    first, every = [], []
    for batch in recorded:
        ours = compiled.solve_moves_compiled(batch, settings)
        reference = solve_moves(batch, [ProblemSlot("proxqp") for _ in range(batch.size)], settings)
        first += list(np.abs(ours.moves[:, 0] - reference.moves[:, 0]))
        every += list(np.abs(ours.moves - reference.moves).ravel())
        for b in range(batch.size):
            j_ours, j_ref = barrier_cost(batch, b, ours.moves[b], mu), barrier_cost(batch, b, reference.moves[b], mu)
            equal = abs(j_ours - j_ref) <= 1e-8 * max(1.0, abs(j_ref))
            same += equal
            higher += (not equal) and j_ours > j_ref
    return (f"{name}: {len(first)} problems, same cost {same}, compiled higher {higher}, first move max "
            f"{max(first, default=0):.2g}, median {np.median(every) if every else 0:.2g}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="+")
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--feasibility", type=float, default=KernelSettings().feasibility)
    args = parser.parse_args()
    for name in args.names:
        print(compare(name, args.duration, args.feasibility), flush=True)


if __name__ == "__main__":
    main()
