"""Cases 1-4 flown in MuJoCo, judged on MuJoCo's own state (results in docs/reproduction.md).

The full thesis runs take minutes each: they are marked slow (`make test-slow`).
Where the thesis' strategy does not meet the safety requirements in rigid-body
physics the test is an expected failure (strict: it will say so if it starts
passing), with the measured cause in docs/avoidance.md.
"""

from pathlib import Path

import pytest

from mjdmc.run import load_scenario, simulate

ROOT = Path(__file__).resolve().parents[1]
SAFETY = 1.5  # 2 r_s [m]


def fly(name):
    return simulate(load_scenario(ROOT / "scenarios" / "thesis" / f"{name}.toml")).metrics


def assert_safe(m):
    assert m["min_pair_distance_m"] >= SAFETY, m["min_pair_distance_m"]
    assert m["quad_contacts"] == 0
    assert m["obstacle_contacts"] == 0
    if m["min_obstacle_clearance_m"] is not None:
        assert m["min_obstacle_clearance_m"] >= SAFETY, m["min_obstacle_clearance_m"]
    assert m["consensus_time_s"] is not None


def test_baseline_violates_the_safety_distance_so_the_case_tests_are_not_vacuous():
    m = fly("baseline")
    assert m["min_pair_distance_m"] < SAFETY and m["quad_contacts"] > 0


def test_case4_baseline_hits_the_obstacles():
    m = fly("case4_baseline")
    assert m["min_obstacle_clearance_m"] < SAFETY and m["obstacle_contacts"] > 0


@pytest.mark.slow
def test_case2_keeps_every_pair_apart_and_reaches_consensus():
    assert_safe(fly("case2"))


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="Q3 and Q4 start 5.83 m apart (< r_a = 6 m) on the ground: z_max = z - z_e "
                                       "keeps them pressed down, and on the ground they cannot translate apart "
                                       "(docs/avoidance.md)")
def test_case1_with_the_thesis_parameters():
    assert_safe(fly("case1"))


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="holding x-y at the current position needs an instant stop: the infeasible "
                                       "constraints drive the commands to their limits, the tilt leaves the linear "
                                       "model, a quad flips and pairs pass inside 2 r_s (docs/avoidance.md)")
def test_case3_with_the_thesis_parameters():
    assert_safe(fly("case3"))


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="Table 5.1 bounds the predicted motion, not the approach to the obstacle: "
                                       "consensus pushes agents into the obstacles (docs/avoidance.md)")
def test_case4_with_the_thesis_parameters():
    assert_safe(fly("case4"))

