"""Hashes of the trajectories of eight representative runs, to show that a refactor changes no flight.

    .venv/bin/python tools/trajectory_hashes.py [--out FILE] [--check FILE]

Each run is short (2-4 s simulated); its hash is SHA-256 over every array of `RunResult.trajectory`
(names sorted, raw bytes; `solve_time`, a wall time, left out); `--metrics` adds the metrics that do
not measure wall time (a change that adds a metric then changes the hash).  `--out` writes the hashes
as JSON; `--check FILE` compares with hashes written before and exits 1 on any difference.  Hashes
are exact bit patterns: compare runs made on the same machine and library versions.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys

import numpy as np

#: (label, scenario, overrides): the thesis on MuJoCo and on its two models, the separating rule's swarm,
#: and every realism piece on
RUNS = (
    ("thesis_case1_mujoco", "thesis/case1", ["duration=3.0"]),
    ("thesis_case2_mujoco", "thesis/case2", ["duration=3.0"]),
    ("thesis_case4_mujoco", "thesis/case4", ["duration=3.0"]),
    ("thesis_case2_linear", "thesis/case2", ["duration=4.0", "plant=linear"]),
    ("thesis_case3_nonlinear", "thesis/case3", ["duration=4.0", "plant=nonlinear"]),
    ("swarm_circle16", "swarm/circle16", ["duration=2.0"]),
    ("swarm_forest8_linear", "swarm/forest8", ["duration=2.0", "plant=linear"]),
    ("realism_case2", "thesis/case2", [
        "duration=3.0", "sensing.position_noise=0.05", "sensing.velocity_noise=0.05",
        "sensing.attitude_noise=0.01", "sensing.estimator=kalman", "communication.delay=0.1",
        "communication.loss=0.2",
        'faults=[{agent = 2, time = 1.0, kind = "silent"}, {agent = 3, time = 2.0, kind = "motor_out"}]',
        "physics.wind=[2.0, 0.0, 0.0]", "physics.gust=1.0", "physics.downwash=true", "physics.ground_effect=true"]),
)

WALL_METRICS = ("wall_time_s", "realtime_factor", "solve_time")


def _strip(value):
    """The metrics without anything that measures wall time."""
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in sorted(value.items())
                if not any(k.startswith(w) for w in WALL_METRICS)}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def trajectory_hash(result, metrics: bool = False) -> str:
    digest = hashlib.sha256()
    for name in sorted(result.trajectory):
        if name == "solve_time":
            continue  # wall time
        array = np.ascontiguousarray(result.trajectory[name])
        digest.update(name.encode())
        digest.update(str(array.dtype).encode() + str(array.shape).encode())
        digest.update(array.tobytes())
    if metrics:
        digest.update(json.dumps(_strip(result.metrics), sort_keys=True, default=str).encode())
    return digest.hexdigest()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="write the hashes to this JSON file")
    parser.add_argument("--check", help="compare with the hashes of this JSON file; exit 1 on a difference")
    parser.add_argument("--metrics", action="store_true", help="hash the metrics too (those not of wall time)")
    args = parser.parse_args(argv)
    from mjdmc.run import load_scenario, simulate

    hashes = {}
    for label, name, overrides in RUNS:
        hashes[label] = trajectory_hash(simulate(load_scenario(name, overrides)), args.metrics)
        print(f"{label:26s} {hashes[label]}", flush=True)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(hashes, f, indent=1)
    if args.check:
        with open(args.check) as f:
            before = json.load(f)
        differ = [k for k in before if hashes.get(k) != before[k]]
        print("identical" if not differ else "differ: " + ", ".join(differ))
        return 1 if differ else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
