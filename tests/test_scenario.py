"""Scenario files: the schema, overrides and the one-line errors of `mjdmc run`."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mjdmc.apps.cli import main
from mjdmc.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
THESIS = ROOT / "scenarios" / "thesis"
NAMES = ["baseline", "case1", "case2", "case2_lambda_z_1.1", "case2_alpha_0", "case2_alpha_0.9", "case2_5agents_a",
         "case2_5agents_b", "case2_close", "case2_far", "case2_strongly_connected", "case2_spanning_tree",
         "case2_3d_formation", "case3", "case4_baseline", "case4"]


def test_every_thesis_scenario_is_there_and_valid():
    assert {p.stem for p in THESIS.glob("*.toml")} >= set(NAMES)
    for name in NAMES:
        scenario = load_scenario(THESIS / f"{name}.toml")
        assert scenario.name == name
        assert scenario.control.prediction_horizon == 180 and scenario.control.control_horizon == 2


def test_thesis_parameters_are_read_as_printed():
    s = load_scenario(THESIS / "case2.toml")
    assert s.avoidance.method == "case2" and s.avoidance.distance == 7.0 and s.avoidance.directions == ("x", "z", "y", "z")
    assert s.starts[1] == (-3.0, -7.0, 0.0, 0.1)
    assert s.control.move_suppression == {"x": 1.001, "y": 1.001, "z": 1.001, "psi": 1.001}
    lam = load_scenario(THESIS / "case2_lambda_z_1.1.toml").control.move_suppression
    assert lam["z"] == 1.1 and lam["x"] == 1.001
    c4 = load_scenario(THESIS / "case4.toml")
    assert len(c4.starts) == 3 and [o.radius for o in c4.obstacles] == [2.0, 3.0]


def test_overrides_reach_nested_keys_and_list_items():
    s = load_scenario(THESIS / "case2.toml", ["control.move_suppression.z=1.1", "avoidance.directions.1=y",
                                              "agents.2.start=[-3.0, -6.0, 0.0, 0.0]", "duration=5",
                                              "control.solver=proxqp"])
    assert s.control.move_suppression["z"] == 1.1 and s.control.move_suppression["x"] == 1.001
    assert s.avoidance.directions == ("y", "z", "y", "z")
    assert s.starts[1] == (-3.0, -6.0, 0.0, 0.0)
    assert s.duration == 5.0


def _write(tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


BASE = (THESIS / "case2.toml").read_text()


@pytest.mark.parametrize("edit, message", [
    (lambda t: t + "\nbogus = 1\n", "bogus: unknown key"),
    (lambda t: t.replace("[physics]", "[physics]\nstep = 1"), "physics.step: unknown key"),
    (lambda t: t.replace("duration = 200.0", 'duration = "long"'), "duration: expected a number, got 'long'"),
    (lambda t: t.replace("prediction_horizon = 180", "prediction_horizon = 1.5"),
     "control.prediction_horizon: expected an integer, got 1.5"),
    (lambda t: t.replace("start = [2.0, 1.0, 0.0, 0.0]", "start = [2.0, 1.0, 0.0]"),
     "agents.1.start: expected a list of 4 numbers, got 3"),
    (lambda t: t.replace("adjacency = [[0, 1, 0, 1], [1, 0, 1, 0], [0, 1, 0, 1], [1, 0, 1, 0]]",
                         "adjacency = [[0, 1, 0, 1], [1, 0, 1, 0], [0, 1, 0, 1]]"),
     r"topology.adjacency: expected a square matrix, got shape \(3, 4\)"),
    (lambda t: t.replace("adjacency = [[0, 1, 0, 1], [1, 0, 1, 0], [0, 1, 0, 1], [1, 0, 1, 0]]",
                         "adjacency = [[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]]"),
     "topology.adjacency: the graph has no directed spanning tree"),
    (lambda t: t.replace('directions = ["x", "z", "y", "z"]', 'directions = ["x", "z", "y"]'),
     r"avoidance.directions: expected one direction per agent \(4\), got 3"),
    (lambda t: t.replace('method = "case2"', 'method = "case3"').replace('directions = ["x", "z", "y", "z"]', "evasion = [1, -1]"),
     r"avoidance.evasion: expected one of \+1/-1 per agent \(4\), got 2"),
    (lambda t: t + '\n[[obstacles]]\ncenter = [2.0, 1.0, 1.0]\nradius = 2.0\n',
     r"agents.1.start \[2.0, 1.0, 0.0\] is inside obstacles.1"),
    (lambda t: t.replace("distance = 7.0", "distance = 1.5"), r"avoidance.distance: expected r_a > 2 r_s = 1.5, got 1.5"),
    (lambda t: t.replace("[physics]", "[physics"), "scenario: invalid TOML"),
])
def test_bad_scenarios_exit_2_with_one_line_naming_the_key(tmp_path, capsys, edit, message):
    import re
    path = _write(tmp_path, edit(BASE))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert re.search(message, err), err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]  # no partial output anywhere


def test_missing_file_exits_2(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.toml"), "--quiet"]) == 2
    assert "scenario: file not found" in capsys.readouterr().err


def test_bad_override_exits_2(capsys):
    assert main(["run", str(THESIS / "case2.toml"), "--set", "agents.9.start=[0,0,0,0]", "--quiet"]) == 2
    assert "--set agents.9: expected an item number 1..4" in capsys.readouterr().err


def test_run_writes_metrics_timeseries_and_resolved_scenario(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "mjdmc.apps.cli", "run", str(THESIS / "case2.toml"), "--out", str(out),
                           "--duration", "3", "--set", "control.move_suppression.z=1.1"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ["scenario", "n_agents", "duration_s", "consensus_time_s", "min_pair_distance_m", "min_pair",
                "min_pair_time_s", "safety_violation_s", "min_obstacle_clearance_m", "quad_contacts",
                "obstacle_contacts", "max_abs_roll_rad", "max_abs_pitch_rad", "final_formation_error_m",
                "softened_problems", "solve_time_ms", "wall_time_s", "realtime_factor"]:
        assert key in metrics, key
    assert metrics["duration_s"] == 3.0 and metrics["n_agents"] == 4
    # docs/metrics.md: simulated seconds per wall second
    assert metrics["realtime_factor"] == pytest.approx(3.0 / metrics["wall_time_s"], rel=1e-12)
    assert set(metrics["solve_time_ms"]["z"]) == {"mean", "p50", "p99"}
    resolved = json.loads((out / "scenario.json").read_text())
    assert resolved["control"]["move_suppression"]["z"] == 1.1
    import numpy as np
    ts = np.load(out / "timeseries.npz")
    assert ts["position"].shape == (60, 4, 3) and ts["inputs"].shape == (60, 4, 4)
    assert "min_pair_distance_m" in proc.stdout  # the summary table


def test_unknown_engine_is_rejected(capsys):
    assert main(["run", str(THESIS / "case2.toml"), "--set", "control.engine=fast", "--duration", "0.1", "--quiet"]) == 2
    assert "control.engine: expected one of ['batched', 'per_agent'], got 'fast'" in capsys.readouterr().err


def test_start_jitter_is_seeded_and_validated(capsys):
    base = load_scenario(THESIS / "case2.toml")
    assert base.flown_starts() == base.starts  # no jitter: the starts as written
    a = load_scenario(THESIS / "case2.toml", ["start_jitter=0.001", "seed=1"]).flown_starts()
    b = load_scenario(THESIS / "case2.toml", ["start_jitter=0.001", "seed=1"]).flown_starts()
    c = load_scenario(THESIS / "case2.toml", ["start_jitter=0.001", "seed=2"]).flown_starts()
    assert a == b and a != c
    offsets = [(p[0] - q[0], p[1] - q[1], p[2] - q[2], p[3] - q[3]) for p, q in zip(a, base.starts)]
    assert all(abs(dx) < 0.005 and abs(dy) < 0.005 and dz == 0 and dpsi == 0 for dx, dy, dz, dpsi in offsets)
    assert main(["run", str(THESIS / "case2.toml"), "--set", "start_jitter=-0.1", "--quiet"]) == 2
    assert "start_jitter: expected a number of metres >= 0, got -0.1" in capsys.readouterr().err


def test_a_case_number_that_contradicts_the_method_is_named_in_one_line(tmp_path):
    from mjdmc.errors import ConfigError

    both = tmp_path / "both.toml"
    both.write_text('name = "both"\n[avoidance]\ncase = 2\nmethod = "case3"\n')
    with pytest.raises(ConfigError, match=r"^avoidance\.case: 2 contradicts avoidance\.method = 'case3' "
                                          r"\(give one of them\)$"):
        load_scenario(both)
    agreeing = tmp_path / "agreeing.toml"
    agreeing.write_text((THESIS / "case2.toml").read_text().replace("[avoidance]\n", "[avoidance]\ncase = 2\n"))
    assert load_scenario(agreeing).avoidance.method == "case2"
