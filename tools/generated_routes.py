"""Scenario files flown on both per-axis routes (`control.solver = "proxqp"` and `"compiled"`), side by side.

    .venv/bin/python tools/generated_routes.py FILE.toml [FILE.toml ...]

For scenarios other than the thesis' (e.g. `mjdmc generate ... --seed S`): prints per file and route the
closest pair, the quad contacts, the time to the goals and the wall time (docs/routes.md).
"""

from __future__ import annotations

import sys

from mjdmc.run import load_scenario, simulate


def main() -> None:
    for path in sys.argv[1:]:
        cells = []
        for route in ("proxqp", "compiled"):
            m = simulate(load_scenario(path, [f"control.solver={route}"])).metrics
            goal = m.get("time_to_goal_s")
            cells.append(f"{route}: closest pair {m['min_pair_distance_m']:.3f} m, quad contacts {m['quad_contacts']}, "
                         f"goals at {'—' if goal is None else f'{goal:.2f} s'}, wall {m['wall_time_s']:.1f} s")
        print(f"{path}: " + "; ".join(cells), flush=True)


if __name__ == "__main__":
    main()
