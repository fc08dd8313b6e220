"""Every thesis scenario flown on two routes of the per-axis problems, side by side: their outcomes.

    .venv/bin/python tools/compare_routes.py --out out/routes [--plants mujoco linear] [--seeds 0 1 2]
        [--routes proxqp compiled] [--jobs 2] [--duration SECONDS] [--set KEY=VALUE ...]

Each scenario of `scenarios/thesis/` is flown on each plant and seed (seed 0: as written; seed k > 0:
the starts jittered by 1 mm, as `mjdmc reproduce` does) once per `control.solver` route, the runs of one
scenario, plant and seed in the same job one after the other, with the readings of the thesis' open passages
the files write (`--readings files`, default), or the package's (`--readings package`,
`mjdmc.apps.readings.package_readings`), and any `--set` overrides (e.g. `physics.timestep=0.001` for a
control run under a smaller physics step).  Writes `routes.json` (the metrics) and
`routes.md` (a table of the outcomes the reproduction report reads: consensus time, closest pair, least
obstacle clearance, softened problems, contacts, flipped agents, final formation error, and wall time).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import time
from pathlib import Path

from mjdmc.apps.reproduce import START_JITTER, scenario_files

KEYS = ("consensus_time_s", "min_pair_distance_m", "min_obstacle_clearance_m", "softened_problems",
        "quad_contacts", "obstacle_contacts", "flipped_agents", "final_formation_error_m", "wall_time_s")


def _fly(job: tuple[str, str, int, tuple[str, ...], float | None, str]) -> dict:
    from mjdmc.apps.readings import package_readings
    from mjdmc.run import load_scenario, simulate

    path, plant, seed, routes, duration, readings, extra = job
    out = {"scenario": Path(path).stem, "plant": plant, "seed": seed, "routes": {}}
    for route in routes:
        overrides = [*(package_readings() if readings == "package" else []), f"plant={plant}",
                     f"control.solver={route}"]
        overrides += [] if duration is None else [f"duration={duration!r}"]
        overrides += list(extra)
        overrides += [f"seed={seed}", f"start_jitter={START_JITTER!r}"] if seed else []
        try:
            m = simulate(load_scenario(path, overrides)).metrics
            out["routes"][route] = {k: m.get(k) for k in KEYS}
        except Exception as err:  # noqa: BLE001 (a run that fails is reported, not hidden)
            out["routes"][route] = {"error": f"{type(err).__name__}: {err}"}
    return out


def _cell(value) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return f"{value:.3f}"
    if isinstance(value, list):
        return str(len(value))
    return str(value)


def markdown(results: list[dict], routes: tuple[str, ...]) -> str:
    a, b = routes
    lines = [f"| scenario | plant | seed | consensus [s] {a} / {b} | closest pair [m] | least clearance [m] | "
             f"softened | contacts quad / obstacle | flipped | final formation error [m] | wall [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(results, key=lambda r: (r["scenario"], r["plant"], r["seed"])):
        x, y = r["routes"][a], r["routes"][b]
        if "error" in x or "error" in y:
            lines.append(f"| {r['scenario']} | {r['plant']} | {r['seed']} | {x.get('error', 'ok')} / "
                         f"{y.get('error', 'ok')} | | | | | | | |")
            continue

        def pair(key):
            return f"{_cell(x[key])} / {_cell(y[key])}"

        lines.append(f"| {r['scenario']} | {r['plant']} | {r['seed']} | {pair('consensus_time_s')} | "
                     f"{pair('min_pair_distance_m')} | {pair('min_obstacle_clearance_m')} | {pair('softened_problems')} | "
                     f"{_cell(x['quad_contacts'])} / {_cell(x['obstacle_contacts'])}, "
                     f"{_cell(y['quad_contacts'])} / {_cell(y['obstacle_contacts'])} | {pair('flipped_agents')} | "
                     f"{pair('final_formation_error_m')} | {pair('wall_time_s')} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--plants", nargs="+", default=["mujoco", "linear"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--routes", nargs=2, default=["proxqp", "compiled"])
    parser.add_argument("--only", nargs="+", help="only these scenarios of scenarios/thesis/")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--duration", type=float)
    parser.add_argument("--readings", choices=["files", "package"], default="files",
                        help="the readings of the thesis' open passages: the files' own, or the package's")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a scenario override applied to every run after the readings (repeatable)")
    args = parser.parse_args()
    jobs = [(str(path), plant, seed, tuple(args.routes), args.duration, args.readings, tuple(args.set))
            for path in scenario_files(args.only) for plant in args.plants for seed in args.seeds]
    args.out.mkdir(parents=True, exist_ok=True)
    tic = time.perf_counter()
    with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
        results = []
        for k, r in enumerate(pool.imap_unordered(_fly, jobs), 1):
            results.append(r)
            print(f"{k}/{len(jobs)} {r['scenario']} {r['plant']} seed {r['seed']} "
                  f"({time.perf_counter() - tic:.0f} s)", flush=True)
            (args.out / "routes.json").write_text(json.dumps(results, indent=1))
    (args.out / "routes.md").write_text(markdown(results, tuple(args.routes)) + "\n")
    print(f"wall {time.perf_counter() - tic:.0f} s; {args.out / 'routes.md'}")


if __name__ == "__main__":
    main()
