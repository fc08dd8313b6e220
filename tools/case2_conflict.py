"""Case 2's closest pair under the thesis files' readings, and the control runs that show its cause (docs/readings.md).

    .venv/bin/python tools/case2_conflict.py [--plant linear] [--duration 60]

Flies `thesis/case2` as written and with one thing changed at a time: every agent seen instead of the
graph's neighbours (range sensing over 100 m), the rows on the prediction instead of the moves' own
effect, u^-(0) the hold input instead of zero.  Prints for each the closest pair (which, when, where),
the largest tilt and the softened share; then, for the file as written, agent Q3's y (its one
predetermined direction) from 3 to 4.75 s, whether its rows were active, and its distance from the origin.
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

from mjdmc.resources import resolve_scenario
from mjdmc.run import load_scenario, simulate

VARIANTS = (
    ("as written", []),
    ("every agent seen (range sensing, 100 m)", ["avoidance.neighbours=range", "avoidance.sensing_range=100"]),
    ("rows on the prediction", ["avoidance.bound=prediction"]),
    ("u^-(0) = hold", ["control.initial_input=hold"]),
)


def closest_pair(position: np.ndarray, time: np.ndarray) -> tuple[float, str, float, int, int, int]:
    """(distance [m], "Qi-j", time [s], i, j, sample) of the closest pair over the run."""
    best = (np.inf, "", 0.0, 0, 0, 0)
    for i, j in itertools.combinations(range(position.shape[1]), 2):
        r = np.linalg.norm(position[:, i] - position[:, j], axis=1)
        k = int(r.argmin())
        if r[k] < best[0]:
            best = (float(r[k]), f"Q{i + 1}-{j + 1}", float(time[k]), i, j, k)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plant", default="linear")
    parser.add_argument("--duration", type=float, default=60.0)
    args = parser.parse_args()
    path = resolve_scenario("thesis/case2")
    written = None
    for label, changes in VARIANTS:
        result = simulate(load_scenario(path, [f"plant={args.plant}", f"duration={args.duration}", *changes]))
        m, traj = result.metrics, result.trajectory
        r, pair, t, i, j, k = closest_pair(traj["position"], traj["time"])
        tilt = max(m["max_abs_roll_rad"], m["max_abs_pitch_rad"])
        print(f"{label}: closest {pair} {r:.3f} m at {t:.2f} s (Q{i + 1} at {np.round(traj['position'][k, i], 2)}, "
              f"Q{j + 1} at {np.round(traj['position'][k, j], 2)}), tilt {tilt:.3f} rad, softened share "
              f"{m['softened_share']:.3f}")
        written = written or traj
    time, y = written["time"], written["position"][:, 2, 1]
    active = written["constraint_active"][:, 2, 1]
    print("as written, Q3 (its rows bound y):")
    for s in np.arange(3.0, 4.76, 0.25):
        k = int(np.searchsorted(time, s - 1e-9))
        print(f"  t = {time[k]:.2f} s: y = {y[k]:.2f} m, rows active {bool(active[k])}, "
              f"distance from the origin in x-y {np.linalg.norm(written['position'][k, 2, :2]):.2f} m")


if __name__ == "__main__":
    main()
