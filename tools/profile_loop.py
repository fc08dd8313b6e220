"""Profile the closed loop on the benchmark ring with pyinstrument (docs/profile.md).

    .venv/bin/python tools/profile_loop.py [--agents 16] [--scene crowded] [--timestep 0.002] [--duration 10]
                                           [--out FILE]

Builds `mjdmc.apps.bench_scene.ring_scenario(agents, timestep, duration, scene)`,
flies it under pyinstrument and writes the call tree (text).  Run from an
older checkout (with this file and `mjdmc/bench_scene.py` copied in) for a
"before" profile, as docs/profile.md describes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pyinstrument import Profiler

from mjdmc.apps.bench_scene import ring_scenario
from mjdmc.run import simulate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, default=16)
    parser.add_argument("--scene", default="crowded", help="crowded or spread (mjdmc.apps.bench_scene)")
    parser.add_argument("--timestep", type=float, default=0.002)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    scenario = ring_scenario(args.agents, args.timestep, args.duration, args.scene)
    profiler = Profiler(interval=0.0005)
    profiler.start()
    result = simulate(scenario)
    profiler.stop()
    text = (f"{args.scene} ring of {args.agents}, physics {args.timestep} s, {args.duration:g} s simulated: loop wall "
            f"{result.metrics['wall_time_s']:.2f} s (under the profiler)\n\n"
            + profiler.output_text(unicode=True, color=False, show_all=False))
    if args.out:
        args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
