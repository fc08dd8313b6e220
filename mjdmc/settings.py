"""Scenario keys declared once: each a dataclass field carrying its kind, unit, range or choices and meaning.

A configuration dataclass declares each key a scenario file may set as a field made by `setting`:

    delay: float = setting(0.0, NUMBER, "message delay, whole control periods", unit="s", range="[0, inf)")

and a field holding a table of them (a dataclass of such fields) with `table`.  From these declarations
`mjdmc.scenario` generates its `SCHEMA` (the kinds), the arena bound's keys (`magnitude`), the required
keys and the table of docs/cli.md ("Scenario keys"); the dataclass default is the key's default; and
`check_fields` checks a built configuration's values against their ranges and choices, in one-line
`ConfigError`s naming the dotted key: `communication.delay: expected a number of seconds >= 0, got -1`.
What involves more than one key (a timestep that divides the control period, matrix shapes, a
distance beyond twice the safety radius) stays code beside the configuration; `rule` says it for the
docs.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from mjdmc.errors import ConfigError

# kinds: what a key's value is in the TOML file (the loader checks them, `mjdmc.scenario`)
NUMBER = "a number"
INTEGER = "an integer"
STRING = "a string"
BOOLEAN = "boolean"
VECTOR3 = "vector3"  # a list of 3 numbers
VECTOR4 = "vector4"  # a list of 4 numbers
LAMBDA = "lambda"  # a number, or a table of one number per axis {x, y, z, psi}
PAIRS = "pairs"  # a list of [dx, dy]
POINTS = "points"  # a list of [x, y, z]
MATRIX = "matrix"  # a list of rows of numbers
TABLE = "table"  # a free-form table (no NaN or infinity in it)
STRINGS = "strings"  # a list of strings
INTEGERS = "integers"  # a list of integers
#: how each kind reads in the docs
KIND_NAMES = {NUMBER: "number", INTEGER: "integer", STRING: "string", BOOLEAN: "boolean", VECTOR3: "3 numbers",
              VECTOR4: "4 numbers", LAMBDA: "number or {x, y, z, psi}", PAIRS: "list of [dx, dy]",
              POINTS: "list of [x, y, z]", MATRIX: "rows of numbers", TABLE: "table", STRINGS: "list of strings",
              INTEGERS: "list of integers"}
#: units a message spells out ("a positive number of seconds"); others stand in brackets ("[m/s]")
UNIT_WORDS = {"s": "seconds", "m": "metres", "rad": "radians"}
_SETTING, _TABLE = "mjdmc.setting", "mjdmc.table"
_CONSTANTS = {"inf": math.inf, "pi": math.pi, "pi/2": math.pi / 2}


@dataclass(frozen=True)
class Interval:
    """An interval as the docs write it (`text`: "[0, 1)", "(0, inf)", "(0, pi/2)") and its bounds."""

    text: str
    low: float
    high: float
    low_open: bool
    high_open: bool

    @classmethod
    def parse(cls, text: str) -> "Interval":
        """`text` with bounds that are numbers, inf or pi/2 (a malformed one is a ValueError where declared)."""
        tight = text.replace(" ", "")
        if len(tight) < 5 or tight[0] not in "[(" or tight[-1] not in "])" or tight.count(",") != 1:
            raise ValueError(f"an interval such as [0, 1) or (0, inf), not {text!r}")
        low, high = (_CONSTANTS[b] if b in _CONSTANTS else float(b) for b in tight[1:-1].split(","))
        return cls(text, low, high, tight[0] == "(", tight[-1] == ")")

    def __contains__(self, value: float) -> bool:
        above = self.low < value if self.low_open else self.low <= value
        return above and (value < self.high if self.high_open else value <= self.high)

    def phrase(self, noun: str, unit: str) -> str:
        """`noun` (with the unit spelled out) within the interval: "a positive number of seconds",
        "an integer >= 1", "a number in [0, 1)"."""
        of = f" of {UNIT_WORDS[unit]}" if unit in UNIT_WORDS else ""
        if self.high == math.inf and self.low == 0 and self.low_open:
            return f"a positive {noun.split(' ', 1)[1]}{of}"
        if self.high == math.inf:
            return f"{noun}{of} {'>' if self.low_open else '>='} {self.low:g}"
        return f"{noun}{of} in {self.text}"

    def brief(self) -> str:
        """As the docs' table writes it: "> 0", ">= 1", "[0, 1)"."""
        if self.high == math.inf:
            return f"{'>' if self.low_open else '>='} {self.low:g}"
        return self.text


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _whole(value: Any) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, int):
        return True
    try:
        return float(value).is_integer()
    except (TypeError, ValueError, OverflowError):
        return False


@dataclass(frozen=True)
class Setting:
    """One scenario key.

    Attributes:
        kind: what the file holds (NUMBER, INTEGER, ..., the kinds above).
        doc: what it means, one phrase (docs/cli.md).
        unit: SI unit ("s", "m", "m/s", "rad", ...), "" for none.
        range: the interval a number or integer must lie in (None: any).
        choices: the values a string may take (None: any, or checked by code: a registry).
        why: why the range, added to its message ("the limit keeps the dynamic matrices in memory").
        rule: what code checks beyond range and choices, for the docs ("a divisor of control.sample_time").
        magnitude: every number within the arena bound (`mjdmc.bounds`).
        required: the file must give it.
        key: the key, when not the field's name: a name in the field's table ("torque_limit"), or a
            dotted key from the top ("physics.timestep").
        item: the key is one of each item's of an array of tables ("agents.start").
        shown: the default as the docs show it (None: the field's default).
    """

    kind: str
    doc: str
    unit: str = ""
    range: Interval | None = None
    choices: tuple | None = None
    why: str = ""
    rule: str = ""
    magnitude: bool = False
    required: bool = False
    key: str | None = None
    item: bool = False
    shown: str | None = None

    def expected(self) -> str:
        """What a value out of range is told it should be."""
        noun = INTEGER if self.kind == INTEGER else NUMBER
        text = self.range.phrase(noun, self.unit) if self.range is not None else noun
        if self.unit and self.unit not in UNIT_WORDS:
            text += f" [{self.unit}]"
        return text + (f" ({self.why})" if self.why else "")

    def check(self, where: str, value: Any) -> None:
        """A one-line ConfigError naming `where` unless `value` is within the range and among the choices
        (None, an optional key's default, passes; a LAMBDA table is checked per axis)."""
        if value is None:
            return
        if self.kind == LAMBDA and isinstance(value, dict):
            for axis, v in value.items():
                self.check(f"{where}.{axis}", v)
            return
        if self.choices is not None and (not isinstance(value, str) or value not in self.choices):
            raise ConfigError(f"{where}: expected one of {list(self.choices)}, got {value!r}")
        if self.range is None:
            return
        if not (_is_number(value) and (self.kind != INTEGER or _whole(value)) and value in self.range):
            raise ConfigError(f"{where}: expected {self.expected()}, got {value}")


def setting(default: Any = dataclasses.MISSING, kind: str = NUMBER, doc: str = "", *,
            default_factory: Callable[[], Any] | Any = dataclasses.MISSING, range: str | None = None,
            choices: Iterable | None = None, **declared) -> Any:
    """A dataclass field that is a scenario key (`Setting`'s attributes as keywords; `range` as text)."""
    spec = Setting(kind, doc, range=Interval.parse(range) if range is not None else None,
                   choices=tuple(choices) if choices is not None else None, **declared)
    return dataclasses.field(default=default, default_factory=default_factory, metadata={_SETTING: spec})


def table(name: str | None, cls: type, default: Any = dataclasses.MISSING, *,
          default_factory: Callable[[], Any] | Any = dataclasses.MISSING, array: bool = False) -> Any:
    """A dataclass field holding the configuration `cls` whose settings are the keys of table `name`
    (None: of the table the field itself is in); `array`: an array of tables, a tuple of `cls`."""
    return dataclasses.field(default=default, default_factory=default_factory,
                             metadata={_TABLE: (name, cls, array)})


@dataclass(frozen=True)
class Key:
    """A declared key: its dotted name (`faults.kind` for each item's of an array), its declaration,
    the field that carries it (None: a key that is no field, an alias), the table it lies in ("" at the
    top) and whether that is an array of tables."""

    name: str
    setting: Setting
    field: dataclasses.Field | None
    table: str
    array: bool

    @property
    def default(self) -> Any:
        if self.field is None:
            return None
        if self.field.default is not dataclasses.MISSING:
            return self.field.default
        if self.field.default_factory is not dataclasses.MISSING:
            return self.field.default_factory()
        return None


def declared_keys(cls: type, table_name: str = "", array: bool = False) -> list[Key]:
    """Every key declared by `cls` and the tables it holds, in declaration order."""
    keys = []
    for f in dataclasses.fields(cls):
        if _SETTING in f.metadata:
            spec: Setting = f.metadata[_SETTING]
            name = spec.key or f.name
            if "." in name:
                keys.append(Key(name, spec, f, name.rsplit(".", 1)[0], spec.item))
            else:
                keys.append(Key(f"{table_name}.{name}" if table_name else name, spec, f, table_name, array))
        elif _TABLE in f.metadata:
            name, inner, inner_array = f.metadata[_TABLE]
            keys += declared_keys(inner, table_name if name is None else name, inner_array if name else array)
    return keys


def check_fields(config: Any, where: str) -> None:
    """Check every declared field of the dataclass `config` against its range and choices (a table it holds
    checks itself); `where` names its table in the messages ("control", "faults.2")."""
    for f in dataclasses.fields(config):
        if _SETTING in f.metadata:
            spec = f.metadata[_SETTING]
            spec.check(f"{where}.{spec.key or f.name}", getattr(config, f.name))


def convert(kind: str, value: Any) -> Any:
    """A value of the TOML file as its configuration holds it: numbers as floats, lists as tuples."""
    if kind == NUMBER:
        return float(value)
    if kind in (VECTOR3, VECTOR4):
        return tuple(float(v) for v in value)
    if kind in (PAIRS, POINTS):
        return tuple(tuple(float(v) for v in p) for p in value)
    if kind == MATRIX:
        return tuple(map(tuple, value))
    if kind in (STRINGS, INTEGERS):
        return tuple(value)
    return value


def from_table(cls: type, values: dict, **given) -> Any:
    """`cls` built from a checked table of the file: each declared key it gives, converted (`convert`),
    the fields' defaults for the others; `given` sets fields directly."""
    arguments = dict(given)
    for f in dataclasses.fields(cls):
        if f.name in given:
            continue
        if _SETTING in f.metadata:
            spec = f.metadata[_SETTING]
            name = spec.key or f.name
            if "." not in name and name in values:
                arguments[f.name] = convert(spec.kind, values[name])
        elif _TABLE in f.metadata and f.metadata[_TABLE][0] is None:
            arguments[f.name] = from_table(f.metadata[_TABLE][1], values)
    return cls(**arguments)


def shown_default(key: Key) -> str:
    """The default as docs/cli.md shows it, in TOML: `0.05`, `"dmc"`, `false`, `[0.0, 0.0, 0.0]`; none, or
    required."""
    if key.setting.shown is not None:
        return key.setting.shown
    if key.setting.required:
        return "required"
    value = key.default
    if value is None or value == ():
        return "none"
    return f"`{_toml(value)}`"


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    return repr(value)


def markdown_rows(keys: Iterable[Key]) -> str:
    """The rows of docs/cli.md's table of scenario keys: key, kind, default, unit, what is accepted, meaning."""
    lines = ["| key | kind | default | unit | accepted | meaning |", "|---|---|---|---|---|---|"]
    for key in keys:
        s = key.setting
        accepted = [s.range.brief() if s.range is not None else "",
                    " \\| ".join(f'`"{c}"`' for c in s.choices) if s.choices else "",
                    "within the arena bound" if s.magnitude else "", _cell(s.rule)]
        name = key.name if not key.array else key.name.replace(".", ".<i>.", 1)
        lines.append(f"| `{name}` | {KIND_NAMES[s.kind]} | {shown_default(key)} | {s.unit} | "
                     f"{'; '.join(a for a in accepted if a)} | {_cell(s.doc)} |")
    return "\n".join(lines) + "\n"


def _cell(text: str) -> str:
    """`text` in a Markdown table cell."""
    return text.replace("|", "\\|")
