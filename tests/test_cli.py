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


def test_list_names_what_a_scenario_can_name(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "thesis/case2 " in out and "thesis/case4_baseline" in out
    assert "case2" in out.split("avoidance.method:")[1].splitlines()[0]
    assert "dmc" in out.split("controller:")[1].splitlines()[0]
    assert "nonlinear" in out.split("plant:")[1]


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
