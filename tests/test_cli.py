import json
import os
import subprocess
import sys

from mjdmc.cli import main


def test_demo_writes_complete_outputs(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--duration", "20"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["n_agents"] == 4
    assert metrics["final_altitude_error_m"] < 0.05  # climbed from the ground to 15 m
    assert metrics["quad_contacts"] == 0
    assert (out / "trajectory.npz").stat().st_size > 0
    assert "realtime_factor" in capsys.readouterr().out


def test_bad_duration_exits_2_with_one_line_and_no_output(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--duration", "-1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "mjdmc: error: duration: expected a positive number of seconds, got -1.0"
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_headless_import_is_quiet():
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    proc = subprocess.run([sys.executable, "-c", "import mjdmc.plant.scene, mjdmc.cli"],
                          env=env, capture_output=True, text=True, check=True)
    assert proc.stderr == "" and proc.stdout == ""
