"""Scenario files (TOML): the public schema, strict validation, `--set` overrides.

Every key is checked; an error names the dotted key and what was expected, in one line (`ConfigError`).
Each key is declared once, as a field of the configuration that holds it (`mjdmc.settings`: kind,
default, unit, range or choices, meaning); `Scenario` holds the top-level keys and the tables.  From
these declarations come `SCHEMA` (the kinds the file's values are checked against), the required keys,
the keys within the arena bound (`MAGNITUDES`), the defaults and the table of every key in docs/cli.md
("Scenario keys", `keys_markdown`; tools/scenario_keys.py writes it).  What involves several keys
(the timing, the adjacency against the agents, a rule's parameters, the limits that keep a run in
memory) is checked here and by the configurations, each naming its key.

Overrides: `key.path=value` where value is a TOML value (a bare word is a
string); list items are addressed by 1-based position, as agents are
numbered: `agents.2.start=[0, 0, 0, 0]`, `avoidance.directions.1=y`,
`control.move_suppression.z=1.1` (a single lambda becomes a table first);
an array of tables is a TOML inline array:
`--set 'faults=[{agent = 1, time = 5.0, kind = "motor_out"}]'`.

The limits and why (docs/cli.md, "Limits, and why"): at most MAX_AGENTS agents, agents x n_p x n_u <=
MAX_CONTROLLER_SIZE and agents x duration / sample_time <= MAX_AGENT_PERIODS; `physics.timestep` at
least MIN_TIMESTEP and at most MAX_SUBSTEPS steps per control period; no NaN or infinity anywhere,
`avoidance.params` included; the file at most 4 MiB and nested at most 32 deep, `--set` keys and
values too (`mjdmc.toml_files`).
"""

from __future__ import annotations

import copy
import dataclasses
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
from mjdmc.control.avoidance.rules import check_requirements, implied_settings
from mjdmc.control.dmc.config import DmcConfig
from mjdmc.control.multiagent.channel import CommunicationConfig
from mjdmc.control.multiagent.consensus import validate_adjacency
from mjdmc.control.multiagent.formation import FormationConfig, altitudes
from mjdmc.control.protocol import PARAMS_KEY, controller_params
from mjdmc.errors import ConfigError
from mjdmc.faults import Fault, validate_faults
from mjdmc.plant.linear_model import AXES
from mjdmc.plant.mixer import MIXERS
from mjdmc.plant.scene import Obstacle
from mjdmc.resources import resolve_scenario
from mjdmc.settings import (INTEGER, MATRIX, NUMBER, STRING, TABLE, VECTOR4, Key, Setting, convert, declared_keys,
                            from_table, markdown_rows, setting, table)
from mjdmc.sim.aerodynamics import AeroConfig
from mjdmc.sim.loop import whole_periods
from mjdmc.sim.plant import plant_capabilities
from mjdmc.sim.sensing import SensingConfig
from mjdmc.toml_files import MAX_NESTING, check_nesting, read_toml_file, text_nesting

# Upper bounds that keep a run within about 1.5 GB of memory (measured: docs/cli.md).
MAX_AGENTS = 512
MAX_CONTROLLER_SIZE = 4_000_000  # agents x n_p x n_u: the controllers' matrices (about 270 bytes each)
MAX_AGENT_PERIODS = 2_000_000  # agents x control periods: the time series (about 0.8 kB each)
MIN_TIMESTEP = 1e-5  # [s] physics step
MAX_SUBSTEPS = 10_000  # physics steps per control period
MAX_NAME_LENGTH = 100  # characters of `name`, a folder name


@dataclass(frozen=True)
class Scenario:
    """One run: agents, topology, formation, controller, avoidance, obstacles.

    Attributes:
        name: scenario name.
        starts: (x, y, z, psi) per agent [m, m, m, rad].
        adjacency: N x N, a_ij = 1 when i receives from j.
        controller: the registered team controller that flies it (`mjdmc.control.protocol`).
        controller_params: the controller's parameters, validated: its registered defaults overridden
            by the scenario's `controller_params` ({} for a controller without any).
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

    name: str = setting(kind=STRING, doc="the scenario's name: the default output folder out/<name>", required=True,
                        rule=f"a plain file name of 1 to {MAX_NAME_LENGTH} characters")
    starts: tuple = setting(kind=VECTOR4, doc="each agent's start (x, y, z, psi) [[agents]]", unit="m, psi in rad",
                            key="agents.start", item=True, required=True, magnitude=True,
                            rule=f"1 to {MAX_AGENTS} agents; above the ground, apart, outside the obstacles")
    adjacency: tuple = setting(kind=MATRIX, doc="the communication graph: a_ij = 1 when agent i receives from j",
                               key="topology.adjacency", required=True,
                               rule="N x N of 0/1, no self edges, a directed spanning tree")
    controller: str = setting("dmc", STRING, "the registered team controller (mjdmc list)",
                              rule="a registered controller")
    controller_params: dict[str, Any] = setting(kind=TABLE, doc="the controller's own parameters (docs/extending.md)",
                                                rule="the controller's keys only; no NaN or infinity",
                                                default_factory=dict, key=PARAMS_KEY)
    formation: FormationConfig = table("formation", FormationConfig, FormationConfig())
    control: DmcConfig = table("control", DmcConfig, default_factory=DmcConfig)
    avoidance: AvoidanceConfig = table("avoidance", AvoidanceConfig, AvoidanceConfig())
    obstacles: tuple[Obstacle, ...] = table("obstacles", Obstacle, (), array=True)
    duration: float = setting(200.0, NUMBER, "simulated time", unit="s", range="(0, inf)", required=True,
                              rule=f"a whole number of control periods; agents x duration / sample_time <= "
                                   f"{MAX_AGENT_PERIODS}")
    timestep: float = setting(0.002, NUMBER, "the physics step", unit="s", key="physics.timestep",
                              rule=f"a divisor of control.sample_time, >= {MIN_TIMESTEP:g} s, at most {MAX_SUBSTEPS} "
                                   f"steps per control period")
    seed: int = setting(0, INTEGER, "seeds every random draw: start jitter, sensor noise, losses, gusts",
                        range="[0, inf)")
    start_jitter: float = setting(0.0, NUMBER, "std. dev. of a random x-y offset of every start (0: none)", unit="m",
                                  range="[0, inf)", magnitude=True)
    description: str = setting("", STRING, "what the scenario is (mjdmc list)")
    plant: str = setting("mujoco", STRING, "what flies: MuJoCo, or the thesis' linear or nonlinear model",
                         rule="a plant of mjdmc list")
    sensing: SensingConfig | None = table("sensing", SensingConfig, None)
    communication: CommunicationConfig = table("communication", CommunicationConfig, CommunicationConfig())
    faults: tuple[Fault, ...] = table("faults", Fault, (), array=True)
    aero: AeroConfig = table("physics", AeroConfig, AeroConfig())
    mixer: str = setting("clip", STRING, "rotor forces out of [0, f_max]: each clipped, or the torques kept (ours)",
                         key="physics.mixer", choices=MIXERS)
    method_defaults: dict[str, Any] = field(default_factory=dict)

    def flown_starts(self) -> tuple:
        """The starts with the seeded x-y jitter applied (the starts themselves when it is 0)."""
        if self.start_jitter == 0:
            return self.starts
        offsets = np.random.default_rng(self.seed).normal(0.0, self.start_jitter, (len(self.starts), 2))
        return tuple((x + dx, y + dy, z, psi) for (x, y, z, psi), (dx, dy) in zip(self.starts, offsets))


#: `avoidance.case`, the one key that is no configuration's field: an alias replaced by avoidance.method
CASE_ALIAS = Key("avoidance.case", Setting(INTEGER, "an alias: 0 .. 4 is method = \"none\", \"case1\" .. \"case4\"",
                                           choices=None, rule="0 .. 4, agreeing with avoidance.method"),
                 None, "avoidance", False)


def _keys() -> list[Key]:
    """The declared keys: the top-level ones, then table by table in the order `Scenario` holds them."""
    keys = declared_keys(Scenario)
    at = next(i for i, key in enumerate(keys) if key.name == "avoidance.method") + 1
    keys = keys[:at] + [CASE_ALIAS] + keys[at:]
    tables = list(dict.fromkeys(key.table for key in keys))
    return sorted(keys, key=lambda key: (bool(key.table), tables.index(key.table)))


#: every key of a scenario file, in the order of docs/cli.md
KEYS: list[Key] = _keys()


def _schema(keys: list[Key]) -> dict[str, Any]:
    """{key: kind}, {table: {key: kind}} and {array: [{key: kind}]} of the keys."""
    schema: dict[str, Any] = {}
    for key in keys:
        if not key.table:
            schema[key.name] = key.setting.kind
        else:
            name = key.name.rsplit(".", 1)[1]
            inner = schema.setdefault(key.table, [{}] if key.array else {})
            (inner[0] if key.array else inner)[name] = key.setting.kind
    return schema


SCHEMA: dict[str, Any] = _schema(KEYS)
#: the required keys of a table or of each item of an array of tables
REQUIRED_IN: dict[str, tuple[str, ...]] = {
    t: tuple(k.name.rsplit(".", 1)[1] for k in KEYS if k.table == t and k.setting.required)
    for t in dict.fromkeys(k.table for k in KEYS if k.table and k.setting.required)}
#: the required top-level keys: the scalars, then the tables holding a key that `Scenario` itself requires
def _own(key: Key) -> bool:
    """Whether `Scenario` declares the key itself (not through a table it holds)."""
    return any(key.field is f for f in dataclasses.fields(Scenario))


REQUIRED = (tuple(k.name for k in KEYS if not k.table and k.setting.required)
            + tuple(dict.fromkeys(k.table for k in KEYS if k.table and k.setting.required and _own(k))))
#: the keys within the arena bound MAX_MAGNITUDE (`mjdmc.bounds`; a number or lists of numbers, `agents.start`
#: each agent's) and their units
MAGNITUDES = {k.name: k.setting.unit for k in KEYS if k.setting.magnitude}
#: the keys `Scenario` declares itself, checked and converted by `scenario_from_tree` (not those of each agent)
_OWN = tuple(k for k in KEYS if _own(k) and not k.setting.item)


def keys_markdown() -> str:
    """The table of every scenario key in docs/cli.md ("Scenario keys")."""
    return markdown_rows(KEYS)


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
                for required in REQUIRED_IN.get(key, ()):
                    if required not in item:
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
    if isinstance(case, bool) or not isinstance(case, int) or case not in CASE_METHODS:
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


def _check_controller_size(control: DmcConfig, n_agents: int) -> None:
    """The controllers' matrices within memory: agents x n_p x n_u <= MAX_CONTROLLER_SIZE."""
    n_p, n_u = control.prediction_horizon, control.control_horizon
    if n_agents * n_p * n_u > MAX_CONTROLLER_SIZE:
        raise ConfigError(f"control.prediction_horizon: expected agents x n_p x n_u <= {MAX_CONTROLLER_SIZE} (the "
                          f"controllers' matrices in memory), got {n_agents} x {n_p} x {n_u} = "
                          f"{n_agents * n_p * n_u}; shorten control.prediction_horizon or control.control_horizon, "
                          f"or fly fewer agents")


def max_duration(n_agents: int, sample_time: float) -> float:
    """The longest run [s] of `n_agents` at control period `sample_time` [s] whose time series fit in memory
    (MAX_AGENT_PERIODS agent control periods)."""
    return MAX_AGENT_PERIODS // n_agents * sample_time


def _check_timing(duration: float, timestep: float, sample_time: float, n_agents: int) -> None:
    """A whole number of physics steps per control period and of control periods per run, within memory."""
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


def _lookup(tree: dict, key: str) -> Any:
    """The value of the dotted `key` in the tree (None where it gives none)."""
    node: Any = tree
    for part in key.split("."):
        node = node.get(part) if isinstance(node, dict) else None
    return node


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
    starts = tuple(convert(VECTOR4, a["start"]) for a in tree["agents"])
    n = len(starts)
    _check_agents(n)
    own = {}  # the Scenario's own keys the tree gives, checked against their ranges and choices
    for key in _OWN:
        value = _lookup(tree, key.name)
        if value is not None:
            key.setting.check(key.name, value)
            own[key.field.name] = convert(key.setting.kind, value)
    control = from_table(DmcConfig, tree.get("control", {}))
    _check_controller_size(control, n)
    validate_adjacency(tree["topology"]["adjacency"], n)
    scenario = Scenario(starts=starts, control=control, method_defaults=method_defaults, **own)
    _check_timing(scenario.duration, scenario.timestep, control.sample_time, n)
    formation = from_table(FormationConfig, tree.get("formation", {}))
    formation.slot_offsets(n)  # validates shape, radius and offsets against n
    altitudes(n, formation.altitude, formation.altitude_step)
    avoidance = from_table(AvoidanceConfig, tree.get("avoidance", {}))
    avoidance.validate(n)
    check_requirements(tree)  # what the rule cannot fly without, where the scenario sets another value
    plant_capabilities(scenario.plant)  # validates the name against the registered plants
    sensing, communication, faults, aero = _realism(tree, n, control.sample_time, scenario.plant)
    obstacles = tuple(from_table(Obstacle, o) for o in tree.get("obstacles", []))
    params = controller_params(scenario.controller, tree.get(PARAMS_KEY, {}), n)
    return dataclasses.replace(scenario, formation=formation, avoidance=avoidance, obstacles=obstacles,
                               sensing=sensing, communication=communication, faults=faults, aero=aero,
                               controller_params=params)


def _realism(tree: dict, n_agents: int, sample_time: float,
             plant: str) -> tuple[SensingConfig | None, CommunicationConfig, tuple[Fault, ...], AeroConfig]:
    """`[sensing]`, `[communication]`, `[[faults]]` and the air of `[physics]`, validated (types are
    checked by the schema; ranges here, naming the dotted key)."""
    aero = from_table(AeroConfig, tree.get("physics", {}))
    aero.validate(plant)
    sensing = from_table(SensingConfig, tree["sensing"]) if "sensing" in tree else None
    if sensing is not None:
        sensing.validate(sample_time)
    communication = from_table(CommunicationConfig, tree.get("communication", {}))
    communication.validate(sample_time)
    faults = tuple(from_table(Fault, f) for f in tree.get("faults", []))
    validate_faults(faults, n_agents, plant, rotors=plant_capabilities(plant).rotors)
    return sensing, communication, faults, aero
