"""The settings an avoidance rule implies (`register_avoidance_rule(..., defaults=)`), applied by the scenario
loader where the user wrote none, and recorded in scenario.json and metrics.json."""

import json

import pytest

from mjdmc.apps.cli import main
from mjdmc.control.avoidance import register_avoidance_rule
from mjdmc.control.avoidance.rules import OutputRows
from mjdmc.control.avoidance.separating import IMPLIED as SET
from mjdmc.errors import ConfigError
from mjdmc.scenario import load_scenario

#: what the method sets in a scenario that writes none of it: its defaults and what it requires
IMPLIED = {**SET, "control.initial_input": "hold", "avoidance.bound": "prediction"}

METHOD_ONLY = """name = "two"
duration = 1.0
[formation]
shape = "goals"
goals = [[0.0, 0.0, 3.0], [4.0, 0.0, 3.0]]
[topology]
adjacency = [[0, 1], [1, 0]]
[avoidance]
method = "separating"
[[agents]]
start = [0.0, 0.0, 0.0, 0.0]
[[agents]]
start = [4.0, 0.0, 0.0, 0.0]
"""


class Quiet:
    """A rule that poses no rows: what the tests below register under names of their own."""

    wants_predictions = False

    def __init__(self, config, context):
        pass

    def rows(self, knowledge):
        return OutputRows.none()


@pytest.fixture(autouse=True)
def _rules_registered_here_are_removed_after_each_test():
    """The rules this module registers leave the (process-global) registry with their test, so that a later
    test in the same process lists only its own."""
    from mjdmc.control.avoidance.rules import _RULES
    entries, built_in = dict(_RULES._entries), dict(_RULES._built_in)
    yield
    _RULES._entries.clear(), _RULES._entries.update(entries)
    _RULES._built_in.clear(), _RULES._built_in.update(built_in)


def _file(tmp_path, text=METHOD_ONLY):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_the_method_alone_flies_with_the_settings_it_implies(tmp_path):
    s = load_scenario(_file(tmp_path))
    assert s.mixer == "attitude" and s.control.tilt_limit == 0.3 and s.avoidance.neighbours == "range"
    assert s.method_defaults == IMPLIED  # each key the method set, and nothing else (still air: no drift term)
    assert "drift_steps" not in s.avoidance.params


def test_what_the_user_writes_wins_in_the_file_and_by_set(tmp_path):
    text = METHOD_ONLY.replace('method = "separating"', 'method = "separating"\nneighbours = "graph"')
    s = load_scenario(_file(tmp_path, text), ["physics.mixer=clip"])
    assert s.mixer == "clip" and s.avoidance.neighbours == "graph" and s.control.tilt_limit == 0.3
    assert s.method_defaults == {"control.tilt_limit": 0.3, "control.initial_input": "hold",
                                 "avoidance.bound": "prediction"}


@pytest.mark.parametrize("disturbance", [
    ["sensing.position_noise=0.05"],
    ["physics.wind=[3.0, 0.0, 0.0]"],
    ["physics.gust=1.0"],
    ["communication.delay=0.1", "communication.loss=0.2"],
])
def test_a_disturbed_scenario_gets_the_same_settings_as_still_air(tmp_path, disturbance):
    """The drift term stays off under disturbances (docs/avoidance.md: it measured worse there); a user
    who writes it gets it."""
    s = load_scenario(_file(tmp_path), disturbance)
    assert s.method_defaults == IMPLIED and "drift_steps" not in s.avoidance.params
    explicit = load_scenario(_file(tmp_path), [*disturbance, "avoidance.params.drift_steps=10"])
    assert explicit.avoidance.params["drift_steps"] == 10 and explicit.method_defaults == IMPLIED


def test_a_formation_by_consensus_also_gets_the_information_state_reading(tmp_path):
    ring = METHOD_ONLY.replace('shape = "goals"\ngoals = [[0.0, 0.0, 3.0], [4.0, 0.0, 3.0]]', 'shape = "ring"')
    s = load_scenario(_file(tmp_path, ring))
    assert s.control.consensus == "information_state" and s.method_defaults["control.consensus"] == "information_state"
    assert load_scenario(_file(tmp_path, ring), ["control.consensus=normalised"]).control.consensus == "normalised"
    # the thesis' files write their reading (4.3) themselves: flown with the method, they keep it
    flown = load_scenario("thesis/case2", ["avoidance.method=separating", "control.initial_input=hold",
                                           "avoidance.bound=prediction"])
    assert flown.control.consensus == "euler_step"


def test_a_thesis_file_that_starts_the_mpc_from_zero_is_refused_by_the_method_in_one_line():
    """The thesis' files write u_mpc(0) = 0 (control.initial_input = "zero"), under which the plans miss the
    state feedback's pull at the start; the rule requires "hold", and says how to get it."""
    with pytest.raises(ConfigError) as error:
        load_scenario("thesis/case2", ["avoidance.method=separating"])
    message = str(error.value)
    assert message.startswith('control.initial_input: avoidance.method = "separating" needs "hold"')
    assert message.endswith('got "zero" (set control.initial_input = "hold")') and "\n" not in message
    with pytest.raises(ConfigError, match=r'^avoidance.bound: avoidance.method = "separating" needs "prediction" '
                                          r'.* got "moves" \(set avoidance.bound = "prediction"\)$'):
        load_scenario("thesis/case2", ["avoidance.method=separating", "control.initial_input=hold"])
    flown = load_scenario("thesis/case2", ["avoidance.method=separating", "control.initial_input=hold",
                                           "avoidance.bound=prediction"])
    assert flown.control.initial_input == "hold" and flown.avoidance.bound == "prediction"
    assert flown.method_defaults == {k: v for k, v in IMPLIED.items() if k != "control.consensus"
                                     and k not in ("control.initial_input", "avoidance.bound")}
    original = load_scenario("thesis/case2")  # the thesis' own method keeps its readings
    assert original.control.initial_input == "zero" and original.avoidance.bound == "moves"


def test_the_refusal_exits_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "thesis/case2", "--set", "avoidance.method=separating", "--out", str(out)]) == 2
    assert not out.exists()
    assert "control.initial_input:" in capsys.readouterr().err


def test_a_users_rule_declares_what_it_requires(tmp_path):
    register_avoidance_rule("quiet_requires", Quiet, replace=True,
                            requires={"control.tilt_limit": (0.2, "it is tested there")})
    s = load_scenario(_file(tmp_path), ["avoidance.method=quiet_requires"])
    assert s.control.tilt_limit == 0.2 and s.method_defaults == {"control.tilt_limit": 0.2}
    assert load_scenario(_file(tmp_path), ["avoidance.method=quiet_requires", "control.tilt_limit=0.2"]) \
        .method_defaults == {}
    with pytest.raises(ConfigError, match=r"^control.tilt_limit: avoidance.method = \"quiet_requires\" needs 0.2 "
                                          r"\(it is tested there\), got 0.3 \(set control.tilt_limit = 0.2\)$"):
        load_scenario(_file(tmp_path), ["avoidance.method=quiet_requires", "control.tilt_limit=0.3"])


@pytest.mark.parametrize("name", ["thesis/case1", "thesis/case2", "thesis/case3", "thesis/case4", "thesis/baseline"])
def test_the_thesis_cases_imply_nothing(name):
    s = load_scenario(name)
    assert s.method_defaults == {} and s.mixer == "clip" and s.control.tilt_limit is None
    assert s.control.consensus == "euler_step" and s.avoidance.neighbours == "graph"


def test_a_users_rule_declares_its_defaults_as_a_table_or_a_function(tmp_path):
    register_avoidance_rule("quiet_table", Quiet, defaults={"control.tilt_limit": 0.2}, replace=True)
    register_avoidance_rule("quiet_function", Quiet, replace=True,
                            defaults=lambda tree: {"physics.mixer": "attitude" if "sensing" in tree else "clip"})
    table = load_scenario(_file(tmp_path), ["avoidance.method=quiet_table"])
    assert table.control.tilt_limit == 0.2 and table.method_defaults == {"control.tilt_limit": 0.2}
    assert load_scenario(_file(tmp_path), ["avoidance.method=quiet_function"]).mixer == "clip"
    sensed = load_scenario(_file(tmp_path), ["avoidance.method=quiet_function", "sensing.position_noise=0.01"])
    assert sensed.mixer == "attitude"


def test_a_value_the_user_wrote_wins_over_a_rules_default_even_when_it_is_false_or_zero(tmp_path):
    """A rule that implies the downwash on and gusts of 1 m/s: the user's `false` and `0.0` stand."""
    register_avoidance_rule("quiet_airy", Quiet, defaults={"physics.downwash": True, "physics.gust": 1.0},
                            replace=True)
    implied = load_scenario(_file(tmp_path), ["avoidance.method=quiet_airy"])
    assert implied.method_defaults == {"physics.downwash": True, "physics.gust": 1.0}
    written = load_scenario(_file(tmp_path), ["avoidance.method=quiet_airy", "physics.downwash=false",
                                              "physics.gust=0.0"])
    assert written.method_defaults == {} and written.aero.downwash is False and written.aero.gust == 0.0


def test_a_rules_bad_default_is_a_one_line_error_naming_the_key(tmp_path):
    register_avoidance_rule("bad_default", Quiet, defaults={"control.tilt_limit": "steep"}, replace=True)
    with pytest.raises(Exception, match="control.tilt_limit: expected a number, got 'steep'"):
        load_scenario(_file(tmp_path), ["avoidance.method=bad_default"])


def test_scenario_json_and_metrics_json_record_the_settings_in_effect(tmp_path):
    out = tmp_path / "run"
    assert main(["run", str(_file(tmp_path)), "--out", str(out), "--quiet", "--set", "control.tilt_limit=0.25"]) == 0
    resolved = json.loads((out / "scenario.json").read_text())
    metrics = json.loads((out / "metrics.json").read_text())
    expected = {"physics.mixer": "attitude", "avoidance.neighbours": "range", "control.initial_input": "hold",
                "avoidance.bound": "prediction"}
    assert resolved["method_defaults"] == expected and metrics["method_defaults"] == expected
    assert resolved["mixer"] == "attitude" and resolved["avoidance"]["neighbours"] == "range"
    assert resolved["control"]["tilt_limit"] == 0.25  # the user's, not the method's
