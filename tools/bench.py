"""Benchmark harness: `mjdmc bench` (see `mjdmc.apps.bench`).

    .venv/bin/python tools/bench.py --json BENCHMARKS.json --markdown BENCHMARKS.md   # the committed table
    .venv/bin/python tools/bench.py --quick                                           # under a minute
"""

import sys

from mjdmc.apps.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
