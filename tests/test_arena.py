"""`mjdmc arena`: methods flown where they apply on a suite, the leaderboard's rows against their records, the
shipped suite, and bad input."""

import json

import numpy as np
import pytest

from mjdmc.apps.arena import Cell, leaderboard_row, method_overrides, parse_methods, suite_files
from mjdmc.apps.campaign import wilson_interval
from mjdmc.apps.cli import main

SWAP = """name = "{name}"
duration = 1.0
plant = "linear"
[formation]
shape = "goals"
goals = [[3.0, 0.0, 5.0], [-3.0, 0.0, 5.0]]
[topology]
adjacency = [[0, 1], [1, 0]]
[[agents]]
start = [-3.0, 0.0, 5.0, 0.0]
[[agents]]
start = [3.0, 0.0, 5.0, 0.0]
"""


@pytest.fixture
def suite(tmp_path):
    folder = tmp_path / "suite"
    folder.mkdir()
    for name in ("a_swap", "b_swap"):
        (folder / f"{name}.toml").write_text(SWAP.format(name=name))
    return folder


def test_every_method_flies_where_it_applies_and_says_why_where_not(suite, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["arena", str(suite), "--methods", "none,separating,case2", "--seeds", "1-2", "--jobs", "1",
                 "--out", str(out), "--quiet"]) == 0
    board = json.loads((out / "leaderboard.json").read_text())
    rows = {(r["scenario"], r["method"]): r for r in board["rows"]}
    assert set(rows) == {(s, m) for s in ("a_swap", "b_swap") for m in ("none", "separating", "case2")}
    case2 = rows[("a_swap", "case2")]
    assert not case2["applies"] and case2["runs"] == 0 and "avoidance.directions" in case2["why_not"]
    flown = rows[("a_swap", "separating")]
    assert flown["applies"] and flown["runs"] == 2
    runs = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert len(runs) == 8  # 2 scenarios x 2 applicable methods x 2 seeds
    mine = [r for r in runs if r["labels"] == {"arena.scenario": "a_swap", "arena.method": "separating"}]
    assert flown["min_pair_distance_m"] == min(r["metrics"]["min_pair_distance_m"] for r in mine)
    assert {r["metrics"]["seed"] for r in mine} == {1, 2}
    assert rows[("a_swap", "none")]["compute_us_per_agent_step"] > 0
    text = (out / "leaderboard.md").read_text()
    assert "| case2 | does not apply: avoidance.directions" in text and "## b_swap" in text
    assert (out / "safe_rate.png").stat().st_size > 0 and (out / "time_to_goal.png").stat().st_size > 0


def _record(safe, completed, pair, tilt, goal, ratio, compute_ms, status="ok"):
    metrics = {"min_pair_distance_m": pair, "max_abs_roll_rad": tilt, "max_abs_pitch_rad": tilt / 2,
               "time_to_goal_s": goal, "path_ratio": ratio, "final_formation_error_m": 0.05 if completed else 0.5,
               "solve_time_ms": None if compute_ms is None else {a: {"mean": compute_ms / 4} for a in ("x", "y", "z", "psi")},
               "consensus_time_s": None, "min_obstacle_clearance_m": None, "duration_s": 20.0}
    return {"status": status, "safe": safe, "completed": completed, "metrics": metrics if status == "ok" else {}}


def test_a_leaderboard_row_is_its_records_statistics():
    """Hand-made records: the rates, their Wilson intervals, medians and extremes computed here."""
    records = [_record(True, True, 1.6, 0.2, 10.0, 1.1, 0.8), _record(True, False, 1.9, 0.3, None, 1.3, 1.0),
               _record(False, True, 1.2, 0.5, 14.0, 1.2, 1.4), _record(False, False, None, 0.0, None, None, None,
                                                                       status="failed")]
    row = leaderboard_row(Cell("s", "m", ("avoidance.method=m",)), records)
    assert row["runs"] == 4 and row["failed_runs"] == 1
    assert row["safe_rate"] == 0.5 and row["safe_rate_ci95"] == pytest.approx(list(wilson_interval(2, 4)))
    assert row["completion_rate"] == 0.5
    assert row["time_to_goal_s"] == 12.0 and row["time_to_goal_iqr_s"] == pytest.approx([11.0, 13.0])
    assert row["path_ratio"] == pytest.approx(1.2)
    assert row["min_pair_distance_m"] == 1.2 and row["max_tilt_rad"] == 0.5
    assert row["compute_us_per_agent_step"] == pytest.approx(1000.0)


def test_the_standard_suite_holds_the_issues_scenarios_and_each_loads():
    files = suite_files("standard")
    assert {"swap8", "swap32", "box16", "forest8", "crossing8", "thesis_case2", "swap8_disturbed"} <= set(files)
    from mjdmc.run import load_scenario

    sizes = {name: len(load_scenario(path).starts) for name, path in files.items()}
    assert sizes["swap8"] == 8 and sizes["swap32"] == 32
    disturbed = load_scenario(files["swap8_disturbed"])
    assert disturbed.sensing is not None and not disturbed.communication.ideal and disturbed.aero.enabled
    assert any(np.any(np.asarray(o.velocity) != 0) for o in load_scenario(files["crossing8"]).obstacles)


def test_methods_are_rules_or_controllers():
    assert method_overrides("separating") == ("avoidance.method=separating",)
    assert method_overrides("none") == ("avoidance.method=none",)
    assert method_overrides("dmc") == ("controller=dmc", "avoidance.method=none")
    assert parse_methods("none, case2") == ["none", "case2"]


@pytest.mark.parametrize("args, message", [
    (["--methods", "none,bogus"], "--methods: expected registered avoidance rules"),
    (["--methods", "none,none"], "--methods: expected each method once"),
    (["--methods", "none,"], "--methods: expected names separated by commas"),
    (["--methods", "case2"], "--methods: no method applies to any scenario"),
])
def test_bad_input_is_one_line_and_writes_nothing(suite, tmp_path, capsys, args, message):
    out = tmp_path / "out"
    assert main(["arena", str(suite), *args, "--seeds", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


def test_an_unknown_suite_is_one_line(tmp_path, capsys):
    assert main(["arena", str(tmp_path / "nothing"), "--methods", "none", "--seeds", "1",
                 "--out", str(tmp_path / "o")]) == 2
    assert "SUITE: expected a shipped suite (standard)" in capsys.readouterr().err


def test_a_plugins_method_flies_beside_the_others_on_the_workers(suite, tmp_path):
    """The example rule "midplane" registered by --plugin, flown by a worker process (which imports it)."""
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "custom_avoidance.py"
    out = tmp_path / "out"
    assert main(["arena", str(suite), "--methods", "none,midplane", "--seeds", "1", "--jobs", "1", "--plugin",
                 str(example), "--out", str(out), "--quiet"]) == 0
    board = json.loads((out / "leaderboard.json").read_text())
    mid = [r for r in board["rows"] if r["method"] == "midplane"]
    assert len(mid) == 2 and all(r["applies"] and r["runs"] == 1 and r["failed_runs"] == 0 for r in mid)
    assert board["plugins"] and board["plugins"][0].endswith("custom_avoidance.py")


def test_an_interrupted_arena_keeps_its_runs_and_resumes_to_the_same_board(suite, tmp_path, monkeypatch, capsys):
    """A SIGTERM once the first run's line is synced: the run is kept and the board marked interrupted; the same
    command with --resume flies the rest, and its board is that of an arena flown without interruption."""
    import os

    from interrupts import sigterm_after_first_sync

    args = ["arena", str(suite), "--methods", "none,separating", "--seeds", "1", "--jobs", "1", "--quiet"]
    whole = tmp_path / "whole"
    assert main([*args, "--out", str(whole)]) == 0
    real = sigterm_after_first_sync(monkeypatch)
    out = tmp_path / "out"
    assert main([*args, "--out", str(out)]) == 143
    assert "kept 1 finished run of 4" in capsys.readouterr().err
    board = json.loads((out / "leaderboard.json").read_text())
    assert board["interrupted"] and board["runs"] == 1 and len(board["rows"]) == 1
    kept = json.loads((out / "runs.jsonl").read_text().splitlines()[0])
    monkeypatch.setattr(os, "fsync", real)
    assert main([*args, "--out", str(out), "--resume"]) == 0
    again = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert kept in again  # the kept run, its wall time too: not flown again
    resumed, complete = (json.loads((d / "leaderboard.json").read_text()) for d in (out, whole))
    assert not resumed["interrupted"] and resumed["runs"] == 4

    def physics(b):
        return [{k: r.get(k) for k in ("method", "scenario", "runs", "safe_rate", "min_pair_distance_m",
                                       "max_tilt_rad", "path_ratio")} for r in b["rows"]]

    assert physics(resumed) == physics(complete)
