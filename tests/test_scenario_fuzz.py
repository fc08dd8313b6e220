"""Fuzzing the scenario loader: whatever the tree, the file or the overrides, the only error is ConfigError.

The default suite replays the same examples every time (derandomised, no example database), so that a
failure is always the change's; `MJDMC_FUZZ_EXAMPLES=5000 pytest tests/test_scenario_fuzz.py` explores
afresh with that many examples per test.  Each bug found so far stays as an `@example`.
"""

import copy
import os
import tempfile
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from mjdmc.errors import ConfigError
from mjdmc.scenario import SCHEMA, Scenario, load_scenario, scenario_from_tree

ROOT = Path(__file__).resolve().parents[1]
CASE2 = ROOT / "scenarios" / "thesis" / "case2.toml"
CASE2_TEXT = CASE2.read_text()
CASE2_TREE = tomllib.loads(CASE2_TEXT)
EXPLORE = int(os.environ.get("MJDMC_FUZZ_EXAMPLES", "0"))
FUZZ = settings(max_examples=EXPLORE or 150, derandomize=not EXPLORE, database=None, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])


def _dotted(schema: dict, prefix: str = "") -> list[str]:
    """Every key path of the schema (list items as 1 and 2)."""
    keys = []
    for key, spec in schema.items():
        path = f"{prefix}{key}"
        keys.append(path)
        if isinstance(spec, dict):
            keys += _dotted(spec, f"{path}.")
        elif isinstance(spec, list):
            keys += [f"{path}.{i}" for i in (1, 2)] + _dotted(spec[0], f"{path}.1.")
    return keys


KEYS = _dotted(SCHEMA) + ["control.move_suppression.z", "control.move_suppression.psi"]
NAMES = st.sampled_from(sorted({k.split(".")[-1] for k in KEYS})) | st.text(max_size=8)

# what tomllib can return, and a little beyond (integers past 64 bits, non-finite floats)
LEAVES = (st.booleans()
          | st.integers(min_value=-2**63, max_value=2**63 - 1)
          | st.integers(min_value=-10**400, max_value=10**400)
          | st.sampled_from([0, 1, 2, 3, 4, -1, 180, 2000, 2001, 0.05, 0.002, 1e-300, 1e308])
          | st.floats(allow_nan=True, allow_infinity=True)
          | st.text(max_size=12)
          | st.sampled_from(["", ".", "..", "../x", "/abs", "x/y", "ring", "explicit", "x", "z", "proxqp", "hard"])
          | st.dates() | st.datetimes() | st.times())
VALUES = st.recursive(LEAVES, lambda inner: st.lists(inner, max_size=5) | st.dictionaries(NAMES, inner, max_size=5),
                      max_leaves=20)


def _only_config_errors(build) -> None:
    try:
        result = build()
    except ConfigError as err:
        assert str(err) and "\n" not in str(err), repr(err)
    else:
        assert isinstance(result, Scenario)


@FUZZ
@given(st.dictionaries(NAMES, VALUES, max_size=8))
def test_random_trees_raise_only_config_errors(tree):
    _only_config_errors(lambda: scenario_from_tree(tree))


def _set(tree: dict, path: list[str], value) -> None:
    """tree[path] = value where the path exists (list items 1-based); else nothing."""
    node = tree
    for i, part in enumerate(path):
        if isinstance(node, list) and part.isdigit() and 1 <= int(part) <= len(node):
            key = int(part) - 1
        elif isinstance(node, dict):
            key = part
        else:
            return
        if i == len(path) - 1:
            node[key] = value
        elif isinstance(node, dict):
            node = node.setdefault(key, {})
        else:
            node = node[key]


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(KEYS), VALUES), min_size=1, max_size=4))
@example([("topology", {})])  # KeyError once
@example([("physics", {"\n": False})])  # an error of two lines once
@example([("duration", 10**30)])  # TypeError in numpy once
@example([("agents", [])])  # named topology.adjacency once
def test_the_thesis_tree_with_wrong_values_raises_only_config_errors(edits):
    tree = copy.deepcopy(CASE2_TREE)
    for key, value in edits:
        _set(tree, key.split("."), value)
    _only_config_errors(lambda: scenario_from_tree(tree))


@FUZZ
@given(st.lists(st.tuples(st.integers(0, len(CASE2_TEXT)), st.integers(0, 4), st.text(max_size=6)),
                min_size=1, max_size=6),
       st.binary(max_size=3))
@example([(0, 0, "x = 1" + "0" * 5000 + "\n")], b"")  # ValueError: too many digits once
@example([(0, 0, "")], b"\xff")  # UnicodeDecodeError once
def test_mutated_thesis_files_raise_only_config_errors(edits, raw):
    text = CASE2_TEXT
    for at, cut, insert in edits:
        text = text[:at] + insert + text[at + cut:]
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "s.toml"
        path.write_bytes(text.encode("utf-8", "surrogatepass") + raw)
        _only_config_errors(lambda: load_scenario(path))


OVERRIDE_VALUES = (st.sampled_from(["1", "-1", "0", "1e308", "nan", "inf", "[]", "[1, 2]", "[[0, 1], [1, 0]]",
                                    '""', '"../x"', "{x = 1}", "true", "1979-05-27", "[0,0,0,0]", "x", "2001",
                                    "1e-300", "0.003"])
                   | st.text(max_size=10))


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(KEYS) | st.text(max_size=8), OVERRIDE_VALUES), max_size=4))
@example([("control.sample_time", "1e308")])  # OverflowError once
@example([("physics.timestep", "1e-300")])  # ValueError: maximum dimension once
@example([("seed", "-1"), ("start_jitter", "0.01")])  # ValueError in numpy once
@example([("avoidance.case", "[]")])  # TypeError (an unhashable alias) once
def test_random_overrides_raise_only_config_errors(overrides):
    _only_config_errors(lambda: load_scenario(CASE2, [f"{k}={v}" for k, v in overrides]))


def test_the_fuzzed_inputs_reach_deep_checks():
    """The strategies above can produce what the deep checks reject (so the fuzz is not all shallow)."""
    for overrides, key in ((["control.consensus=foo"], "control.consensus"), (["agents=[]"], "agents"),
                           (["control.prediction_horizon=2001"], "control.prediction_horizon"),
                           (["physics.timestep=1e-300"], "physics.timestep"), (['name="../x"'], "name")):
        try:
            load_scenario(CASE2, overrides)
        except ConfigError as err:
            assert str(err).startswith(f"{key}:"), err
        else:
            raise AssertionError(overrides)
