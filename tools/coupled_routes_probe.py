"""The coupled x-y-z problems of one flight, solved again by the compiled kernel and by the NumPy kernel
with DAQP, side by side (docs/arena.md, "The move problems' solver").

    .venv/bin/python tools/coupled_routes_probe.py arena/swap32 --method cbf --seed 18 --duration 13 \
        [--route daqp] [--out probe.json]

Flies the scenario (`--route`: the route flown, which decides the problems met) and records every
coupled problem through the DMC team's problem hook; then solves each one by both routes, each problem
slot with its own persistent DAQP state in the recorded order, and counts per route the softened
problems, the problems in which a DAQP QP returned no solution, and, over the softened ones, which
route ends at the lower barrier cost J = 1/2 du'H du + c'du - mu sum ln(box) (the problem both solve).
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def _cost(batch, x: np.ndarray, mu: float) -> float:
    H, c, lower, upper = batch.hessian[0], batch.linear[0], batch.lower[0], batch.upper[0]
    return float(0.5 * x @ H @ x + c @ x - mu * np.sum(np.log(upper - x) + np.log(x - lower)))


def main(argv=None) -> dict:
    from mjdmc.control.dmc.config import DmcConfig
    from mjdmc.control.dmc.problems import COUPLED
    from mjdmc.control.multiagent.team import dmc_controller
    from mjdmc.control.optimization.compiled import solve_moves_compiled
    from mjdmc.control.optimization.kernel import ProblemSlot, solve_moves
    from mjdmc.run import load_scenario, simulate

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--method", default="cbf")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--route", default="daqp")
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    overrides = [f"avoidance.method={args.method}", f"seed={args.seed}", "start_jitter=0.001",
                 f"control.coupled_solver={args.route}"]
    overrides += [] if args.duration is None else [f"duration={args.duration!r}"]
    scenario = load_scenario(args.scenario, overrides)
    recorded = []

    def hook(group, agents):
        for p in range(group.batch.size):
            if int(group.slot[p]) == COUPLED:
                recorded.append((int(agents[group.agent[p]]), group.batch.take([p])))

    simulate(scenario, controller=lambda flown, built, links=None: dmc_controller(flown, built, links,
                                                                                    problem_hook=hook))
    settings = DmcConfig().kernel
    slots: dict[int, ProblemSlot] = {}
    counts = {"problems": len(recorded), "softened_compiled": 0, "softened_daqp": 0, "daqp_no_solution": 0,
              "daqp_no_solution_softened": 0, "softened_lower_cost_compiled": 0, "softened_lower_cost_daqp": 0,
              "newton_median_softened_compiled": None, "newton_median_softened_daqp": None}
    newton = {"compiled": [], "daqp": []}
    for agent, batch in recorded:
        slot = slots.setdefault(agent, ProblemSlot("daqp"))
        failed = []
        solve = slot.qp.solve

        def counted(*qp, solve=solve, failed=failed):
            x = solve(*qp)
            failed.append(x is None)
            return x

        slot.qp.solve = counted
        numpy_route = solve_moves(batch, [slot], settings)
        slot.qp.solve = solve
        compiled = solve_moves_compiled(batch, settings)
        counts["daqp_no_solution"] += any(failed)
        counts["softened_compiled"] += compiled.status[0] == "softened"
        counts["softened_daqp"] += numpy_route.status[0] == "softened"
        if compiled.status[0] == "softened" and numpy_route.status[0] == "softened":
            counts["daqp_no_solution_softened"] += any(failed)
            a = _cost(batch, compiled.moves[0], settings.barrier_weight)
            b = _cost(batch, numpy_route.moves[0], settings.barrier_weight)
            tol = 1e-6 * max(1.0, abs(a), abs(b))
            counts["softened_lower_cost_compiled"] += a < b - tol
            counts["softened_lower_cost_daqp"] += b < a - tol
            newton["compiled"].append(int(compiled.newton_iterations[0]))
            newton["daqp"].append(int(numpy_route.newton_iterations[0]))
    for route, its in newton.items():
        counts[f"newton_median_softened_{route}"] = float(np.median(its)) if its else None
    result = {"scenario": args.scenario, "method": args.method, "seed": args.seed, "route_flown": args.route,
              "duration_s": scenario.duration, **counts}
    print(json.dumps(result, indent=1))
    if args.out:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=1)
    return result


if __name__ == "__main__":
    main()
