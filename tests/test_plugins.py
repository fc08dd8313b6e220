"""Plug-ins from the command line (`--plugin`, the entry points of `mjdmc.plugins`) and the plant registry
(`mjdmc.sim.plant.register_plant`, capabilities instead of names): docs/extending.md."""

import json
import os
import subprocess
import sys
import textwrap
import uuid
from pathlib import Path

import numpy as np
import pytest

import mjdmc.run
from mjdmc import ConfigError, PlantCapabilities, register_plant
from mjdmc.apps import plugins
from mjdmc.apps.campaign_resume import PLAN
from mjdmc.apps.cli import main
from mjdmc.run import load_scenario

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
PLANT_PLUGIN = Path(__file__).resolve().parent / "plugin_plant.py"
CASE2 = "thesis/case2"


def _unique(prefix: str) -> str:
    return f"{prefix}_{uuid.uuid4().hex[:8]}"


def rule_plugin(folder: Path, name: str | None = None) -> tuple[Path, str]:
    """A plug-in file registering Case 2's rule under a name no other test uses: (its path, the name)."""
    name = name or _unique("rule")
    path = folder / f"{name}_plugin.py"
    path.write_text(textwrap.dedent(f'''\
        """Case 2's rule under another name."""
        from mjdmc import register_avoidance_rule
        from mjdmc.control.avoidance import avoidance_rule

        register_avoidance_rule({name!r}, avoidance_rule("case2").factory)
        '''))
    return path, name


def _metrics(folder: Path) -> dict:
    return json.loads((folder / "metrics.json").read_text())


def _positions(folder: Path) -> np.ndarray:
    with np.load(folder / "timeseries.npz") as series:
        return series["position"]


# -- --plugin on mjdmc run ---------------------------------------------------------------------------------------

def test_the_example_rule_flies_as_a_plugin_file_and_its_import_flies_nothing(tmp_path):
    """The command of docs/extending.md, in a fresh process: the plug-in registers `midplane` and its
    `__main__` part (a 30 s flight with its own print) does not run."""
    proc = subprocess.run([sys.executable, "-m", "mjdmc.apps.cli", "run", CASE2, "--plugin",
                           "examples/custom_avoidance.py", "--set", "avoidance.method=midplane", "--duration", "2",
                           "--out", str(tmp_path / "o")], cwd=ROOT, capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, MUJOCO_GL="disable"))
    assert proc.returncode == 0, proc.stderr
    assert "with the midplane rule" not in proc.stdout and "duration_s                2" in proc.stdout
    scenario = json.loads((tmp_path / "o" / "scenario.json").read_text())
    assert scenario["avoidance"]["method"] == "midplane"


def test_a_plugin_file_and_a_plugin_module_register_rules_that_run_flies(tmp_path, monkeypatch):
    path, by_file = rule_plugin(tmp_path)
    assert main(["run", CASE2, "--plugin", str(path), "--set", f"avoidance.method={by_file}", "--duration", "0.5",
                 "--out", str(tmp_path / "file"), "--quiet"]) == 0
    package = _unique("pkg")
    (tmp_path / package).mkdir()
    (tmp_path / package / "__init__.py").write_text("")
    _, by_module = rule_plugin(tmp_path / package)
    (tmp_path / package / "rules.py").write_text(f"from . import {by_module}_plugin  # noqa: F401\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert main(["run", CASE2, "--plugin", f"{package}.rules", "--set", f"avoidance.method={by_module}",
                 "--duration", "0.5", "--out", str(tmp_path / "module"), "--quiet"]) == 0
    # the same rows as Case 2's own rule
    assert main(["run", CASE2, "--set", "avoidance.method=case2", "--duration", "0.5", "--out",
                 str(tmp_path / "case2"), "--quiet"]) == 0
    assert np.array_equal(_positions(tmp_path / "file"), _positions(tmp_path / "case2"))
    assert np.array_equal(_positions(tmp_path / "module"), _positions(tmp_path / "case2"))
    # a plug-in given twice, or again in the same process, is imported once (its registration would refuse)
    assert main(["run", CASE2, "--plugin", str(path), "--plugin", str(path), "--set", f"avoidance.method={by_file}",
                 "--duration", "0.05", "--out", str(tmp_path / "again"), "--quiet"]) == 0


def test_the_example_controller_flies_as_a_plugin(tmp_path):
    out = tmp_path / "o"
    assert main(["run", "thesis/baseline", "--plugin", str(EXAMPLES / "custom_controller.py"), "--set",
                 "controller=pd_slots", "--duration", "0.5", "--out", str(out), "--quiet"]) == 0
    assert _metrics(out)["controller"] == "pd_slots"


def _missing_module() -> str:
    return _unique("no_such_module")


@pytest.mark.parametrize("value, expected", [
    ("missing.py", "expected an existing .py file or an importable module name, got no such file ("),
    ("./", "expected an existing .py file or an importable module name, got a folder ("),
    ("MISSING_MODULE", "expected an importable module name or a .py file, got a module Python cannot find "
                       "(No module named "),
    ("two words", "expected a .py file or an importable module name (e.g. my_pkg.rules), got 'two words'"),
    ("raising.py", "the plug-in raised ValueError: boom, on import"),
    ("exiting.py", "the plug-in raised SystemExit: 3"),
])
@pytest.mark.parametrize("command", [["run", CASE2], ["campaign", CASE2, "--seeds", "1-2"], ["list"],
                                     ["reproduce", "--only", "case2"]], ids=["run", "campaign", "list", "reproduce"])
def test_a_bad_plugin_is_one_line_naming_the_option_and_writes_nothing(tmp_path, monkeypatch, capsys, value, expected,
                                                                        command):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "raising.py").write_text("raise ValueError('boom, on import')\n")
    (tmp_path / "exiting.py").write_text("import sys\nsys.exit(3)\n")
    value = value.replace("MISSING_MODULE", _missing_module())
    out = [] if command == ["list"] else ["--out", "o"]
    assert main([*command, "--plugin", value, *out]) == 2
    captured = capsys.readouterr()
    assert len(captured.err.splitlines()) == 1 and captured.out == ""
    assert captured.err.startswith(f"mjdmc: error: --plugin {value}: {expected}"), captured.err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exiting.py", "raising.py"]
    assert "raising" not in sys.modules and "exiting" not in sys.modules  # a failed import leaves no module


# -- campaigns: the workers import the plug-ins, the plan records them ------------------------------------------

def test_a_campaign_on_two_spawned_workers_flies_a_plugin_rule(tmp_path):
    """Spawned workers (not forked: they inherit nothing of the parent's registrations) import the plug-in
    before they fly; summary.json and the plan record it."""
    path, name = rule_plugin(tmp_path)
    out = tmp_path / "c"
    code = ("import multiprocessing, sys\nmultiprocessing.set_start_method('spawn')\n"
            "from mjdmc.apps.cli import main\n"
            f"sys.exit(main(['campaign', {CASE2!r}, '--seeds', '1-2', '--jobs', '2', '--force-jobs', '--duration', "
            f"'0.5', '--plugin', {str(path)!r}, '--set', 'avoidance.method={name}', '--out', {str(out)!r}, "
            "'--quiet']))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600,
                          env=dict(os.environ, MUJOCO_GL="disable"))
    assert proc.returncode == 0, proc.stderr
    rows = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert [(r["seed"], r["status"], r["error"]) for r in rows] == [(1, "ok", None), (2, "ok", None)]
    assert json.loads((out / "summary.json").read_text())["plugins"] == [str(path.resolve())]
    assert (out / PLAN).read_text().splitlines()[1:] == [f"plugin {path.resolve()}"]


def test_a_campaign_resumes_with_its_plugins_only(tmp_path, monkeypatch, capsys):
    path, name = rule_plugin(tmp_path)
    other, _ = rule_plugin(tmp_path)
    real = mjdmc.run.simulate

    def killed(scenario, *args, **kwargs):  # the forked worker dies on its third run
        if scenario.seed == 3:
            os._exit(9)
        return real(scenario, *args, **kwargs)

    monkeypatch.setattr(mjdmc.run, "simulate", killed)
    out = tmp_path / "c"
    args = ["campaign", CASE2, "--seeds", "1-3", "--duration", "0.5", "--jobs", "1", "--set",
            f"avoidance.method={name}", "--out", str(out), "--quiet"]
    assert main([*args, "--plugin", str(path)]) == 1
    capsys.readouterr()
    monkeypatch.setattr(mjdmc.run, "simulate", real)
    assert main([*args, "--resume"]) == 2
    assert capsys.readouterr().err == (f"mjdmc: error: --resume {out}: the campaign was flown with --plugin "
                                       f"{path.resolve()}; expected the same plug-ins, got no --plugin\n")
    assert main([*args, "--plugin", str(other), "--resume"]) == 2
    assert f"expected the same plug-ins, got --plugin {other.resolve()}\n" in capsys.readouterr().err
    relative = os.path.relpath(path)  # the same file, named otherwise
    assert main([*args, "--plugin", relative, "--resume"]) == 0
    rows = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert [(r["seed"], r["status"]) for r in rows] == [(1, "ok"), (2, "ok"), (3, "ok")]
    assert json.loads((out / "summary.json").read_text())["interrupted"] is False


@pytest.mark.ray
def test_ray_tasks_import_the_plugins(tmp_path):
    """Needs the ray package (the `test` extra); a local Ray instance's workers are processes of their own."""
    pytest.importorskip("ray", reason="the Ray test needs the ray package: pip install -e '.[test]'")
    from mjdmc.apps.campaign import run_campaign
    from mjdmc.apps.campaign_backends import Backend

    path, name = rule_plugin(tmp_path)
    out = tmp_path / "ray"
    outcome = run_campaign(CASE2, "1-2", out, duration=0.5, overrides=[f"avoidance.method={name}"],
                           backend=Backend("ray", jobs=1), quiet=True, plugins=[str(path)])
    assert outcome.stopped is None
    assert [(r["status"], r["error"]) for r in outcome.records] == [("ok", None), ("ok", None)]


# -- entry points ------------------------------------------------------------------------------------------------

def _distribution(folder: Path, module: str, body: str) -> str:
    """An installed distribution in `folder` (a dist-info with one entry point of group mjdmc.plugins) and its
    module; the entry point's name."""
    point = _unique("point")
    info = folder / f"{point}-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {point}\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[mjdmc.plugins]\n{point} = {module}\n")
    (folder / f"{module}.py").write_text(body)
    return point


def test_entry_points_are_loaded_by_the_commands_that_fly_or_list(tmp_path, monkeypatch, capsys):
    name = _unique("rule")
    module = _unique("ep_rules")
    _distribution(tmp_path, module, f"from mjdmc import register_avoidance_rule\n"
                                    f"from mjdmc.control.avoidance import avoidance_rule\n"
                                    f"register_avoidance_rule({name!r}, avoidance_rule('case2').factory)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(plugins, "_entry_points_loaded", None)
    assert main(["list"]) == 0
    assert name in capsys.readouterr().out
    assert main(["run", CASE2, "--set", f"avoidance.method={name}", "--duration", "0.05", "--out",
                 str(tmp_path / "o"), "--quiet"]) == 0


def test_a_failing_entry_point_is_one_line_naming_it(tmp_path, monkeypatch, capsys):
    module = _unique("ep_broken")
    point = _distribution(tmp_path, module, "raise RuntimeError('no licence')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(plugins, "_entry_points_loaded", None)
    assert main(["run", CASE2, "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err == (f"mjdmc: error: entry point {point} = {module} (group mjdmc.plugins): the "
                                       f"plug-in raised RuntimeError: no licence\n")
    assert not (tmp_path / "o").exists()


# -- the plant registry ------------------------------------------------------------------------------------------

def test_a_plugin_plant_flies_what_its_model_flies(tmp_path, capsys):
    """tests/plugin_plant.py registers the linear model as "linear_copy": the same flight, named by its name."""
    for plant in ("linear_copy", "linear"):
        assert main(["run", CASE2, "--plugin", str(PLANT_PLUGIN), "--set", f"plant={plant}", "--duration", "1",
                     "--set", "sensing.position_noise=0.01", "--out", str(tmp_path / plant), "--quiet"]) == 0
    assert _metrics(tmp_path / "linear_copy")["plant"] == "linear_copy"
    assert np.array_equal(_positions(tmp_path / "linear_copy"), _positions(tmp_path / "linear"))
    assert main(["list", "--plugin", str(PLANT_PLUGIN)]) == 0
    listed = capsys.readouterr().out.split("Plants (")[1]
    names = [line.split()[0] for line in listed.splitlines()[2:] if not line.startswith("    ")]
    assert names[:3] == ["mujoco", "linear", "nonlinear"] and "linear_copy" in names  # the built-ins first
    assert "The thesis' linear model again, registered by a plug-in. [sensors: state, angles unwrapped]" in \
        " ".join(listed.split())


def test_what_a_plant_can_fly_is_asked_of_its_capabilities_not_its_name(tmp_path, capsys):
    """A MuJoCo plant without air, registered under another name: rotors, so a motor_out fault; no air."""
    from mjdmc.envs.actions import check_action
    from mjdmc.sim.plant import plant_factory

    name = _unique("still_air")
    register_plant(name, plant_factory("mujoco"), capabilities=PlantCapabilities(
        rotors=True, ground=True, contacts=True, sensors="mujoco", wrapped_angles=True))
    fault = 'faults=[{agent = 1, time = 1.0, kind = "motor_out"}]'
    assert load_scenario(CASE2, [f"plant={name}", fault]).plant == name
    with pytest.raises(ConfigError, match=f"physics.wind: needs plant = \"mujoco\" or another plant with air, got "
                                          f"plant = '{name}', which has none"):
        load_scenario(CASE2, [f"plant={name}", "physics.wind=[1.0, 0.0, 0.0]"])
    assert check_action("rotor", name) == "rotor"
    register_plant("linear_copy", plant_factory("linear"), capabilities=PlantCapabilities(), replace=True)
    with pytest.raises(ConfigError, match="faults.1.kind: \"motor_out\" needs plant = \"mujoco\" or another plant "
                                          "with rotors, got plant = 'linear_copy', which has none"):
        load_scenario(CASE2, ["plant=linear_copy", fault])
    with pytest.raises(ConfigError, match="action: 'rotor' drives the plant's rotors, and plant = 'linear_copy' has"):
        check_action("rotor", "linear_copy")
    # the reproduction counts only the thesis' models beside MuJoCo
    assert main(["reproduce", "--only", "case2", "--plants", "linear_copy", "--out", str(tmp_path / "r")]) == 2
    assert capsys.readouterr().err.startswith("mjdmc: error: --plants: expected some of mujoco, linear, nonlinear, "
                                              "got 'linear_copy'")


def test_the_environments_observation_bounds_follow_the_plants_capabilities():
    pytest.importorskip("pettingzoo")
    from mjdmc.envs import parallel_env
    from mjdmc.sim.plant import plant_factory

    name = _unique("wrapped_linear")
    register_plant(name, plant_factory("linear"), capabilities=PlantCapabilities(wrapped_angles=True))
    bounds = {}
    for plant in ("linear", name):
        env = parallel_env(load_scenario(CASE2, ["duration=1", f"plant={plant}"]))
        bounds[plant] = env.observation_space(env.possible_agents[0]).high[6:9]  # roll, pitch, yaw
    assert np.all(np.isinf(bounds["linear"])) and np.allclose(bounds[name], [np.pi, np.pi / 2, np.pi])


def test_an_unknown_plant_names_the_registered_ones(capsys):
    name = _unique("listed")
    register_plant(name, lambda *a: None, capabilities=PlantCapabilities())
    with pytest.raises(ConfigError) as err:
        load_scenario(CASE2, ["plant=rigid"])
    message = str(err.value)
    assert message.startswith("plant: expected one of the registered plants [") and message.endswith("], got 'rigid'")
    assert all(f"'{plant}'" in message for plant in ("mujoco", "linear", "nonlinear", name))


def test_plant_registrations_are_checked():
    with pytest.raises(ConfigError, match="plant 'mujoco' is registered already"):
        register_plant("mujoco", lambda *a: None, capabilities=PlantCapabilities())
    with pytest.raises(ConfigError, match="capabilities: expected a PlantCapabilities"):
        register_plant(_unique("p"), lambda *a: None, capabilities={"rotors": True})
    with pytest.raises(ConfigError, match="PlantCapabilities.sensors: expected one of"):
        PlantCapabilities(sensors="lidar")
    with pytest.raises(ConfigError, match="PlantCapabilities.rotors: expected True or False"):
        PlantCapabilities(rotors=1)
