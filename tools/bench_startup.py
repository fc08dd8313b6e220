"""Start-up: the median wall and CPU time (user + system of the child) of the light commands and of a
one-step run, over repeated runs in fresh processes (BENCHMARKS.md, "Start-up").

    .venv/bin/python tools/bench_startup.py [--repeats 5] [--checkout DIR] [--markdown BENCHMARKS.md]

`--checkout DIR` measures another checkout's code (e.g. an archive of the previous commit) with this
environment's packages, by putting DIR first on PYTHONPATH; its Numba cache must be warm
(`python -c 'from mjdmc.control.dmc.coupled_assembly import warm_up; warm_up()'` there first).  On a
loaded machine the CPU time is the better guide to what an idle one takes; the load is printed.  The
one-step run is measured on the default route (the compiled kernel: Numba is loaded) and on the NumPy
route (`control.solver=proxqp`: it is not), taking turns.  `--markdown` writes the table between the
`startup` markers of BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mjdmc.apps.bench import machine, markers, update_markdown

COMMANDS = {
    "import mjdmc.run": ["-c", "import mjdmc.run"],
    "mjdmc list": ["-m", "mjdmc.apps.cli", "list"],
    "mjdmc --help": ["-m", "mjdmc.apps.cli", "--help"],
    "error exit (bad --set key)": ["-m", "mjdmc.apps.cli", "run", "thesis/case2", "--set", "control.nope=1"],
    "error exit (--spawn, no display)": ["-m", "mjdmc.apps.cli", "run", "thesis/case2", "--spawn"],
    "one-step run (thesis/case2, 0.05 s)": ["-m", "mjdmc.apps.cli", "run", "thesis/case2", "--duration", "0.05",
                                            "--quiet"],
    "one-step run, NumPy route (control.solver=proxqp)": ["-m", "mjdmc.apps.cli", "run", "thesis/case2", "--duration",
                                                          "0.05", "--quiet", "--set", "control.solver=proxqp"],
}


def once(argv: list[str], env: dict) -> tuple[float, float]:
    """(wall [s], CPU [s]) of one run of `python argv`."""
    before = os.times()
    start = time.perf_counter()
    subprocess.run([sys.executable, *argv], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = os.times()
    return wall, after.children_user - before.children_user + after.children_system - before.children_system


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--checkout", help="measure this checkout's mjdmc instead")
    parser.add_argument("--markdown", type=Path, metavar="BENCHMARKS.md")
    args = parser.parse_args()
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    if args.checkout:
        env["PYTHONPATH"] = args.checkout
    load_before = os.getloadavg()[0]
    samples = {name: [] for name in COMMANDS}
    with tempfile.TemporaryDirectory() as out:
        for _ in range(args.repeats):  # every command once per round, so that the machine's load falls alike
            for name, argv in COMMANDS.items():
                extra = ["--out", os.path.join(out, "o")] if "run" in argv else []
                samples[name].append(once([*argv, *extra], env))
    m = machine()
    begin, end = markers("startup")
    lines = [begin, "", f"Command: `tools/bench_startup.py --repeats {args.repeats}`", "",
             f"Machine: {m['processor']}, {m['cores']} cores, Python {m['python']}, MuJoCo {m['mujoco']}; fresh "
             f"processes, the commands taking turns, medians of {args.repeats}; load average "
             f"{load_before:.1f} before, {os.getloadavg()[0]:.1f} after.", "",
             "| command | wall median [s] | CPU median [s] |", "|---|---|---|"]
    for name, runs in samples.items():
        lines.append(f"| {name} | {statistics.median(w for w, _ in runs):.2f} | "
                     f"{statistics.median(c for _, c in runs):.2f} |")
    lines += ["", end]
    section = "\n".join(lines)
    if args.markdown:
        update_markdown(args.markdown, section, "startup", "Start-up (`tools/bench_startup.py`)")
    print(section)


if __name__ == "__main__":
    main()
