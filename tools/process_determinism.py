"""Does a scenario fly the same trajectory in two processes?  The control run of docs/avoidance.md, "Determinism".

    .venv/bin/python tools/process_determinism.py [SCENARIO] [--set KEY=VALUE ...]

flies SCENARIO (default swarm/circle8, 4 s) once per coupled-problem solver (compiled, DAQP, ProxSuite) in two fresh
processes each, one with PYTHONHASHSEED=0 and one with PYTHONHASHSEED=1 and a few hundred small arrays
allocated first (another heap layout), and prints the SHA-1 of each run's positions and whether the two
processes agree.  Exit 0.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

FLY_AND_DIGEST = """
import hashlib, os, sys
import numpy as np
from mjdmc.run import load_scenario, simulate
heap = [np.empty(k % 13 + 1) for k in range(int(os.environ["HEAP_SHIFT"]))]  # moves where later arrays lie
r = simulate(load_scenario(sys.argv[1], sys.argv[2:]))
print(hashlib.sha1(np.ascontiguousarray(r.trajectory["position"]).tobytes()).hexdigest())
"""
LAYOUTS = ((0, 0), (1, 777))  # (PYTHONHASHSEED, arrays allocated before the run)


def digest_in_a_new_process(scenario: str, overrides: list[str], hash_seed: int, heap_shift: int) -> str:
    """SHA-1 of the positions of `scenario` with `overrides`, flown in a fresh Python process."""
    env = dict(os.environ, PYTHONHASHSEED=str(hash_seed), HEAP_SHIFT=str(heap_shift), MUJOCO_GL="disable")
    done = subprocess.run([sys.executable, "-c", FLY_AND_DIGEST, scenario, *overrides], env=env,
                          capture_output=True, text=True, timeout=600, check=True)
    return done.stdout.strip()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="swarm/circle8")
    parser.add_argument("--set", action="append", default=["duration=4"], dest="overrides", metavar="KEY=VALUE")
    args = parser.parse_args(argv)
    for solver in ("compiled", "daqp", "proxqp"):
        overrides = [*args.overrides, f"control.coupled_solver={solver}"]
        digests = [digest_in_a_new_process(args.scenario, overrides, *layout) for layout in LAYOUTS]
        verdict = "identical" if len(set(digests)) == 1 else "DIFFERENT"
        print(f"coupled_solver={solver}: {' '.join(d[:12] for d in digests)}  {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
