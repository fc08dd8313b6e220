import os
import subprocess
import sys

from mjdmc.apps.cli import main


def test_bad_duration_exits_2_with_one_line_and_no_output(tmp_path, capsys):
    out = tmp_path / "run"
    scenario = os.path.join(os.path.dirname(__file__), "..", "scenarios", "thesis", "baseline.toml")
    assert main(["run", scenario, "--out", str(out), "--duration", "-1", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "mjdmc: error: duration: expected a positive number of seconds, got -1.0"
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_headless_import_is_quiet():
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    proc = subprocess.run([sys.executable, "-c", "import mjdmc.plant.scene, mjdmc.apps.cli, mjdmc.run"],
                          env=env, capture_output=True, text=True, check=True)
    assert proc.stderr == "" and proc.stdout == ""


def test_list_names_what_a_scenario_can_name_in_tables_with_descriptions_in_natural_order(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    groups = {block.splitlines()[0]: block.splitlines()[1:] for block in out.split("\n\n")}
    names = {title: [line.split()[0] for line in lines if line.startswith("  ") and not line.startswith("   ")]
             for title, lines in groups.items()}
    thesis, swarm, rules, controllers, plants = (next(v for k, v in names.items() if k.startswith(start))
                                                 for start in ("Scenarios in thesis/", "Scenarios in swarm/",
                                                               "Avoidance rules", "Controllers", "Plants"))
    assert thesis[0] == "NAME" and "thesis/case2" in thesis and "thesis/case4_baseline" in thesis
    assert swarm.index("swarm/box8") < swarm.index("swarm/box16") < swarm.index("swarm/box32")
    assert rules[1:4] == ["none", "bvc", "case1"] and "separating" in rules and "dmc" in controllers
    assert plants[1:4] == ["mujoco", "linear", "nonlinear"]  # then any a plug-in test of this process registered
    case2 = next(line for line in out.splitlines() if line.split()[:1] == ["thesis/case2"])
    assert case2.split()[1:4] == ["4", "200", "s"] and "Case 2 (Algorithm 2)" in case2
    assert "antipodal swap on a circle" in out and "no avoidance" in out


def test_version_is_the_packages(capsys):
    import tomllib
    from pathlib import Path

    pyproject = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"mjdmc {pyproject['project']['version']}"


def test_help_is_complete_and_shows_every_default_and_the_choices(capsys):
    import argparse

    from mjdmc.apps.cli import _parser

    assert main(["--help"]) == 0
    top = capsys.readouterr().out
    description = top.split("\n\n")[1]
    assert description.rstrip().endswith(".") and "exit status: 0 success" in top
    parser = _parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    assert all(name in top for name in commands)
    for name, sub in commands.items():
        text = " ".join(sub.format_help().split())
        for action in sub._actions:
            if not action.option_strings or action.default in (None, False, [], argparse.SUPPRESS):
                continue
            shown = " ".join(map(str, action.default)) if isinstance(action.default, list) else str(action.default)
            assert f"(default: {shown})" in text or "default" in (action.help or ""), (name, action.dest)
    backend = next(a for a in commands["campaign"]._actions if "--backend" in a.option_strings)
    assert backend.choices == ("local", "ray")


def test_a_simulation_error_exits_1_with_one_line_and_leaves_no_output(tmp_path, capsys, monkeypatch):
    """MuJoCo's instability (forced here in the third control period, while the run is recorded)
    stops the run: exit 1, one line on stderr, neither the output folder nor the recording left."""
    import gc

    from mjdmc.errors import SimulationError
    from mjdmc.sim.stepping import Simulation

    real = Simulation.advance
    periods = []

    def unstable(self):
        periods.append(self.time)
        if len(periods) == 3:
            raise SimulationError(f"physics unstable in the control period from t = {self.time:.3f} s (forced)")
        real(self)

    monkeypatch.setattr(Simulation, "advance", unstable)
    scenario = os.path.join(os.path.dirname(__file__), "..", "scenarios", "thesis", "case2.toml")
    out, rrd = tmp_path / "run", tmp_path / "rec" / "run.rrd"
    code = main(["run", scenario, "--out", str(out), "--rerun", str(rrd), "--duration", "1", "--quiet"])
    gc.collect()  # a recording stream left open would write its file now
    captured = capsys.readouterr()
    assert code == 1
    assert captured.err == "mjdmc: failed: physics unstable in the control period from t = 0.100 s (forced)\n"
    assert captured.out == ""
    assert list(tmp_path.rglob("*")) == [], list(tmp_path.rglob("*"))


def test_the_summary_names_the_closest_pair_by_its_label():
    from mjdmc.apps.cli import summary_table

    table = summary_table({"min_pair_distance_m": 1.2, "min_pair": [2, 3], "quad_contacts": 0})
    assert table.splitlines()[1].split() == ["min_pair", "Q2-3"]
