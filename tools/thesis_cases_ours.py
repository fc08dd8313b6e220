"""Cases 1, 2 and 4 as written and with options of ours (Cases 1 and 2: their pairs apart; Case 4: off its
obstacles), over jittered starts on the three plants, with the control runs (docs/readings.md, "The smallest
change of ours that keeps Case 2's pairs apart near the thesis' geometry" and "Options of ours for Cases 1
and 4"), and for reference the package's own separating rule (not the thesis' method) on the same starts.

    .venv/bin/python tools/thesis_cases_ours.py [--out out/thesis_cases_ours] [--seeds 0-19] [--jitter 0.25]
                                                [--jobs 2] [--plants linear,nonlinear,mujoco] [--only NAME ...]

Each variant is one `mjdmc campaign` (resumable: a finished campaign's folder is read, not flown again).
Prints one row per variant and plant: runs safe by the campaign's verdict (every pair >= 2 r_s, no
contact, no agent within r_s of an obstacle's surface: docs/metrics.md) with the Wilson 95 % interval;
runs whose pairs keep 2 r_s (the closest pair's distance, minimum and median over the runs), and which
pairs came inside it in how many runs; runs whose agents keep the thesis' 1.5 m = 2 r_s from every
obstacle surface (Fig. 7.6) without touching one (clearance, minimum and median); the largest tilt
(median, maximum over the runs); runs in which an agent flipped; the lowest altitude; runs completed;
the median consensus time; the last time any avoidance row was active (latest over the runs); runs
that failed.  About 45 minutes on 2 cores for the whole set.  Then, for Case 1 from the file's own
starts on the linear model, as written and with ours: for each pair of neighbours, how long both were
capped at once and their largest altitude difference meanwhile (as written the two take the same cap
(5.12) and move in z as one).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import subprocess
from collections import Counter
from pathlib import Path

import numpy as np

from mjdmc.apps.campaign import wilson_interval
from mjdmc.resources import resolve_scenario
from mjdmc.run import load_scenario, simulate

ROOT = Path(__file__).resolve().parents[1]
CASE1_OURS = ("avoidance.evasion=[1, -1, 1, -1]", "avoidance.evasion_floor=0")
CASE2_OURS = ("avoidance.rule=side", "control.tilt_limit=0.245")
SEPARATING = ("avoidance.method=separating", "control.initial_input=hold", "avoidance.bound=prediction")
CASE4_OURS = ("avoidance.rule=side", "control.tilt_limit=0.245", "control.initial_input=hold",
              "avoidance.bound=prediction")
#: name -> (scenario, duration [s] or None for the file's, overrides)
VARIANTS = {
    "case1 as written": ("thesis/case1", 120, ()),
    "case1 ours": ("thesis/case1", 120, CASE1_OURS),
    "case1 ours, no floor": ("thesis/case1", 120, CASE1_OURS[:1]),
    "case1 ours, no signs": ("thesis/case1", 120, CASE1_OURS[1:]),
    "case1 ours, u-(0) = hold": ("thesis/case1", 120, CASE1_OURS + ("control.initial_input=hold",)),
    "case1 as written, u-(0) = hold": ("thesis/case1", 120, ("control.initial_input=hold",)),
    "case2 as written": ("thesis/case2", 120, ()),
    "case2 ours": ("thesis/case2", 120, CASE2_OURS),
    "case2 ours, side rule only": ("thesis/case2", 120, CASE2_OURS[:1]),
    "case2 ours, tilt rows only": ("thesis/case2", 120, CASE2_OURS[1:]),
    "case2 ours, rows on the prediction": ("thesis/case2", 120, CASE2_OURS + ("avoidance.bound=prediction",)),
    # not the thesis' method: the package's own rule on Case 2's starts, for reference
    "case2's starts, separating rule": ("thesis/case2", 120, SEPARATING),
    "case4 as written": ("thesis/case4", None, ()),
    "case4 ours": ("thesis/case4", None, CASE4_OURS),
    # not the thesis' method: the package's own rule on Case 4's starts and spheres, for reference
    "case4's starts, separating rule": ("thesis/case4", None, SEPARATING),
    **{f"case4 ours without {dropped.split('=')[0]}": ("thesis/case4", None,
                                                      tuple(o for o in CASE4_OURS if o != dropped))
       for dropped in CASE4_OURS},
}


def campaign(out: Path, scenario: str, duration: float | None, overrides: tuple[str, ...], plant: str,
             args: argparse.Namespace) -> Path:
    """Fly the campaign into `out` (resuming an interrupted one) unless it finished there; return the
    folder.  A folder that holds another campaign (seeds, jitter, duration or settings) is refused."""
    command = [str(ROOT / ".venv" / "bin" / "mjdmc"), "campaign", scenario, "--out", str(out), "--seeds", args.seeds,
               "--jitter", str(args.jitter), "--jobs", str(args.jobs), "--quiet", "--set", f"plant={plant}"]
    if duration is not None:
        command += ["--duration", str(duration)]
    for override in overrides:
        command += ["--set", override]
    summary = out / "summary.json"
    if summary.exists():
        held = json.loads(summary.read_text())
        wanted = {"seed_list": args.seeds, "jitter_m": args.jitter, "duration_s": duration,
                  "overrides": [f"plant={plant}", *overrides]}
        if any(held.get(key) != value for key, value in wanted.items()):
            raise SystemExit(f"{out}: holds another campaign than {wanted}; choose another --out")
        if not held["interrupted"]:
            return out
        command.append("--resume")
    subprocess.run(command, check=True, cwd=ROOT)
    return out


SAFETY = 1.5  # 2 r_s [m], the thesis' relative safety distance between agents and to obstacles (Fig. 7.6)


def row(name: str, plant: str, folder: Path) -> str:
    """The table row of the campaign in `folder` (its runs.jsonl: one run's metrics a line)."""
    runs = [json.loads(line) for line in (folder / "runs.jsonl").read_text().splitlines()]
    flown = [r["metrics"] for r in runs if r["status"] == "ok"]
    n, safe = len(runs), sum(bool(r["safe"]) for r in runs)
    pair = [m["min_pair_distance_m"] for m in flown]
    obstacle = [m["min_obstacle_clearance_m"] for m in flown if m["min_obstacle_clearance_m"] is not None]
    tilt = sorted(max(m["max_abs_roll_rad"], m["max_abs_pitch_rad"]) for m in flown)
    close = Counter(p for m in flown for p, d in m["pair_min_distance_m"].items() if d < SAFETY)
    off_obstacles = sum(m["min_obstacle_clearance_m"] is not None and m["min_obstacle_clearance_m"] >= SAFETY
                        and m["obstacle_contacts"] == 0 for m in flown)
    consensus = sorted(m["consensus_time_s"] for m in flown if m["consensus_time_s"] is not None)
    last_row = max((m["last_constraint_active_s"] or 0.0 for m in flown), default=math.nan)

    def spread(values: list[float]) -> str:
        values = sorted(values)
        return f"{values[0]:.2f} / {values[len(values) // 2]:.2f}" if values else "-"

    lo, hi = (100 * bound for bound in wilson_interval(safe, n))
    cells = [name, plant, f"{safe}/{n} ({lo:.0f}-{hi:.0f} %)",
             f"{sum(p >= SAFETY for p in pair)} ({spread(pair)} m)",
             ", ".join(f"{p} x{k}" for p, k in close.most_common()) or "-",
             f"{off_obstacles} ({spread(obstacle)} m)" if obstacle else "-",
             f"{tilt[len(tilt) // 2]:.3f} / {tilt[-1]:.3f}" if tilt else "-",
             str(sum(bool(m["flipped_agents"]) for m in flown)),
             f"{min((m['min_altitude_m'] for m in flown), default=math.nan):.2f}",
             f"{sum(bool(r['completed']) for r in runs)}",
             f"{consensus[len(consensus) // 2]:.1f}" if consensus else "-",
             f"{last_row:.1f}", str(n - len(flown))]
    return "| " + " | ".join(cells) + " |"


def capped_together(overrides: tuple[str, ...]) -> list[str]:
    """Case 1 on the linear model, 30 s from the file's starts: a line per pair of neighbours capped at once."""
    path = resolve_scenario("thesis/case1")
    scenario = load_scenario(path, ["plant=linear", "duration=30", *overrides])
    result = simulate(scenario)
    time, z = result.trajectory["time"], result.trajectory["position"][:, :, 2]
    capped = result.trajectory["constraint_active"][:, :, 2]
    adjacency = np.asarray(scenario.adjacency)
    lines = []
    for i, j in zip(*np.nonzero(np.triu(adjacency))):
        both = capped[:, i] & capped[:, j]
        if both.any():
            lines.append(f"Q{i + 1}-{j + 1}: both capped for {both.sum()} control periods between {time[both][0]:.2f} "
                         f"and {time[both][-1]:.2f} s, altitude difference then at most "
                         f"{np.abs(z[both, i] - z[both, j]).max():.4f} m (Q{i + 1}'s z from {z[both, i].min():.1f} to "
                         f"{z[both, i].max():.1f} m, Q{j + 1}'s from {z[both, j].min():.1f} to {z[both, j].max():.1f} m)")
    m = result.metrics
    lines.append(f"closest pair Q{m['min_pair'][0]}-{m['min_pair'][1]} {m['min_pair_distance_m']:.3f} m at "
                 f"{m['min_pair_time_s']:.2f} s, lowest altitude {m['min_altitude_m']:.2f} m")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "thesis_cases_ours")
    parser.add_argument("--seeds", default="0-19")
    parser.add_argument("--jitter", type=float, default=0.25)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--plants", default="linear,nonlinear,mujoco")
    parser.add_argument("--only", action="append", default=[], metavar="NAME",
                        help="fly only this variant (repeatable; default: all)")
    args = parser.parse_args()
    names = args.only or list(VARIANTS)
    unknown = [v for v in names if v not in VARIANTS]
    if unknown:
        parser.error(f"--only: expected names among {sorted(VARIANTS)}, got {unknown[0]!r}")
    print("| variant | plant | safe (95 % CI) | pairs >= 2 r_s (closest: min / median) | pairs inside 2 r_s "
          "(runs) | obstacles >= 2 r_s, no contact (clearance: min / median) | tilt median / max [rad] | flipped | "
          "lowest z [m] | completed | consensus median [s] | last row active [s] | failed |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in names:
        scenario, duration, overrides = VARIANTS[name]
        for plant in args.plants.split(","):
            folder = args.out / f"{re.sub(r'[^a-z0-9]+', '_', name.lower()).strip('_')}_{plant}"
            print(row(name, plant, campaign(folder, scenario, duration, overrides, plant, args)), flush=True)
    for label, overrides in (("as written", ()), ("ours", CASE1_OURS)):
        print(f"\nCase 1 {label}, linear model, the file's starts:")
        for line in capped_together(overrides):
            print(f"- {line}")


if __name__ == "__main__":
    main()
