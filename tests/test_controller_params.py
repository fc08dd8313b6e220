"""A registered controller's own parameters: the scenario's `controller_params` table, its registered defaults
merged in, validated at load time in one line naming `controller_params.<key>`, handed to the factory through
the scenario (`register_controller(name, factory, validate=, defaults=)`)."""

import sys
from pathlib import Path

import numpy as np
import pytest
from test_cli_safety import fails_cleanly, no_simulation, user  # noqa: F401  (fixtures)

from mjdmc import ConfigError, register_controller
from mjdmc.apps.cli import main
from mjdmc.run import load_scenario

ROOT = Path(__file__).resolve().parents[1]
CASE2 = str(ROOT / "scenarios" / "thesis" / "case2.toml")
#: what the probe's factory was given, one entry per controller built
BUILT: list[dict] = []


class Still:
    """Every agent's axis inputs zero."""

    def compute(self, time, states):
        return np.zeros((len(states.position), 4))


def check_probe(params: dict, n_agents: int) -> None:
    if isinstance(params["gain"], bool) or not isinstance(params["gain"], (int, float)) or not params["gain"] > 0:
        raise ConfigError(f"controller_params.gain: expected a positive number, got {params['gain']!r}")
    if params["mode"] not in ("a", "b"):
        raise ConfigError(f"controller_params.mode: expected one of ['a', 'b'], got {params['mode']!r}")


@register_controller("probe_params", validate=check_probe, defaults={"gain": 1.0, "mode": "a"}, replace=True)
def probe_params(scenario, scene):
    BUILT.append(scenario.controller_params)
    return Still()


def test_the_defaults_are_merged_under_what_the_scenario_gives():
    assert load_scenario(CASE2, ["controller=probe_params"]).controller_params == {"gain": 1.0, "mode": "a"}
    given = load_scenario(CASE2, ["controller=probe_params", "controller_params.gain=2.5"])
    assert given.controller_params == {"gain": 2.5, "mode": "a"}
    table = load_scenario(CASE2, ["controller=probe_params", "controller_params={gain = 3, mode = \"b\"}"])
    assert table.controller_params == {"gain": 3, "mode": "b"}
    assert load_scenario(CASE2).controller_params == {}  # the DMC team takes none


def test_good_values_reach_the_controller_through_mjdmc_run(tmp_path, capsys):
    BUILT.clear()
    assert main(["run", CASE2, "--duration", "0.05", "--out", str(tmp_path / "o"), "--quiet", "--set",
                 "controller=probe_params", "--set", "controller_params.gain=4.0", "--set",
                 'controller_params.mode="b"']) == 0
    assert BUILT == [{"gain": 4.0, "mode": "b"}]
    assert '"controller_params": {\n    "gain": 4.0,\n    "mode": "b"\n  }' in (tmp_path / "o" / "scenario.json").read_text()


@pytest.mark.parametrize("overrides, message", [
    (["controller_params.gain=-1"], "controller_params.gain: expected a positive number, got -1"),
    (['controller_params.mode="c"'], "controller_params.mode: expected one of ['a', 'b'], got 'c'"),
    (["controller_params.bogus=1"], "controller_params.bogus: unknown key (controller = 'probe_params' takes "
                                    "['gain', 'mode'])"),
    (["controller_params.gain=nan"], "controller_params.gain: expected a finite number, got nan"),
    (["controller_params=3"], "controller_params: expected a table, got 3"),
])
def test_bad_values_are_one_line_naming_the_key_and_exit_2(user, no_simulation, capsys, overrides, message):
    args = [a for o in ["controller=probe_params", *overrides] for a in ("--set", o)]
    fails_cleanly([CASE2, "--quiet", *args], user, capsys, f"mjdmc: error: {message}\n")


def test_a_controller_registered_without_parameters_takes_none(user, no_simulation, capsys):
    fails_cleanly([CASE2, "--quiet", "--set", "controller_params.gain=1"], user, capsys,
                  "mjdmc: error: controller_params.gain: unknown key (controller = 'dmc' has no parameters)\n")


def test_a_validator_without_defaults_decides_the_keys_itself():
    def only_rate(params, n_agents):
        if set(params) - {"rate"}:
            raise ConfigError(f"controller_params.{sorted(set(params) - {'rate'})[0]}: unknown key (expected rate)")

    register_controller("probe_free", lambda scenario, scene: Still(), validate=only_rate, replace=True)
    assert load_scenario(CASE2, ["controller=probe_free", "controller_params.rate=2"]).controller_params == {"rate": 2}
    with pytest.raises(ConfigError, match=r"^controller_params.x: unknown key \(expected rate\)$"):
        load_scenario(CASE2, ["controller=probe_free", "controller_params.x=2"])


def test_the_examples_gains_are_its_validated_parameters(user, no_simulation, capsys):
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import custom_controller
    finally:
        sys.path.remove(str(ROOT / "examples"))
    scenario = load_scenario("thesis/baseline", ["controller=pd_slots", "controller_params.position_gain=0.5"])
    assert scenario.controller_params == {**custom_controller.GAINS, "position_gain": 0.5}
    from mjdmc.plant.scene import SceneConfig, build_scene

    built = custom_controller.pd_slots(scenario, build_scene(SceneConfig(starts=scenario.starts)))
    assert built.gains["position_gain"] == 0.5
    fails_cleanly(["thesis/baseline", "--quiet", "--set", "controller=pd_slots", "--set",
                   "controller_params.tilt_max=2.0"], user, capsys,
                  "mjdmc: error: controller_params.tilt_max: expected radians in (0, pi/2), got 2.0\n")


def test_the_parameters_of_a_built_in_controller_not_imported_yet(monkeypatch):
    """`controller_params` for a built-in whose module is not imported yet (as in a fresh process): the
    built-ins take no parameters, so none, and a given one is an unknown key."""
    from mjdmc.control import protocol
    from mjdmc.registry import Registry

    fresh = Registry("controller", "controller", built_in=protocol.BUILT_IN_CONTROLLERS)
    monkeypatch.setattr(protocol, "_CONTROLLERS", fresh)
    assert fresh.pending("dmc")
    assert protocol.controller_params("dmc", {}, 4) == {}
    with pytest.raises(ConfigError, match=r"^controller_params\.gain: unknown key \(controller = 'dmc' has no"):
        protocol.controller_params("dmc", {"gain": 1.0}, 4)
    assert fresh.pending("dmc")  # nothing was imported


def test_the_dmc_teams_default_lead_is_the_formations():
    import inspect

    from mjdmc.control.multiagent.formation import FormationConfig
    from mjdmc.control.multiagent.team import DmcTeam

    assert inspect.signature(DmcTeam).parameters["lead"].default == FormationConfig().lead


def test_a_registered_controllers_defaults_fill_the_parameters_the_scenario_leaves_out():
    from mjdmc.control.protocol import controller_params

    register_controller("probe_defaults", lambda scenario, scene: Still(), defaults={"gain": 2.0, "mode": "b"},
                        replace=True)
    assert controller_params("probe_defaults", {"mode": "c"}, 3) == {"gain": 2.0, "mode": "c"}
