"""Each scenario key declared once (`mjdmc.settings`): the schema, the range and choice checks, the defaults and
docs/cli.md's table all come from the declaration, and no configuration field is left undeclared."""

import copy
import dataclasses
import inspect
import math
from dataclasses import dataclass
from pathlib import Path

import pytest

from mjdmc.errors import ConfigError
from mjdmc.scenario import KEYS, SCHEMA, Scenario, keys_markdown, scenario_from_tree
from mjdmc.settings import (BOOLEAN, NUMBER, STRING, check_fields, declared_keys, from_table, markdown_rows, setting,
                            table)

ROOT = Path(__file__).resolve().parents[1]
#: the least scenario: every other key at its default
MINIMAL = {"name": "least", "duration": 1.0, "agents": [{"start": [0.0, 0.0, 0.0, 0.0]}, {"start": [3.0, 0.0, 0.0, 0.0]}],
           "topology": {"adjacency": [[0, 1], [1, 0]]}}
#: an item that each array of tables needs, to which a key under test is added
ITEMS = {"agents": {"start": [6.0, 0.0, 0.0, 0.0]}, "obstacles": {"center": [50.0, 0.0, 5.0], "radius": 1.0},
         "faults": {"agent": 1, "time": 1.0, "kind": "silent"}}


def _with(key, value) -> tuple[dict, str]:
    """MINIMAL with `key` set to `value`, and the dotted path that names it (`faults.1.time` in an array)."""
    tree = copy.deepcopy(MINIMAL)
    section, _, name = key.name.rpartition(".")
    if not section:
        tree[name] = value
        return tree, name
    if key.array:
        items = tree.setdefault(section, [])
        if not items:
            items.append(copy.deepcopy(ITEMS[section]))
        items[0][name] = value
        return tree, f"{section}.1.{name}"
    tree.setdefault(section, {})[name] = value
    return tree, key.name


def _outside(interval) -> float:
    """A value just outside the interval."""
    return interval.low - (0.0 if interval.low_open else 1.0) if interval.low > -math.inf else interval.high + 1.0


def _classes(cls) -> list[type]:
    """`cls` and the configurations its tables hold, recursively."""
    found = [cls]
    for f in dataclasses.fields(cls):
        if "mjdmc.table" in f.metadata:
            found += _classes(f.metadata["mjdmc.table"][1])
    return found


def test_docs_cli_md_holds_the_table_of_the_declarations():
    text = (ROOT / "docs" / "cli.md").read_text()
    committed = text.split("<!-- scenario keys: begin -->\n", 1)[1].split("<!-- scenario keys: end -->\n", 1)[0]
    assert committed == keys_markdown(), "run .venv/bin/python tools/scenario_keys.py"


def test_every_field_of_a_scenario_configuration_is_a_declared_key_or_a_table():
    """A field added without its declaration fails here; with it, it is in SCHEMA, the checks and the docs."""
    undeclared = [f"{cls.__name__}.{f.name}" for cls in _classes(Scenario) for f in dataclasses.fields(cls)
                  if not {"mjdmc.setting", "mjdmc.table"} & set(f.metadata)]
    assert undeclared == ["Scenario.method_defaults"]  # what the loader records, not a key of the file


@pytest.mark.parametrize("key", KEYS, ids=lambda k: k.name)
def test_every_declared_key_is_in_the_schema_and_the_docs(key):
    section, _, name = key.name.rpartition(".")
    spec = SCHEMA if not section else SCHEMA[section][0] if key.array else SCHEMA[section]
    assert spec[name] == key.setting.kind
    written = key.name if not key.array else key.name.replace(".", ".<i>.", 1)
    assert f"| `{written}` | " in keys_markdown()
    assert key.setting.doc


def test_the_loader_leaves_every_key_it_is_not_given_at_the_configurations_default():
    loaded = scenario_from_tree(copy.deepcopy(MINIMAL))
    assert loaded == Scenario(name="least", duration=1.0, starts=((0.0, 0.0, 0.0, 0.0), (3.0, 0.0, 0.0, 0.0)),
                              adjacency=((0, 1), (1, 0)))


@pytest.mark.parametrize("key", [k for k in KEYS if k.field is not None and k.default not in (None, {}, ())
                                 and not k.setting.required], ids=lambda k: k.name)
def test_a_key_given_its_declared_default_changes_nothing(key):
    value = key.default
    value = list(value) if isinstance(value, tuple) else value
    tree, _ = _with(key, value)
    base, _ = _with(key, value)
    section, _, name = key.name.rpartition(".")
    (base[section][0] if key.array else base.get(section, base)).pop(name)
    assert scenario_from_tree(tree) == scenario_from_tree(base)


@pytest.mark.parametrize("key", [k for k in KEYS if k.setting.range is not None or k.setting.choices],
                         ids=lambda k: k.name)
def test_every_range_and_choice_is_checked_in_one_line_naming_the_key(key):
    s = key.setting
    value = "bogus" if s.choices else _outside(s.range)
    if s.kind == "an integer" and not isinstance(value, str):
        value = int(value)
    tree, path = _with(key, value)
    with pytest.raises(ConfigError) as err:
        scenario_from_tree(tree)
    expected = f"one of {list(s.choices)}, got 'bogus'" if s.choices else f"{s.expected()}, got {value}"
    assert str(err.value) == f"{path}: expected {expected}"


def test_one_declaration_gives_the_kind_the_check_the_default_and_the_row():
    @dataclass(frozen=True)
    class Inner:
        level: float = setting(2.0, NUMBER, "how high", unit="m", range="(0, 10]")

    @dataclass(frozen=True)
    class Outer:
        mode: str = setting("a", STRING, "which", choices=("a", "b"))
        loud: bool = setting(False, BOOLEAN, "whether")
        inner: Inner = table(None, Inner, Inner())

    keys = declared_keys(Outer, "extra")
    assert [(k.name, k.setting.kind, k.default) for k in keys] == [
        ("extra.mode", STRING, "a"), ("extra.loud", BOOLEAN, False), ("extra.level", NUMBER, 2.0)]
    built = from_table(Outer, {"mode": "b", "level": 3})
    assert built == Outer(mode="b", inner=Inner(level=3.0)) and isinstance(built.inner.level, float)
    check_fields(built, "extra")
    with pytest.raises(ConfigError, match=r"^extra.level: expected a number of metres in \(0, 10\], got 11$"):
        check_fields(Inner(level=11), "extra")
    with pytest.raises(ConfigError, match=r"^extra.mode: expected one of \['a', 'b'\], got 'c'$"):
        check_fields(Outer(mode="c"), "extra")
    assert "| `extra.level` | number | `2.0` | m | (0, 10] | how high |" in markdown_rows(keys)


def _direct_cases():
    """(class, field name, value out of range, the key the message must name) for every ranged setting of a
    configuration that can be built from its defaults alone (the Python API's way in, not the file's)."""
    cases = []
    by_field = {id(k.field): k for k in KEYS if k.field is not None}
    for cls in _classes(Scenario):
        try:
            cls()
        except TypeError:  # a configuration with required fields (the scenario itself, the agents)
            continue
        for f in dataclasses.fields(cls):
            key = by_field.get(id(f))
            if key is None or key.array or key.setting.range is None or key.setting.kind not in (NUMBER, "integer"):
                continue
            cases.append(pytest.param(cls, f.name, _outside(key.setting.range), key.name,
                                      id=f"{cls.__name__}.{f.name}"))
    return cases


#: the argument of each `validate` a configuration checks itself with when the scenario is read
VALIDATE_ARGUMENTS = {"n_agents": 4, "sample_time": 0.05, "plant": "mujoco"}


@pytest.mark.parametrize("cls, field, value, key", _direct_cases())
def test_a_configuration_built_in_python_names_the_scenario_key_of_a_value_out_of_range(cls, field, value, key):
    """Built and validated as the scenario reader does (its `validate`, where it has one, else at
    construction): the one-line message names the key as the file writes it."""
    with pytest.raises(ConfigError) as err:
        config = cls(**{field: value})
        validate = getattr(config, "validate", None)
        if validate is not None:
            (name,) = inspect.signature(validate).parameters
            validate(VALIDATE_ARGUMENTS[name])
    assert str(err.value).startswith(f"{key}: expected "), str(err.value)


def test_the_direct_cases_cover_the_tables_a_user_builds():
    covered = {p.values[0].__name__ for p in _direct_cases()}
    assert {"ControlLimits", "DmcConfig"} <= covered, covered
