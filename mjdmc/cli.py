"""Command line: `mjdmc demo`.

Exit codes: 0 success, 2 bad input (one line naming the field), 1 runtime failure.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mjdmc.errors import ConfigError, MjdmcError


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mjdmc", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="fly the thesis' four agents from the ground to 15 m (headless)")
    demo.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder (default out/demo)")
    demo.add_argument("--duration", type=float, default=30.0, help="simulated seconds (default 30)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "demo":
            from mjdmc.demo import run_demo

            metrics = run_demo(args.out, args.duration)
            width = max(map(len, metrics))
            for key, value in metrics.items():
                print(f"{key:<{width}}  {value}")
            print(f"wrote {args.out}/metrics.json and {args.out}/trajectory.npz")
    except ConfigError as err:
        print(f"mjdmc: error: {err}", file=sys.stderr)
        return 2
    except MjdmcError as err:
        print(f"mjdmc: failed: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
