"""Benchmark: the cost of streaming a run to a Rerun recording.

    .venv/bin/python tools/bench_recording.py [--duration 60] [--repeats 3]

Flies baseline and case2 with and without `--rerun` (to a temporary .rrd)
alternately in one process; prints the median wall time of the loop of
each and their ratio, as a Markdown table.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

from mjdmc.apps.bench import machine
from mjdmc.apps.recording import RerunObserver, RerunTarget
from mjdmc.run import load_scenario, simulate

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    m = machine()
    print(f"machine: {m['processor']}, Python {m['python']}, MuJoCo {m['mujoco']}; {args.duration:g} s simulated, "
          f"median of {args.repeats}\n")
    print("| scenario | without [s] | with recording [s] | ratio | recording size [MB] |\n|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("baseline", "case2"):
            scenario = load_scenario(ROOT / "scenarios" / "thesis" / f"{name}.toml", [f"duration={args.duration}"])
            plain, recorded = [], []
            rrd = Path(tmp) / f"{name}.rrd"
            for _ in range(args.repeats):
                plain.append(simulate(scenario).metrics["wall_time_s"])
                recorded.append(simulate(scenario, observers=[RerunObserver(RerunTarget(path=rrd))]).metrics["wall_time_s"])
            a, b = statistics.median(plain), statistics.median(recorded)
            print(f"| {name} | {a:.2f} | {b:.2f} | {b / a:.2f}× | {rrd.stat().st_size / 1e6:.1f} |")


if __name__ == "__main__":
    main()
