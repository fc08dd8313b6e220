"""Which bound of Table 5.1 each agent's Case 2 row takes, period by period (docs/readings.md, "What the
thesis' files reproduce").

    .venv/bin/python tools/case2_rows.py [thesis/case2] [--duration 8] [--set KEY=VALUE ...]

Flies the file on the linear model and prints, per agent, the runs of control periods in which its row
(in its predetermined direction, the tightest over its neighbours) is a cap (x_max = sigma_1: "cap"), a
floor ("floor"; for z a floor above the ground, Table 5.1 (b), (d)), both, only z >= 0 ("ground": (c), (e),
(f), (h)), or absent ("-"), with the bound's first and last value in each run (the cap's where there is
one) [m], and the agent's lowest and highest altitude.  Rows over the whole horizon only
(`avoidance.rows = "horizon"`, the thesis' files').
"""

from __future__ import annotations

import argparse

import numpy as np

from mjdmc.control.avoidance.thesis_cases import Case2
from mjdmc.resources import resolve_scenario
from mjdmc.run import RunResult, load_scenario, simulate


def record(scenario_name: str, overrides: list[str]) -> tuple[list[tuple], RunResult]:
    """Fly with Case 2's rows recorded: per call (time [s], the agents stepped, lower (N,), upper (N,) in
    each agent's direction, +-inf where it has no row)."""
    rows_of, calls = Case2.rows, []

    def recording(rule, knowledge):
        out = rows_of(rule, knowledge)
        lower, upper = np.full(rule.direction.shape, -np.inf), np.full(rule.direction.shape, np.inf)
        for agent, weights, low, high in zip(knowledge.agents[out.agent], out.weights, out.lower, out.upper):
            if weights[rule.direction[agent]] == 1.0:
                lower[agent], upper[agent] = max(lower[agent], low), min(upper[agent], high)
        calls.append((knowledge.time, knowledge.agents.copy(), lower, upper))
        return out

    scenario = load_scenario(resolve_scenario(scenario_name), ["plant=linear", *overrides])
    if scenario.avoidance.method != "case2" or scenario.avoidance.rows != "horizon":
        raise SystemExit(f"{scenario_name}: expected avoidance.method = \"case2\" with avoidance.rows = \"horizon\", "
                         f"got {scenario.avoidance.method!r} with {scenario.avoidance.rows!r}")
    Case2.rows = recording
    try:
        result = simulate(scenario)
    finally:
        Case2.rows = rows_of
    return calls, result


def runs(kinds: list[str], values: list[float], times: list[float]) -> list[str]:
    """Run-length text of one agent's row kinds over the periods."""
    out, start = [], 0
    for k in range(1, len(kinds) + 1):
        if k == len(kinds) or kinds[k] != kinds[start]:
            span = f"{times[start]:.2f}" if k - 1 == start else f"{times[start]:.2f}-{times[k - 1]:.2f}"
            bound = "" if kinds[start] == "-" else f" {values[start]:.2f}..{values[k - 1]:.2f} m"
            out.append(f"{kinds[start]} {span} s ({k - start}){bound}")
            start = k
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="thesis/case2")
    parser.add_argument("--duration", type=float, default=8.0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    calls, result = record(args.scenario, [f"duration={args.duration}", *args.set])
    directions = result.scenario.avoidance.directions
    z = result.trajectory["position"][:, :, 2]
    for agent, direction in enumerate(directions):
        kinds, values, times = [], [], []
        for time, agents, lower, upper in calls:
            if agent not in agents:
                continue
            low, high = lower[agent], upper[agent]
            ground = direction == "z" and low == 0.0
            floor = np.isfinite(low) and not ground
            kinds.append("cap and floor" if np.isfinite(high) and floor else "cap" if np.isfinite(high)
                         else "floor" if floor else "ground" if ground else "-")
            values.append(high if np.isfinite(high) else low)
            times.append(time)
        print(f"Q{agent + 1} ({direction}; z from {z[:, agent].min():.2f} to {z[:, agent].max():.2f} m): "
              + "; ".join(runs(kinds, values, times)))


if __name__ == "__main__":
    main()
