"""Benchmark: the scene's build time, and MuJoCo alone stepping it, from 4 to 256 quads.

    .venv/bin/python tools/bench_scene.py [--agents 4 16 64 128 256] [--steps 480] [--repeats 3]
        [--markdown BENCHMARKS.md]

For each team size N (quads 3 m apart on a square grid, hover thrust, 240 Hz): the time to compose and
compile the scene with PyMJCF (`mjdmc.plant.scene.build_scene`), and the time per `mj_step` of

- the scene as the plant steps it (`mjdmc.sim.stepping.Simulation`): the rotors as motors on the free
  joints with their thrust axes written before each step (`mjdmc.plant.rotors`), no sensors computed,
  standing on the ground (z = 0) and in the air (z = 2 m);
- the robot file's own model for comparison: its rotors as motors on sites (a site transmission: O(nv)
  per motor) and every sensor computed each step, as scenes were built before the rotors moved to the
  free joints; the same quads, the same ground;

the three taking turns `repeats` times (medians), so that the machine's load falls on each alike; and
where the scene's step time goes in the air (MuJoCo's own timers: kinematics, collision, the
constraint solver, velocity-dependent terms, the rest).  Prints Markdown, or writes it between the
`scene` markers of BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import mujoco
from dm_control import mjcf

from mjdmc.apps.bench import machine, markers, update_markdown
from mjdmc.plant.quad import DEFAULT_QUAD_XML
from mjdmc.plant.rotors import ThrustAxes
from mjdmc.plant.scene import SceneConfig, build_scene

TIMESTEP = 1 / 240
TIMERS = {"kinematics": ("mjTIMER_POS_KINEMATICS",), "collision": ("mjTIMER_POS_COLLISION",),
          "constraint": ("mjTIMER_POS_MAKE", "mjTIMER_CONSTRAINT"), "velocity": ("mjTIMER_VELOCITY",)}


def grid_starts(n: int, spacing: float = 3.0, z: float = 0.0) -> tuple:
    side = int(n**0.5 + 0.999)
    return tuple((spacing * (i % side), spacing * (i // side), z, 0.0) for i in range(n))


def site_motor_model(starts, rest_height: float) -> mujoco.MjModel:
    """The robot file as it is (rotors on sites, sensors), one copy per start under a free joint, on the
    scene's ground plane."""
    root = mjcf.RootElement(model="site_motors")
    root.option.timestep = TIMESTEP
    root.worldbody.add("geom", name="ground", type="plane", size=[200, 200, 0.1], pos=[0, 0, -rest_height])
    for i, start in enumerate(starts):
        robot = mjcf.from_path(str(DEFAULT_QUAD_XML))
        robot.model = f"quad_{i + 1}"
        robot.option.timestep = TIMESTEP
        frame = root.attach(robot)
        frame.pos = start[:3]
        frame.add("freejoint", name="free")
    return mujoco.MjModel.from_xml_string(root.to_xml_string())


def step_time(model, data, steps: int, before=None) -> float:
    """Seconds per `mj_step` over `steps` steps under hover thrust, from the model's start."""
    mujoco.mj_resetData(model, data)
    data.ctrl[:] = 9.81 * 2.0 / 4
    tic = time.perf_counter()
    for _ in range(steps):
        if before is not None:
            before()
        mujoco.mj_step(model, data)
    return (time.perf_counter() - tic) / steps


def measure(n: int, steps: int, repeats: int) -> dict:
    tic = time.perf_counter()
    ground = build_scene(SceneConfig(starts=grid_starts(n), timestep=TIMESTEP))
    build = time.perf_counter() - tic
    air = build_scene(SceneConfig(starts=grid_starts(n, z=2.0), timestep=TIMESTEP))
    reference = site_motor_model(grid_starts(n), ground.quad.rest_height)
    ref_data = mujoco.MjData(reference)
    for scene in (ground, air):
        scene.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)  # as the plant steps it
    axes = {id(ground): ThrustAxes(ground), id(air): ThrustAxes(air)}
    times = {"ground": [], "air": [], "site": []}
    for _ in range(repeats):
        times["ground"].append(step_time(ground.model, ground.data, steps, axes[id(ground)].update))
        times["air"].append(step_time(air.model, air.data, steps, axes[id(air)].update))
        times["site"].append(step_time(reference, ref_data, steps))
    share = {}
    total = air.data.timer[int(mujoco.mjtTimer.mjTIMER_STEP)].duration
    for name, timers in TIMERS.items():
        share[name] = sum(air.data.timer[int(getattr(mujoco.mjtTimer, t))].duration for t in timers) / total
    share["rest"] = 1 - sum(share.values())
    return {"agents": n, "build_s": build, **{k: statistics.median(v) for k, v in times.items()}, "share": share,
            "ncon_ground": int(ground.data.ncon)}


def markdown(rows: list[dict], steps: int, repeats: int, command: str) -> str:
    m = machine()
    begin, end = markers("scene")
    lines = [begin, "", f"Command: `{command}`", "",
             f"Machine: {m['processor']}, {m['cores']} cores (one used), Python {m['python']}, MuJoCo {m['mujoco']}. "
             f"{steps} steps of {1 / TIMESTEP:.0f} Hz per run, medians of {repeats}, the three models taking turns.", "",
             "| N | build [s] | step on the ground [µs] (× real time) | in the air [µs] (× real time) | "
             "site motors + sensors [µs] (× real time) | site / scene (ground) | in the air: kinematics / collision / "
             "constraint / velocity / rest |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        s = r["share"]

        def cell(seconds):
            return f"{seconds * 1e6:.0f} ({TIMESTEP / seconds:.1f})"

        lines.append(f"| {r['agents']} | {r['build_s']:.2f} | {cell(r['ground'])} | {cell(r['air'])} | "
                     f"{cell(r['site'])} | {r['site'] / r['ground']:.2f} | "
                     + " / ".join(f"{100 * s[k]:.0f} %" for k in (*TIMERS, "rest")) + " |")
    if len(rows) > 1:
        first, last = rows[0], rows[-1]
        growth = last["agents"] / first["agents"]
        lines += ["", f"From N = {first['agents']} to {last['agents']} ({growth:.0f}× the quads) a step costs "
                      f"{last['ground'] / first['ground']:.0f}× as much on the ground, {last['air'] / first['air']:.0f}× "
                      f"in the air, and {last['site'] / first['site']:.0f}× with the site motors."]
    lines += ["", end]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[4, 16, 64, 128, 256])
    parser.add_argument("--steps", type=int, default=480)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--markdown", type=Path, metavar="BENCHMARKS.md")
    args = parser.parse_args()
    rows = []
    for n in args.agents:
        rows.append(measure(n, args.steps, args.repeats))
        print(f"N={n}: scene {rows[-1]['ground'] * 1e6:.0f} us/step, site motors {rows[-1]['site'] * 1e6:.0f} us/step",
              flush=True)
    command = "tools/bench_scene.py " + " ".join(f"--{k} {' '.join(map(str, v)) if isinstance(v, list) else v}"
                                                 for k, v in (("agents", args.agents), ("steps", args.steps),
                                                              ("repeats", args.repeats)))
    section = markdown(rows, args.steps, args.repeats, command)
    if args.markdown:
        update_markdown(args.markdown, section, "scene", "The physics at large N (`tools/bench_scene.py`)")
    print(section)


if __name__ == "__main__":
    main()
