"""Closed-loop speed of two checkouts of mjdmc side by side, in one run (alternating subprocesses).

    .venv/bin/python tools/bench_versions.py OLD_CHECKOUT NEW_CHECKOUT [--agents 4 16 64]
        [--scenes crowded spread] [--timestep 0.004166666666666667] [--duration 10] [--repeats 5]
        [--mujoco-alone]

Each measurement is one subprocess with PYTHONPATH set to the checkout, flying
`ring_scenario(N, timestep, duration, scene)` (`mjdmc.apps.bench_scene`) through
`mjdmc.run.simulate` and printing its loop wall time; the two checkouts take
turns, so machine load affects both alike.  Prints, per scene and N, the
median wall times, real-time factors and the ratio new / old.  A speed comparison needs both
to fly the same trajectories: where the new checkout's default readings differ, give it the
old one's with --new-control (e.g. setpoint_start=measured against checkouts before it became
"previous"); the closest pair and softened-problem columns show whether they do.  With --mujoco-alone each
measurement is `mjdmc.apps.bench.mujoco_only` instead (the same scene stepped by MuJoCo alone under hover
thrust, as each checkout steps it).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

PROBE = """
import json, os, sys
if os.path.isdir(os.path.join(os.environ["PYTHONPATH"], "mjdmc", "apps")):
    from mjdmc.apps.bench_scene import ring_scenario
else:  # checkouts before the apps folder
    from mjdmc.bench_scene import ring_scenario
from dataclasses import replace
from mjdmc.run import simulate
n, timestep, duration, scene = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
scenario = ring_scenario(n, timestep, duration, scene)
control = json.loads(sys.argv[5])
if control:
    scenario = replace(scenario, control=replace(scenario.control, **control))
if sys.argv[6] == "mujoco":
    from mjdmc.apps.bench import mujoco_only
    print(json.dumps({"wall": mujoco_only(n, timestep, duration, scene), "min_pair": float("nan"), "softened": 0}))
else:
    m = simulate(scenario).metrics
    print(json.dumps({"wall": m["wall_time_s"], "min_pair": m["min_pair_distance_m"],
                      "softened": m["softened_problems"]}))
"""


def measure(checkout: str, n: int, timestep: float, duration: float, scene: str, control: dict,
            what: str = "loop") -> dict:
    env = dict(os.environ, PYTHONPATH=checkout, MUJOCO_GL="disable")
    out = subprocess.run([sys.executable, "-c", PROBE, str(n), repr(timestep), repr(duration), scene,
                          json.dumps(control), what], env=env, capture_output=True, text=True, check=True, cwd="/tmp")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old")
    parser.add_argument("new")
    parser.add_argument("--agents", type=int, nargs="+", default=[4, 16, 64])
    parser.add_argument("--scenes", nargs="+", default=["crowded", "spread"])
    parser.add_argument("--timestep", type=float, default=1 / 240)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--new-control", action="append", default=[], metavar="KEY=VALUE",
                        help="a [control] setting of the new checkout's runs only (a string), e.g. "
                             "setpoint_start=measured to fly the reading the old checkout has, so that both fly "
                             "the same trajectories")
    parser.add_argument("--mujoco-alone", action="store_true",
                        help="time MuJoCo alone stepping the scene (mjdmc.apps.bench.mujoco_only), not the closed loop")
    args = parser.parse_args()
    what = "mujoco" if args.mujoco_alone else "loop"
    new_control = dict(item.split("=", 1) for item in args.new_control)
    print("| scene | N | old wall [s] (× real time) | new wall [s] (× real time) | new / old | "
          "min pair old / new [m] | softened problems old / new |")
    print("|---|---|---|---|---|---|---|")
    for scene in args.scenes:
        for n in args.agents:
            runs = {"old": [], "new": []}
            for _ in range(args.repeats):
                for which in ("old", "new"):
                    runs[which].append(measure(getattr(args, which), n, args.timestep, args.duration, scene,
                                               new_control if which == "new" else {}, what))
            wall = {k: statistics.median(r["wall"] for r in v) for k, v in runs.items()}
            first = {k: v[0] for k, v in runs.items()}
            print(f"| {scene} | {n} | {wall['old']:.2f} ({args.duration / wall['old']:.1f}) | "
                  f"{wall['new']:.2f} ({args.duration / wall['new']:.1f}) | {wall['new'] / wall['old']:.2f} | "
                  f"{first['old']['min_pair']:.3f} / {first['new']['min_pair']:.3f} | "
                  f"{first['old']['softened']} / {first['new']['softened']} |", flush=True)


if __name__ == "__main__":
    main()
