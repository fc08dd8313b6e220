"""Scenario files (TOML): the public schema, strict validation, `--set` overrides.

Every key is checked; an error names the dotted key and what was expected,
in one line (`ConfigError`).  Schema (defaults are Table 6.1's):

    name = "case2"                 # required
    duration = 200.0               # simulated seconds, required
    controller = "dmc"             # a registered controller (mjdmc.control.protocol)
    seed = 0                       # seeds every random draw: start jitter, sensor noise, losses, gusts
    start_jitter = 0.0             # [m] std. dev. of a random x-y offset of every start (0: none)
    description = "..."            # optional
    plant = "mujoco"               # | "linear" | "nonlinear": the thesis' models | a registered plant (mjdmc.sim.plant)
    [physics]     timestep = 0.002,
                  the air (MuJoCo only; all off by default, mjdmc.sim.aerodynamics):
                  wind = [vx, vy, vz] [m/s], gust = std. dev. [m/s] (seeded), gust_time = 1.0 [s],
                  drag = false (linear rotor drag), ground_effect = false, downwash = false,
                  mixer = "clip" | "attitude" (rotor forces out of [0, f_max]: each clipped, or the
                  torques kept and the thrust moved, ours; mjdmc.plant.mixer)
    [control]     sample_time = 0.05, prediction_horizon = 180, control_horizon = 2,
                  move_suppression = 1.001 | {x, y, z, psi}, setpoint_filter = 0.6,
                  barrier_weight = 1.0, torque_limit = 12.0, thrust_limit = 20.0,
                  solver = "proxqp" (the per-axis problems), coupled_solver = "compiled" (the coupled
                  x-y-z problems of the separating rule; the default in the barrier mode, "daqp" in
                  the hard one; or any qpsolvers backend), input_constraint = "barrier" | "hard",
                  consensus = "euler_step" | "normalised" | "information_state",
                  engine = "batched" | "per_agent" (identical results; mjdmc.control.multiagent.team),
                  readings of the thesis' open passages (mjdmc.control.dmc.config.READINGS,
                  docs/readings.md): move_suppression_form = "diagonal" | "identity" |
                  "diagonal_added", step_response = "input" | "normalised",
                  rate_bounds = "command" | "mpc" | "mixed_units" | "cumulative",
                  setpoint_start = "measured" | "previous", correction = "current" | "printed",
                  initial_input = "hold" | "zero" (u^- of (4.10) at t = 0),
                  tilt_limit = rad (ours; default none, the thesis: rows |theta_hat|, |phi_hat| <=
                  tilt_limit on the predicted world-aligned tilt at 27 sampled steps of the horizon, in (0, pi/2))
    [formation]   shape = "ring" | "explicit" | "goals", radius = 7.5, altitude = 15.0,
                  altitude_step = 0.0, offsets = [[dx, dy], ...] (explicit),
                  goals = [[x, y, z], ...] (goals, ours: absolute goals, one per agent, z > 0;
                  no consensus, psi_d = 0), lead = 3.0 [m] (goals: the desired position is at
                  most this far ahead on the line to the goal)
    [topology]    adjacency = N x N of 0/1 (a_ij = 1: i receives from j), required
    [avoidance]   method = "none" | "case1" .. "case4" | "separating" | a registered rule (case = 0..4
                  is an alias of "none", "case1" .. "case4"), safety_radius = 0.75, distance = r_a,
                  directions = [...] (Case 2), evasion = [...] (Case 3),
                  rule = "shape" | "side" (Cases 2, 4), evasion_floor = z [m] (Cases 1, 3; variants
                  only), ground_row = false | true (Case 1: with z_max (5.12), the complementary
                  z_min = 0 that (5.14) has), params = {...} (a registered rule's own parameters),
                  neighbours = "graph" | "range" (whom the rule knows of: the consensus in-neighbours,
                  the thesis' reading and the default, or every agent within sensing_range),
                  sensing_range = 12.0 [m] (> 2 r_s; also the separating rule's range),
                  bound = "prediction" | "moves" (readings of (5.4)-(5.5): the rows bound x_hat =
                  f + G du, or the moves' own effect from the measured output, x_m + G du),
                  rows = "horizon" | "conflict" | "from_conflict" (Cases 2, 4: the horizon steps
                  that carry the rows: all, the earliest conflict step only, or from it on)
                  "separating" (ours, mjdmc.control.avoidance.separating), params:
                  steps = K (0: the whole horizon; else rows over the first K steps), step_growth
                  = 0.2 (the constrained steps' spacing grows by this fraction), margin = 0.1 [m]
                  (planning margin over r_s), tightening = 0.001 [m per step] (the floor r_s +
                  min(margin / 2, tightening (k - 1))), stiffness = 100 (>= 1, the first steps' row
                  scale), conflict = 2.0 [m] (rows for pairs whose plans come within 2 (r_s +
                  margin) + conflict), reserve = 0.1 [m] (added to r_s in the agent's own half of
                  each plane: room for landing off its plan), reserve_gain = 0.0 (adds this times a
                  decaying peak of how far the agent lands from its plan), reserve_window = 2.0 [s]
                  (that peak's time constant), drift_steps = 0 (K: the own rows hold on the
                  prediction plus min(k, K) times the average per-step landing error; 0: off),
                  drift_window = 0.5 [s] (that average's time constant),
                  deadlock_time = 2.0 [s], deadlock_speed = 0.2 [m/s],
                  deadlock_band = 0.3 [m], deadlock_angle = 25.0 [deg], deadlock_hold = 8.0 [s]
                  (mjdmc.control.avoidance.separating, docs/avoidance.md); a rule may imply settings
                  the scenario does not write (`Scenario.method_defaults`; the separating rule's:
                  docs/avoidance.md, "What the method sets")
    [[agents]]    start = [x, y, z, psi]      (at least one)
    [[obstacles]] center = [x, y, z], radius = r, velocity = [vx, vy, vz] [m/s] (default 0: static; else
                  a sphere at center + velocity t, mjdmc.sim.moving_obstacles)
    [sensing]     (absent: the controller reads the exact state; mjdmc.sim.sensing)
                  position_noise = 0.0 [m], velocity_noise = 0.0 [m/s], attitude_noise = 0.0 [rad],
                  rate_noise = 0.0 [rad/s], acceleration_noise = 0.0 [m/s^2] (white, seeded),
                  rate = the position fix [Hz] (1/rate a whole number of control periods; default
                  every period), estimator = "none" | "kalman" (mjdmc.control.estimation)
    [communication] delay = 0.0 [s] (whole control periods), loss = 0.0 (probability per message,
                  seeded), burst = 1 (consecutive messages per loss), range = [m] (default: none)
                  (the DMC team's messages: mjdmc.control.multiagent.channel)
    [[faults]]    agent = 1-based, time = [s], kind = "motor_out" | "silent" | "frozen" | "hover"
                  (mjdmc.faults; motor_out on MuJoCo only)

Overrides: `key.path=value` where value is a TOML value (a bare word is a
string); list items are addressed by 1-based position, as agents are
numbered: `agents.2.start=[0, 0, 0, 0]`, `avoidance.directions.1=y`,
`control.move_suppression.z=1.1` (a single lambda becomes a table first);
an array of tables is a TOML inline array:
`--set 'faults=[{agent = 1, time = 5.0, kind = "motor_out"}]'`.

Limits (docs/cli.md): `name` is a plain file name (it is the default output
folder `out/<name>`); `duration` is a whole number of control periods, at
least one; `seed` >= 0; `control.sample_time` <= MAX_SAMPLE_TIME;
`physics.timestep` divides it into at most MAX_SUBSTEPS steps and is at
least MIN_TIMESTEP; so that a run fits in memory, at most MAX_AGENTS
agents, horizons up to MAX_PREDICTION_HORIZON and MAX_CONTROL_HORIZON,
agents x n_p x n_u <= MAX_CONTROLLER_SIZE and agents x duration /
sample_time <= MAX_AGENT_PERIODS; every position, length, speed and noise
level (MAGNITUDES) within the arena bound +-MAX_MAGNITUDE (`mjdmc.bounds`);
no NaN or infinity anywhere, `avoidance.params` included; the file at most
4 MiB and nested at most 32 deep, `--set` keys and values too
(`mjdmc.toml_files`).
"""

from __future__ import annotations

import copy
import math
import os
import tomllib
import unicodedata
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mjdmc.bounds import MAX_MAGNITUDE
from mjdmc.control.avoidance import CASE_METHODS, AvoidanceConfig
from mjdmc.control.avoidance.rules import implied_settings
from mjdmc.control.dmc.config import DmcConfig
from mjdmc.control.feedback.limits import ControlLimits
from mjdmc.control.feedback.linear_model import AXES
from mjdmc.control.multiagent.channel import CommunicationConfig
from mjdmc.control.multiagent.consensus import validate_adjacency
from mjdmc.control.multiagent.formation import FormationConfig, altitudes
from mjdmc.control.multiagent.team import dmc_controller  # noqa: F401  (registers the "dmc" controller)
from mjdmc.control.protocol import controller_factory
from mjdmc.errors import ConfigError
from mjdmc.faults import Fault, validate_faults
from mjdmc.plant.mixer import check_mixer
from mjdmc.plant.scene import Obstacle
from mjdmc.resources import resolve_scenario
from mjdmc.sim.aerodynamics import AeroConfig
from mjdmc.sim.loop import whole_periods
from mjdmc.sim.plant import plant_capabilities
from mjdmc.sim.sensing import SensingConfig
from mjdmc.toml_files import MAX_NESTING, check_nesting, read_toml_file, text_nesting

NUMBER = "a number"
INTEGER = "an integer"
STRING = "a string"

SCHEMA: dict[str, Any] = {
    "name": STRING, "duration": NUMBER, "seed": INTEGER, "start_jitter": NUMBER, "description": STRING,
    "controller": STRING, "plant": STRING,
    "physics": {"timestep": NUMBER, "wind": "vector3", "gust": NUMBER, "gust_time": NUMBER, "drag": "boolean",
                "ground_effect": "boolean", "downwash": "boolean", "mixer": STRING},
    "sensing": {"position_noise": NUMBER, "velocity_noise": NUMBER, "attitude_noise": NUMBER, "rate_noise": NUMBER,
                "acceleration_noise": NUMBER, "rate": NUMBER, "estimator": STRING},
    "communication": {"delay": NUMBER, "loss": NUMBER, "burst": INTEGER, "range": NUMBER},
    "faults": [{"agent": INTEGER, "time": NUMBER, "kind": STRING}],
    "control": {"sample_time": NUMBER, "prediction_horizon": INTEGER, "control_horizon": INTEGER,
                "move_suppression": "lambda", "setpoint_filter": NUMBER, "barrier_weight": NUMBER,
                "torque_limit": NUMBER, "thrust_limit": NUMBER, "solver": STRING,
                "coupled_solver": STRING,
                "input_constraint": STRING, "consensus": STRING, "engine": STRING, "tilt_limit": NUMBER,
                "move_suppression_form": STRING, "step_response": STRING, "rate_bounds": STRING,
                "setpoint_start": STRING, "correction": STRING, "initial_input": STRING},
    "formation": {"shape": STRING, "radius": NUMBER, "altitude": NUMBER, "altitude_step": NUMBER,
                  "offsets": "pairs", "goals": "points", "lead": NUMBER},
    "topology": {"adjacency": "matrix"},
    "avoidance": {"method": STRING, "case": INTEGER, "params": "table", "safety_radius": NUMBER,
                  "distance": NUMBER, "directions": "strings", "evasion": "integers", "rule": STRING,
                  "evasion_floor": NUMBER, "ground_row": "boolean", "neighbours": STRING, "sensing_range": NUMBER,
                  "bound": STRING, "rows": STRING},
    "agents": [{"start": "vector4"}],
    "obstacles": [{"center": "vector3", "radius": NUMBER, "velocity": "vector3"}],
}
REQUIRED = ("name", "duration", "topology", "agents")
REQUIRED_IN = {"topology": ("adjacency",)}  # required keys of tables
OPTIONAL_IN_ITEMS = {"obstacles": ("velocity",)}  # keys of array-of-tables items that may be left out

# Upper bounds that keep a run within about 1.5 GB of memory (measured: docs/cli.md).
MAX_AGENTS = 512
MAX_PREDICTION_HORIZON = 2000  # n_p [steps]: 100 s of prediction at delta = 0.05 s
MAX_CONTROL_HORIZON = 50  # n_u [moves]
MAX_CONTROLLER_SIZE = 4_000_000  # agents x n_p x n_u: the controllers' matrices (about 270 bytes each)
MAX_AGENT_PERIODS = 2_000_000  # agents x control periods: the time series (about 0.8 kB each)
MIN_TIMESTEP = 1e-5  # [s] physics step
MAX_SUBSTEPS = 10_000  # physics steps per control period
MAX_SAMPLE_TIME = 1.0  # [s] control period delta (the thesis: 0.05 s)
MAX_NAME_LENGTH = 100  # characters of `name`, a folder name
#: the keys within the arena bound MAX_MAGNITUDE (`mjdmc.bounds`; a number or lists of numbers, `agents.start`
#: each agent's) and their units
MAGNITUDES = {"start_jitter": "m", "physics.wind": "m/s", "physics.gust": "m/s", "sensing.position_noise": "m",
              "sensing.velocity_noise": "m/s", "sensing.attitude_noise": "rad", "sensing.rate_noise": "rad/s",
              "sensing.acceleration_noise": "m/s^2", "communication.range": "m", "formation.radius": "m",
              "formation.altitude": "m", "formation.altitude_step": "m", "formation.offsets": "m",
              "formation.goals": "m", "formation.lead": "m", "avoidance.safety_radius": "m",
              "avoidance.distance": "m", "avoidance.evasion_floor": "m", "avoidance.sensing_range": "m",
              "agents.start": "m, psi in rad", "obstacles.center": "m", "obstacles.radius": "m"}


@dataclass(frozen=True)
class Scenario:
    """One run: agents, topology, formation, controller, avoidance, obstacles.

    Attributes:
        name: scenario name.
        starts: (x, y, z, psi) per agent [m, m, m, rad].
        adjacency: N x N, a_ij = 1 when i receives from j.
        controller: the registered team controller that flies it (`mjdmc.control.protocol`).
        duration: simulated time [s]; timestep: physics step [s].
        seed: seeds the start jitter; recorded in the outputs.
        start_jitter: standard deviation [m] of a random x-y offset added to
            every start (numpy's default_rng(seed)); 0 flies the starts as
            written.  Used to measure how sensitive an outcome is.
        plant: what flies: "mujoco" (rigid bodies), "linear" (3.27)-(3.30)
            or "nonlinear" (3.26), or another registered plant (`mjdmc.sim.plant`).
        sensing: the sensors and estimator between the plant and the controller
            (`mjdmc.sim.sensing`); None: the controller reads the exact state.
        communication: the DMC team's radio (`mjdmc.control.multiagent.channel`).
        faults: failing agents (`mjdmc.faults`).
        aero: the air of `[physics]` (`mjdmc.sim.aerodynamics`).
        mixer: how rotor forces out of [0, f_max] are met, one of `mjdmc.plant.mixer.MIXERS`.
        method_defaults: {dotted key: value} the settings the avoidance rule implied because the
            scenario did not set them (`mjdmc.control.avoidance.rules.implied_settings`); every
            other setting is the scenario's own or the schema's default.
    """

    name: str
    starts: tuple
    adjacency: tuple
    controller: str = "dmc"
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
    sensing: SensingConfig | None = None
    communication: CommunicationConfig = CommunicationConfig()
    faults: tuple[Fault, ...] = ()
    aero: AeroConfig = AeroConfig()
    mixer: str = "clip"
    method_defaults: dict[str, Any] = field(default_factory=dict)

    def flown_starts(self) -> tuple:
        """The starts with the seeded x-y jitter applied (the starts themselves when it is 0)."""
        if self.start_jitter == 0:
            return self.starts
        offsets = np.random.default_rng(self.seed).normal(0.0, self.start_jitter, (len(self.starts), 2))
        return tuple((x + dx, y + dy, z, psi) for (x, y, z, psi), (dx, dy) in zip(self.starts, offsets))


def _is_number(v) -> bool:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:  # an integer beyond the float range
        return False


def _show(value) -> str:
    """`repr(value)`, shortened to one readable line for an error message."""
    try:
        text = repr(value)
    except ValueError:  # an integer with more digits than Python prints
        text = f"an integer of about {value.bit_length() * 0.30103:.0f} digits"
    return text if len(text) <= 80 else text[:77] + "..."


def _key(key: str) -> str:
    """A key as written, or quoted when it holds characters that do not print (a newline)."""
    return key if key.isprintable() and key else repr(key)


def _check(path: str, kind: str, value) -> None:
    def fail(expected: str):
        raise ConfigError(f"{path}: expected {expected}, got {_show(value)}")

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
                    raise ConfigError(f"{path}.{_key(key)}: unknown key (expected one of {list(AXES)})")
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
    elif kind == "points":
        if not isinstance(value, list) or not all(
                isinstance(p, list) and len(p) == 3 and all(_is_number(v) for v in p) for p in value):
            fail("a list of [x, y, z] points")
    elif kind == "matrix":
        if not isinstance(value, list) or not all(isinstance(r, list) and all(_is_number(v) for v in r)
                                                  for r in value):
            fail("a list of rows of 0/1")
    elif kind == "boolean" and not isinstance(value, bool):
        fail("true or false")
    elif kind == "table":
        if not isinstance(value, dict):
            fail("a table")
        _check_finite_table(path, value)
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
            raise ConfigError(f"{_key(key)}: unknown key (expected one of {sorted(SCHEMA)})")
        spec = SCHEMA[key]
        if isinstance(spec, dict):
            if not isinstance(value, dict):
                raise ConfigError(f"{key}: expected a table, got {_show(value)}")
            for required in REQUIRED_IN.get(key, ()):
                if required not in value:
                    raise ConfigError(f"{key}.{required}: missing (required)")
            for sub, v in value.items():
                if sub not in spec:
                    raise ConfigError(f"{key}.{_key(sub)}: unknown key (expected one of {sorted(spec)})")
                _check(f"{key}.{sub}", spec[sub], v)
        elif isinstance(spec, list):
            if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
                raise ConfigError(f"{key}: expected an array of tables [[{key}]], got {_show(value)}")
            for i, item in enumerate(value, start=1):
                for required in spec[0]:
                    if required not in item and required not in OPTIONAL_IN_ITEMS.get(key, ()):
                        raise ConfigError(f"{key}.{i}.{required}: missing (required)")
                for sub, v in item.items():
                    if sub not in spec[0]:
                        raise ConfigError(f"{key}.{i}.{_key(sub)}: unknown key (expected one of {sorted(spec[0])})")
                    _check(f"{key}.{i}.{sub}", spec[0][sub], v)
        else:
            _check(key, spec, value)


def _check_finite_table(path: str, table: dict) -> None:
    """A free-form table (`avoidance.params`) holds no NaN or infinity anywhere (JSON has none)."""
    stack = [(path, table)]
    while stack:
        where, node = stack.pop()
        items = node.items() if isinstance(node, dict) else enumerate(node, start=1) if isinstance(node, list) else ()
        for key, value in items:
            stack.append((f"{where}.{_key(str(key))}", value))
        if isinstance(node, float) and not math.isfinite(node):
            raise ConfigError(f"{where}: expected a finite number, got {node}")


def _check_magnitudes(tree: dict) -> None:
    """Every value of the MAGNITUDES keys within +-MAX_MAGNITUDE (types are checked by the schema)."""
    for key, unit in MAGNITUDES.items():
        section, name = key.split(".") if "." in key else (None, key)
        if section is None:
            found = [(key, tree.get(name))]
        elif isinstance(tree.get(section), list):
            found = [(f"{section}.{i}.{name}", item.get(name)) for i, item in enumerate(tree[section], start=1)]
        else:
            found = [(key, tree.get(section, {}).get(name))]
        for where, value in found:
            flat = np.ravel(np.asarray(value if value is not None else [], dtype=float))
            if np.any(np.abs(flat) > MAX_MAGNITUDE):
                raise ConfigError(f"{where}: expected values within +-{MAX_MAGNITUDE:g} {unit} (the arena bound, "
                                  f"docs/cli.md), got {_show(value)}")


def normalise_aliases(tree: dict) -> None:
    """`avoidance.case = k` (0..4) is an alias of `avoidance.method = "none" | "case1" .. "case4"`:
    replaced in place (an error if the file gives both and they differ)."""
    av = tree.get("avoidance")
    if not isinstance(av, dict) or "case" not in av:
        return
    case = av.pop("case")
    if isinstance(case, bool) or case not in CASE_METHODS:
        raise ConfigError(f"avoidance.case: expected one of {sorted(CASE_METHODS)}, got {case!r}")
    if "method" in av and av["method"] != CASE_METHODS[case]:
        raise ConfigError(f"avoidance.case: {case} contradicts avoidance.method = {av['method']!r} "
                          f"(give one of them)")
    av["method"] = CASE_METHODS[case]


def parse_override(text: str) -> tuple[list[str], Any]:
    """`a.b.2=value` -> (["a", "b", "2"], parsed TOML value; a bare word is a string)."""
    if not isinstance(text, str):
        raise ConfigError(f"overrides: expected strings 'key.path=value', got {_show(text)}")
    if "\n" in text or "\r" in text:
        raise ConfigError(f"--set {text!r}: expected key.path=value on one line")
    if "=" not in text:
        raise ConfigError(f"--set {text}: expected key.path=value")
    key, raw = text.split("=", 1)
    parts = key.strip().split(".")
    if not all(parts):
        raise ConfigError(f"--set {text}: expected key.path=value")
    if len(parts) > MAX_NESTING:
        raise ConfigError(f"--set {'.'.join(parts[:3])}...: {len(parts)} levels of keys (at most {MAX_NESTING})")
    depth, _ = text_nesting(raw)
    if depth > MAX_NESTING:
        raise ConfigError(f"--set {key.strip()}: the value nests arrays or tables {depth} deep (at most "
                          f"{MAX_NESTING})")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except (tomllib.TOMLDecodeError, ValueError):  # ValueError: an integer too long to read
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


def load_scenario(path: Path | str, overrides: Iterable[str] = ()) -> Scenario:
    """Read, override and validate a scenario file (`overrides`: a list of "key.path=value"): a path, or
    the name of a shipped scenario such as `thesis/case2` (`mjdmc.resources.resolve_scenario`)."""
    if isinstance(overrides, (str, bytes)) or not isinstance(overrides, Iterable):
        raise ConfigError(f"overrides: expected a list of 'key.path=value' strings, got {_show(overrides)}")
    overrides = list(overrides)
    tree = copy.deepcopy(_read_toml(path))
    normalise_aliases(tree)
    for text in overrides:
        parts, value = parse_override(text)
        if parts == ["avoidance", "case"]:  # the alias, so that an override wins over the file's method
            probe = {"avoidance": {"case": value}}
            normalise_aliases(probe)
            parts, value = ["avoidance", "method"], probe["avoidance"]["method"]
        apply_override(tree, parts, value)
    return scenario_from_tree(tree)


def _read_toml(path: Path | str) -> dict:
    """The parsed scenario file; every way of not being a readable UTF-8 TOML file within the bounds of
    `mjdmc.toml_files` is a ConfigError."""
    if not isinstance(path, (str, os.PathLike)) or str(path) == "":
        raise ConfigError(f"scenario: expected the path of a TOML file, got {_show(path)}")
    return read_toml_file(resolve_scenario(path), "scenario")


def check_name(name: str) -> str:
    """`name` is the default output folder `out/<name>`: a plain file name, nothing that leaves `out/`."""
    if (name in ("", ".", "..") or "/" in name or "\\" in name or os.path.isabs(name)
            or len(name) > MAX_NAME_LENGTH or any(unicodedata.category(c) == "Cc" for c in name)):
        raise ConfigError(f"name: expected a plain file name (it is the default output folder out/<name>): "
                          f"1 to {MAX_NAME_LENGTH} characters, no '/', '\\' or control character, not '.' "
                          f"or '..', got {_show(name)}")
    return name


def _check_agents(n: int) -> None:
    if not 1 <= n <= MAX_AGENTS:
        raise ConfigError(f"agents: expected 1 to {MAX_AGENTS} agents [[agents]] (the limit keeps a run in "
                          f"memory), got {n}")


def _check_control(ctl: dict, n_agents: int) -> None:
    """Horizons within memory, per-axis move suppression >= 1 (named by axis)."""
    for key, most in (("prediction_horizon", MAX_PREDICTION_HORIZON), ("control_horizon", MAX_CONTROL_HORIZON)):
        if key in ctl and not 1 <= ctl[key] <= most:
            raise ConfigError(f"control.{key}: expected an integer in [1, {most}] (the limit keeps the dynamic "
                              f"matrices in memory), got {_show(ctl[key])}")
    n_p = ctl.get("prediction_horizon", DmcConfig.prediction_horizon)
    n_u = ctl.get("control_horizon", DmcConfig.control_horizon)
    if n_agents * n_p * n_u > MAX_CONTROLLER_SIZE:
        raise ConfigError(f"control.prediction_horizon: expected agents x n_p x n_u <= {MAX_CONTROLLER_SIZE} (the "
                          f"controllers' matrices in memory), got {n_agents} x {n_p} x {n_u} = "
                          f"{n_agents * n_p * n_u}; shorten control.prediction_horizon or control.control_horizon, "
                          f"or fly fewer agents")
    lam = ctl.get("move_suppression", 1.001)
    for key, value in (lam.items() if isinstance(lam, dict) else [(None, lam)]):
        if not value >= 1:
            where = "control.move_suppression" + (f".{key}" if key else "")
            raise ConfigError(f"{where}: expected a number >= 1 (the thesis uses 1.001), got {value}")


def max_duration(n_agents: int, sample_time: float) -> float:
    """The longest run [s] of `n_agents` at control period `sample_time` [s] whose time series fit in memory
    (MAX_AGENT_PERIODS agent control periods)."""
    return MAX_AGENT_PERIODS // n_agents * sample_time


def _check_timing(duration: float, timestep: float, sample_time: float, n_agents: int) -> None:
    """A whole number of physics steps per control period and of control periods per run, within memory."""
    if not sample_time <= MAX_SAMPLE_TIME:
        raise ConfigError(f"control.sample_time: expected at most {MAX_SAMPLE_TIME} s, got {sample_time}")
    substeps = whole_periods(sample_time, timestep) if MIN_TIMESTEP <= timestep <= sample_time else None
    if not substeps or substeps > MAX_SUBSTEPS:
        raise ConfigError(f"physics.timestep: expected a divisor of control.sample_time = {sample_time} s (a "
                          f"whole number of physics steps per control period, at most {MAX_SUBSTEPS}) of at least "
                          f"{MIN_TIMESTEP} s, got {timestep}")
    if not duration >= sample_time:
        raise ConfigError(f"duration: expected at least one control period (control.sample_time = {sample_time} s), "
                          f"got {duration}")
    most = max_duration(n_agents, sample_time)
    if duration > most:
        raise ConfigError(f"duration: expected at most {most:g} s for {n_agents} agents at control.sample_time = "
                          f"{sample_time} s ({MAX_AGENT_PERIODS} agent control periods fit in memory), got {duration}")
    if whole_periods(duration, sample_time) is None:
        raise ConfigError(f"duration: expected a whole number of control periods (control.sample_time = "
                          f"{sample_time} s), got {duration} ({duration / sample_time:.4g} periods)")


def scenario_from_tree(tree: dict) -> Scenario:
    """Build a validated `Scenario` from a parsed TOML tree."""
    if not isinstance(tree, dict):
        raise ConfigError(f"scenario: expected a table of keys, got {_show(tree)}")
    check_nesting(tree, "scenario")
    validate_tree(tree)
    _check_magnitudes(tree)
    check_name(tree["name"])
    tree = copy.deepcopy(tree)
    normalise_aliases(tree)
    method_defaults = implied_settings(tree)  # the rule's defaults, where the scenario sets nothing
    for key, value in method_defaults.items():
        apply_override(tree, key.split("."), value)
    if method_defaults:
        validate_tree(tree)
    starts = tuple(tuple(float(v) for v in a["start"]) for a in tree["agents"])
    n = len(starts)
    _check_agents(n)
    if not tree["duration"] > 0:
        raise ConfigError(f"duration: expected a positive number of seconds, got {tree['duration']}")
    seed = tree.get("seed", 0)
    if seed < 0:
        raise ConfigError(f"seed: expected an integer >= 0, got {seed}")
    ctl = dict(tree.get("control", {}))
    _check_control(ctl, n)
    adjacency = tree["topology"]["adjacency"]
    validate_adjacency(adjacency, n)
    limits = ControlLimits(torque=float(ctl.pop("torque_limit", 12.0)), thrust=float(ctl.pop("thrust_limit", 20.0)))
    control = DmcConfig(limits=limits, **ctl)
    timestep = float(tree.get("physics", {}).get("timestep", 0.002))
    mixer = check_mixer(tree.get("physics", {}).get("mixer", "clip"))
    _check_timing(float(tree["duration"]), timestep, control.sample_time, n)
    form = dict(tree.get("formation", {}))
    for key in ("offsets", "goals"):
        if key in form:
            form[key] = tuple(tuple(p) for p in form[key])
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
    plant_capabilities(plant)  # validates the name against the registered plants
    sensing, communication, faults, aero = _realism(tree, n, control.sample_time, plant)
    obstacles = tuple(Obstacle(tuple(float(v) for v in o["center"]), float(o["radius"]),
                               tuple(float(v) for v in o.get("velocity", (0.0, 0.0, 0.0))))
                      for o in tree.get("obstacles", []))
    controller = tree.get("controller", "dmc")
    controller_factory(controller)  # validates the name
    return Scenario(name=tree["name"], starts=starts, adjacency=tuple(map(tuple, adjacency)), controller=controller,
                    formation=formation, control=control, avoidance=avoidance, obstacles=obstacles,
                    duration=float(tree["duration"]), timestep=timestep,
                    seed=int(seed), start_jitter=jitter, description=tree.get("description", ""), plant=plant,
                    sensing=sensing, communication=communication, faults=faults, aero=aero, mixer=mixer,
                    method_defaults=method_defaults)


def _realism(tree: dict, n_agents: int, sample_time: float,
             plant: str) -> tuple[SensingConfig | None, CommunicationConfig, tuple[Fault, ...], AeroConfig]:
    """`[sensing]`, `[communication]`, `[[faults]]` and the air of `[physics]`, validated (types are
    checked by the schema; ranges here, naming the dotted key)."""
    physics = tree.get("physics", {})
    aero = AeroConfig(wind=tuple(float(v) for v in physics.get("wind", (0.0, 0.0, 0.0))),
                      gust=float(physics.get("gust", 0.0)), gust_time=float(physics.get("gust_time", 1.0)),
                      drag=physics.get("drag", False), ground_effect=physics.get("ground_effect", False),
                      downwash=physics.get("downwash", False))
    aero.validate(plant)
    sensing = None
    if "sensing" in tree:
        table = dict(tree["sensing"])
        sensing = SensingConfig(**{k: (v if k == "estimator" else float(v)) for k, v in table.items()})
        sensing.validate(sample_time)
    table = dict(tree.get("communication", {}))
    communication = CommunicationConfig(delay=float(table.get("delay", 0.0)), loss=float(table.get("loss", 0.0)),
                                        burst=table.get("burst", 1),
                                        range=float(table["range"]) if "range" in table else None)
    communication.validate(sample_time)
    faults = tuple(Fault(agent=f["agent"], time=float(f["time"]), kind=f["kind"]) for f in tree.get("faults", []))
    validate_faults(faults, n_agents, plant, rotors=plant_capabilities(plant).rotors)
    return sensing, communication, faults, aero
