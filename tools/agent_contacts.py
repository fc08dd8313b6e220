"""A thesis file in MuJoCo with and without contacts between the quads, side by side (a control run: the
thesis' models (3.26)-(3.30) are points, MuJoCo's quads are bodies that collide; docs/readings.md).

    .venv/bin/python tools/agent_contacts.py [thesis/baseline] [--duration 10] [--set KEY=VALUE ...]

"Without" flies a copy of `models/quad.xml` whose collision geoms take contype 2, conaffinity 1: the quads
still rest on the ground and hit obstacles (contype 1), but pass through each other (the run stops with an
error if they do not).  Prints per run the closest distance between the centres of each pair and when, the
physics steps with a contact between quads and which pairs touched from when, the largest tilt.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import tempfile
from pathlib import Path

import mjdmc.plant.scene as scene_module
from mjdmc.resources import resolve_scenario
from mjdmc.flight import Flight
from mjdmc.run import load_scenario

COLLISION_CLASS = re.compile(r'(<default class="collision">\s*<geom )contype="1" conaffinity="1"')


def robot_without_agent_contacts(folder: Path) -> Path:
    """A copy of the robot file in `folder` whose collision geoms do not collide with one another."""
    text, count = COLLISION_CLASS.subn(r'\1contype="2" conaffinity="1"', scene_module.DEFAULT_QUAD_XML.read_text())
    if count != 1:
        raise SystemExit(f"{scene_module.DEFAULT_QUAD_XML}: expected one collision class with contype=\"1\" "
                         f"conaffinity=\"1\", found {count}")
    path = folder / "quad_without_agent_contacts.xml"
    path.write_text(text)
    return path


def fly(scenario_name: str, overrides: list[str], robot: Path | None) -> str:
    build = scene_module.build_scene
    if robot is not None:  # every scene this run builds takes the copy
        scene_module.build_scene = lambda config, quad=None: build(dataclasses.replace(config, quad_xml=robot), quad)
    try:
        flight = Flight(load_scenario(resolve_scenario(scenario_name), ["plant=mujoco", *overrides]))
        flight.reset()
        while not flight.done:
            flight.step()
    finally:
        scene_module.build_scene = build
    m, counts = flight.result().metrics, flight.plant.contacts.counts
    if robot is not None and counts.quad_steps:
        raise SystemExit(f"{robot}: the quads still collided ({counts.quad_steps} physics steps)")
    pairs = ", ".join(f"{pair} {d:.3f} m at {m['pair_min_time_s'][pair]:.2f} s"
                      for pair, d in sorted(m["pair_min_distance_m"].items(), key=lambda item: item[1]))
    touching = ", ".join(f"Q{i}-{j} from {t:.3f} s" for (i, j), t in sorted(counts.quad_first.items())) or "none"
    return (f"{'with' if robot is None else 'without'} contacts between quads: closest {pairs}; physics steps "
            f"with a contact between quads {counts.quad_steps} (pairs that touched: {touching}); tilt "
            f"{max(m['max_abs_roll_rad'], m['max_abs_pitch_rad']):.3f} rad")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="thesis/baseline")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    overrides = [f"duration={args.duration}", *args.set]
    with tempfile.TemporaryDirectory() as folder:
        for robot in (None, robot_without_agent_contacts(Path(folder))):
            print(fly(args.scenario, overrides, robot), flush=True)


if __name__ == "__main__":
    main()
