"""Scenario files (TOML): the public schema, strict validation, `--set` overrides.

Every key is checked; an error names the dotted key and what was expected,
in one line (`ConfigError`).  Schema (defaults are Table 6.1's):

    name = "case2"                 # required
    duration = 200.0               # simulated seconds, required
    seed = 0                       # seeds the start jitter (the only randomness)
    start_jitter = 0.0             # [m] std. dev. of a random x-y offset of every start (0: none)
    description = "..."            # optional
    plant = "mujoco"               # | "linear" | "nonlinear": the thesis' models (mjdmc.sim.plant)
    [physics]     timestep = 0.002
    [control]     sample_time = 0.05, prediction_horizon = 180, control_horizon = 2,
                  move_suppression = 1.001 | {x, y, z, psi}, setpoint_filter = 0.6,
                  barrier_weight = 1.0, torque_limit = 12.0, thrust_limit = 20.0,
                  solver = "proxqp", input_constraint = "barrier" | "hard",
                  consensus = "euler_step" | "normalised" | "information_state",
                  engine = "batched" | "per_agent" (same results; see mjdmc.control.batched)
    [formation]   shape = "ring" | "explicit", radius = 7.5, altitude = 15.0,
                  altitude_step = 0.0, offsets = [[dx, dy], ...] (explicit)
    [topology]    adjacency = N x N of 0/1 (a_ij = 1: i receives from j), required
    [avoidance]   case = 0..4, safety_radius = 0.75, distance = r_a, directions = [...] (Case 2),
                  evasion = [...] (Case 3), rule = "shape" | "side" (Cases 2, 4),
                  evasion_floor = z [m] (Cases 1, 3; variants only)
    [[agents]]    start = [x, y, z, psi]      (at least one)
    [[obstacles]] center = [x, y, z], radius = r

Overrides: `key.path=value` where value is a TOML value (a bare word is a
string); list items are addressed by 1-based position, as agents are
numbered: `agents.2.start=[0, 0, 0, 0]`, `avoidance.directions.1=y`,
`control.move_suppression.z=1.1` (a single lambda becomes a table first).
"""

from __future__ import annotations

import copy
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mjdmc.control.avoidance import AvoidanceConfig
from mjdmc.control.consensus import validate_adjacency
from mjdmc.control.dmc_config import DmcConfig
from mjdmc.control.formation import altitudes
from mjdmc.control.limits import ControlLimits
from mjdmc.control.linear_model import AXES
from mjdmc.control.team import FormationConfig
from mjdmc.errors import ConfigError
from mjdmc.plant.scene import Obstacle
from mjdmc.sim.plant import PLANTS

NUMBER = "a number"
INTEGER = "an integer"
STRING = "a string"

SCHEMA: dict[str, Any] = {
    "name": STRING, "duration": NUMBER, "seed": INTEGER, "start_jitter": NUMBER, "description": STRING,
    "plant": STRING,
    "physics": {"timestep": NUMBER},
    "control": {"sample_time": NUMBER, "prediction_horizon": INTEGER, "control_horizon": INTEGER,
                "move_suppression": "lambda", "setpoint_filter": NUMBER, "barrier_weight": NUMBER,
                "torque_limit": NUMBER, "thrust_limit": NUMBER, "solver": STRING,
                "input_constraint": STRING, "consensus": STRING, "engine": STRING},
    "formation": {"shape": STRING, "radius": NUMBER, "altitude": NUMBER, "altitude_step": NUMBER,
                  "offsets": "pairs"},
    "topology": {"adjacency": "matrix"},
    "avoidance": {"case": INTEGER, "safety_radius": NUMBER, "distance": NUMBER, "directions": "strings",
                  "evasion": "integers", "rule": STRING, "evasion_floor": NUMBER},
    "agents": [{"start": "vector4"}],
    "obstacles": [{"center": "vector3", "radius": NUMBER}],
}
REQUIRED = ("name", "duration", "topology", "agents")


@dataclass(frozen=True)
class Scenario:
    """One run: agents, topology, formation, controller, avoidance, obstacles.

    Attributes:
        name: scenario name.
        starts: (x, y, z, psi) per agent [m, m, m, rad].
        adjacency: N x N, a_ij = 1 when i receives from j.
        duration: simulated time [s]; timestep: physics step [s].
        seed: seeds the start jitter; recorded in the outputs.
        start_jitter: standard deviation [m] of a random x-y offset added to
            every start (numpy's default_rng(seed)); 0 flies the starts as
            written.  Used to measure how sensitive an outcome is.
        plant: what flies: "mujoco" (rigid bodies), "linear" (3.27)-(3.30)
            or "nonlinear" (3.26) (`mjdmc.sim.plant`).
    """

    name: str
    starts: tuple
    adjacency: tuple
    formation: FormationConfig = FormationConfig()
    control: DmcConfig = field(default_factory=DmcConfig)
    avoidance: AvoidanceConfig = AvoidanceConfig()
    obstacles: tuple[Obstacle, ...] = ()
    duration: float = 200.0
    timestep: float = 0.002
    seed: int = 0
    start_jitter: float = 0.0
    description: str = ""
    plant: str = "mujoco"

    def flown_starts(self) -> tuple:
        """The starts with the seeded x-y jitter applied (the starts themselves when it is 0)."""
        if self.start_jitter == 0:
            return self.starts
        offsets = np.random.default_rng(self.seed).normal(0.0, self.start_jitter, (len(self.starts), 2))
        return tuple((x + dx, y + dy, z, psi) for (x, y, z, psi), (dx, dy) in zip(self.starts, offsets))


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)


def _check(path: str, kind: str, value) -> None:
    def fail(expected: str):
        raise ConfigError(f"{path}: expected {expected}, got {value!r}")

    if kind == NUMBER and not _is_number(value):
        fail(NUMBER)
    elif kind == INTEGER and not (isinstance(value, int) and not isinstance(value, bool)):
        fail(INTEGER)
    elif kind == STRING and not isinstance(value, str):
        fail(STRING)
    elif kind == "lambda":
        if isinstance(value, dict):
            for key, v in value.items():
                if key not in AXES:
                    raise ConfigError(f"{path}.{key}: unknown key (expected one of {list(AXES)})")
                _check(f"{path}.{key}", NUMBER, v)
            missing = [a for a in AXES if a not in value]
            if missing:
                raise ConfigError(f"{path}: missing keys {missing} (expected all of {list(AXES)})")
        elif not _is_number(value):
            fail("a number or a table {x, y, z, psi}")
    elif kind in ("vector3", "vector4"):
        n = int(kind[-1])
        if not isinstance(value, list) or not all(_is_number(v) for v in value):
            fail(f"a list of {n} numbers")
        if len(value) != n:
            raise ConfigError(f"{path}: expected a list of {n} numbers, got {len(value)}")
    elif kind == "pairs":
        if not isinstance(value, list) or not all(
                isinstance(p, list) and len(p) == 2 and all(_is_number(v) for v in p) for p in value):
            fail("a list of [dx, dy] pairs")
    elif kind == "matrix":
        if not isinstance(value, list) or not all(isinstance(r, list) and all(_is_number(v) for v in r)
                                                  for r in value):
            fail("a list of rows of 0/1")
    elif kind == "strings" and not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
        fail("a list of strings")
    elif kind == "integers" and not (isinstance(value, list) and all(
            isinstance(v, int) and not isinstance(v, bool) for v in value)):
        fail("a list of integers")


def validate_tree(tree: dict) -> None:
    """Check keys and value types of a parsed scenario against SCHEMA."""
    for key in REQUIRED:
        if key not in tree:
            raise ConfigError(f"{key}: missing (required)")
    for key, value in tree.items():
        if key not in SCHEMA:
            raise ConfigError(f"{key}: unknown key (expected one of {sorted(SCHEMA)})")
        spec = SCHEMA[key]
        if isinstance(spec, dict):
            if not isinstance(value, dict):
                raise ConfigError(f"{key}: expected a table, got {value!r}")
            for sub, v in value.items():
                if sub not in spec:
                    raise ConfigError(f"{key}.{sub}: unknown key (expected one of {sorted(spec)})")
                _check(f"{key}.{sub}", spec[sub], v)
        elif isinstance(spec, list):
            if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
                raise ConfigError(f"{key}: expected an array of tables [[{key}]], got {value!r}")
            for i, item in enumerate(value, start=1):
                for required in spec[0]:
                    if required not in item:
                        raise ConfigError(f"{key}.{i}.{required}: missing (required)")
                for sub, v in item.items():
                    if sub not in spec[0]:
                        raise ConfigError(f"{key}.{i}.{sub}: unknown key (expected one of {sorted(spec[0])})")
                    _check(f"{key}.{i}.{sub}", spec[0][sub], v)
        else:
            _check(key, spec, value)


def parse_override(text: str) -> tuple[list[str], Any]:
    """`a.b.2=value` -> (["a", "b", "2"], parsed TOML value; a bare word is a string)."""
    if "=" not in text:
        raise ConfigError(f"--set {text}: expected key.path=value")
    key, raw = text.split("=", 1)
    parts = key.strip().split(".")
    if not all(parts):
        raise ConfigError(f"--set {text}: expected key.path=value")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return parts, value


def apply_override(tree: dict, parts: list[str], value) -> None:
    """Set tree[parts] = value; list items by 1-based position."""
    node = tree
    path = []
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        path.append(part)
        where = ".".join(path)
        if isinstance(node, list):
            if not part.isdigit() or not 1 <= int(part) <= len(node):
                raise ConfigError(f"--set {where}: expected an item number 1..{len(node)}")
            index = int(part) - 1
            if last:
                node[index] = value
            else:
                node = node[index]
        elif isinstance(node, dict):
            if last:
                node[part] = value
            else:
                if where == "control.move_suppression" and _is_number(node.get(part)):
                    # one lambda for every axis becomes a table, so that one axis can change
                    node[part] = {a: node[part] for a in AXES}
                node = node.setdefault(part, {})
        else:
            raise ConfigError(f"--set {where}: {'.'.join(path[:-1])} is not a table or a list")


def load_scenario(path: Path | str, overrides: list[str] = ()) -> Scenario:
    """Read, override and validate a scenario file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"scenario: file not found: {path}")
    try:
        tree = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"scenario: invalid TOML in {path}: {err}") from None
    tree = copy.deepcopy(tree)
    for text in overrides:
        apply_override(tree, *parse_override(text))
    return scenario_from_tree(tree)


def scenario_from_tree(tree: dict) -> Scenario:
    """Build a validated `Scenario` from a parsed TOML tree."""
    validate_tree(tree)
    starts = tuple(tuple(float(v) for v in a["start"]) for a in tree["agents"])
    n = len(starts)
    if not tree["duration"] > 0:
        raise ConfigError(f"duration: expected a positive number of seconds, got {tree['duration']}")
    adjacency = tree["topology"]["adjacency"]
    validate_adjacency(adjacency, n)
    ctl = dict(tree.get("control", {}))
    limits = ControlLimits(torque=float(ctl.pop("torque_limit", 12.0)), thrust=float(ctl.pop("thrust_limit", 20.0)))
    control = DmcConfig(limits=limits, **ctl)
    form = dict(tree.get("formation", {}))
    if "offsets" in form:
        form["offsets"] = tuple(tuple(p) for p in form["offsets"])
    formation = FormationConfig(**form)
    formation.slot_offsets(n)  # validates shape, radius and offsets against n
    altitudes(n, formation.altitude, formation.altitude_step)
    av = dict(tree.get("avoidance", {}))
    for key in ("directions", "evasion"):
        if key in av:
            av[key] = tuple(av[key])
    avoidance = AvoidanceConfig(**av)
    avoidance.validate(n)
    jitter = float(tree.get("start_jitter", 0.0))
    if jitter < 0:
        raise ConfigError(f"start_jitter: expected a number >= 0 [m], got {jitter}")
    plant = tree.get("plant", "mujoco")
    if plant not in PLANTS:
        raise ConfigError(f"plant: expected one of {PLANTS}, got {plant!r}")
    obstacles = tuple(Obstacle(tuple(float(v) for v in o["center"]), float(o["radius"]))
                      for o in tree.get("obstacles", []))
    return Scenario(name=tree["name"], starts=starts, adjacency=tuple(map(tuple, adjacency)),
                    formation=formation, control=control, avoidance=avoidance, obstacles=obstacles,
                    duration=float(tree["duration"]), timestep=float(tree.get("physics", {}).get("timestep", 0.002)),
                    seed=int(tree.get("seed", 0)), start_jitter=jitter, description=tree.get("description", ""),
                    plant=plant)
