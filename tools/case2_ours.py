"""Every Case 2 file of the thesis as written and with two options of ours, side by side (docs/readings.md).

    .venv/bin/python tools/case2_ours.py [--plant mujoco] [--duration 120] [--set KEY=VALUE ...]

"Ours" is `avoidance.rule = "side"` (the side of the conflict decides which bound of Table 5.1 a row takes,
docs/avoidance.md) with `control.tilt_limit = 0.245` (rows on the predicted tilt at the thesis' own
small-angle condition, Appendix C: the sine's error passes 1 % at about 0.245 rad); `--set` replaces or
adds options to it.  Prints per file the closest pair, the largest tilt, the quad contacts and the
consensus time of both, and whether each is safe (no pair closer than 2 r_s, no contact).
"""

from __future__ import annotations

import argparse

from mjdmc.resources import resolve_scenario
from mjdmc.run import load_scenario, simulate

FILES = ("case2", "case2_close", "case2_far", "case2_alpha_0", "case2_alpha_0.9", "case2_lambda_z_1.1",
         "case2_3d_formation", "case2_5agents_a", "case2_5agents_b", "case2_spanning_tree",
         "case2_strongly_connected")
OURS = ("avoidance.rule=side", "control.tilt_limit=0.245")


def outcome(name: str, overrides: list[str]) -> str:
    try:
        result = simulate(load_scenario(resolve_scenario(f"thesis/{name}"), overrides))
    except Exception as error:  # a run that stops (MuJoCo's instability) is an outcome too
        return f"stopped: {str(error).splitlines()[0][:70]}"
    m = result.metrics
    safe = m["min_pair_distance_m"] >= 2 * result.scenario.avoidance.safety_radius and m["quad_contacts"] == 0
    consensus = m["consensus_time_s"]
    return (f"{'safe' if safe else 'violated'} {m['min_pair_distance_m']:.3f} m, tilt "
            f"{max(m['max_abs_roll_rad'], m['max_abs_pitch_rad']):.3f} rad, contacts {m['quad_contacts']}, "
            f"consensus {'—' if consensus is None else f'{consensus:.1f} s'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plant", default="mujoco")
    parser.add_argument("--duration", type=float, default=120.0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    common = [f"plant={args.plant}", f"duration={args.duration}"]
    ours = {o.split("=")[0]: o for o in OURS} | {o.split("=")[0]: o for o in args.set}
    print(f"{args.plant}, {args.duration:g} s; ours: {', '.join(ours.values())}")
    for name in FILES:
        print(f"{name}: as written {outcome(name, common)}; ours {outcome(name, [*common, *ours.values()])}",
              flush=True)


if __name__ == "__main__":
    main()
