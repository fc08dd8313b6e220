"""Options of ours at small tilt that keep the thesis' Case 1 pairs apart and its Case 4 agents off the
obstacles, flown on the thesis' linear model (3.27)-(3.30) beside the files as written (docs/readings.md,
"Options of ours for Cases 1 and 4"; the rates over jittered starts on every plant are there).  The
closest approaches come within the flights flown here (Case 1's at 4-5 s, its rows active to about 20 s;
Case 4's obstacle passes by 13 s)."""

from __future__ import annotations

from pathlib import Path

from mjdmc.run import load_scenario, simulate

THESIS = Path(__file__).resolve().parents[1] / "scenarios" / "thesis"
SAFETY = 1.5  # 2 r_s [m]
TILT = 0.27  # [rad] about 1.5 x the largest angle the thesis reports in Cases 1 and 2 (0.1806 rad, Figs. 6.9, 6.13)


def fly(name: str, *overrides: str) -> dict:
    return simulate(load_scenario(THESIS / f"{name}.toml", ["plant=linear", *overrides])).metrics


def tilt(metrics: dict) -> float:
    return max(metrics["max_abs_roll_rad"], metrics["max_abs_pitch_rad"])


def test_case1_with_evasion_signs_and_a_floor_keeps_the_pairs_apart_above_the_ground():
    """As written, two neighbours at one altitude take the same cap (5.12) and sink together; with
    `avoidance.evasion` (ours: +1 evades up by (5.13)) and `avoidance.evasion_floor = 0` they part
    vertically and nobody is sent below the ground."""
    written = fly("case1", "duration=30")
    ours = fly("case1", "duration=30", "avoidance.evasion=[1, -1, 1, -1]", "avoidance.evasion_floor=0")
    assert written["min_pair_distance_m"] < SAFETY and written["min_altitude_m"] < -1.0
    assert ours["min_pair_distance_m"] >= SAFETY
    assert ours["min_altitude_m"] >= -0.01
    assert tilt(ours) <= TILT


def test_case4_with_the_side_rule_and_tilt_rows_on_the_package_readings_keeps_off_the_obstacles():
    """As written the agents pass through the spheres; with the side rule and tilt rows at 0.245 rad
    (ours), on the package's readings u^-(0) = hold and the rows on the prediction, every agent keeps
    2 r_s from every surface."""
    written = fly("case4", "duration=20")
    ours = fly("case4", "duration=20", "avoidance.rule=side", "control.tilt_limit=0.245",
               "control.initial_input=hold", "avoidance.bound=prediction")
    assert written["min_obstacle_clearance_m"] < 0.0
    assert ours["min_obstacle_clearance_m"] >= SAFETY
    assert tilt(ours) <= TILT
