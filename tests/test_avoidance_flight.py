"""Avoidance rules flown in MuJoCo, judged on MuJoCo's own state (results in docs/reproduction.md).

Short flights (default suite, ~10 s simulated each): two agents swap sides
(`tests/data/head_on.toml`, `crossing.toml`, `head_on_obstacle.toml`), once
without avoidance (the control run: they touch) and once per rule in
`FLIGHTS`.  In each rule flight the rule must be active (the telemetry's
`constraint_active`), and the team must stay safe by MuJoCo's account: every
pair >= 2 r_s, no quad-quad or quad-obstacle contact, every obstacle surface
>= 2 r_s away, nobody below `AIRBORNE` (the flights start in the air).
Where a rule of the thesis does not keep the team safe even there, the
flight names the checks that fail (`Flight.fails`): it is an expected
failure (strict, `raises=AssertionError`) when exactly those fail; any other
set of failing checks (one more, or one fewer), or a crash, is a real failure.

A new rule adds its flights with one line in `FLIGHTS`.

The full thesis runs take minutes each: they are marked slow (`make test-slow`),
with the checks that fail pinned from docs/reproduction.json (exactly, as above).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from mjdmc.run import RunResult, load_scenario, simulate

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
SAFETY = 1.5  # 2 r_s [m]
AIRBORNE = 0.5  # [m] the lowest centre of mass of a safe airborne flight (legs reach 0.14 m, arms 0.3 m)


@dataclass(frozen=True)
class Flight:
    """A rule flown on a short scenario: `overrides` (`--set` syntax) on `tests/data/<scenario>.toml`;
    `fails` the safety checks that the thesis' rule is known to fail there, and why (`reason`)."""

    rule: str
    scenario: str
    overrides: tuple[str, ...] = ()
    fails: frozenset[str] = frozenset()
    reason: str = ""

    @property
    def id(self) -> str:
        return f"{self.rule}-{self.scenario}"


FLIGHTS = [
    Flight("case1", "head_on", fails=frozenset({"airborne"}),
           reason="(5.12) sets z_max = z_i - z_e below the *current* altitude at every step while r <= r_a: both "
                  "agents, hearing each other at the same altitude, sink together until the ground stops them "
                  "(they stay apart only because they can no longer move)"),
    Flight("case1", "crossing", fails=frozenset({"airborne"}),
           reason="as head-on: the cap ratchets both agents down to the ground"),
    Flight("case2", "head_on", ('avoidance.directions=["x", "x"]',)),
    Flight("case2", "crossing", ('avoidance.directions=["x", "x"]',), fails=frozenset({"2 r_s apart"}),
           reason="Table 5.1 bounds only the agent's one predetermined direction (x): the approach along y "
                  "goes on"),
    Flight("case3", "head_on", ("avoidance.evasion=[1, -1]",)),
    Flight("case3", "crossing", ("avoidance.evasion=[1, -1]",)),
    Flight("case4", "head_on_obstacle", ("avoidance.distance=3.0",)),
]
CONTROLS = sorted({f.scenario for f in FLIGHTS})


@lru_cache(maxsize=None)
def fly_short(scenario: str, overrides: tuple[str, ...] = ()) -> RunResult:
    """`tests/data/<scenario>.toml` with `overrides`, flown once per test session."""
    return simulate(load_scenario(DATA / f"{scenario}.toml", list(overrides)))


def fly_rule(flight: Flight, *more: str) -> RunResult:
    return fly_short(flight.scenario, (f"avoidance.method={flight.rule}", *flight.overrides, *more))


def safety_failures(m: dict, airborne: bool) -> set[str]:
    """The safety checks the run's metrics fail (MuJoCo's contacts and physics-rate distances)."""
    checks = {
        "2 r_s apart": m["min_pair_distance_m"] >= SAFETY,
        "no quad contact": m["quad_contacts"] == 0,
        "no obstacle contact": m["obstacle_contacts"] == 0,
        "obstacle clearance": m["min_obstacle_clearance_m"] is None or m["min_obstacle_clearance_m"] >= SAFETY,
        "not flipped": not m["flipped_agents"],
    }
    if airborne:
        checks["airborne"] = m["min_altitude_m"] > AIRBORNE
    return {name for name, ok in checks.items() if not ok}


def assert_safe(m: dict, expected: frozenset[str] = frozenset(), airborne: bool = True,
                consensus: bool = False) -> None:
    """Fail (AssertionError) if a safety check fails.  With `expected` (an expected-failure test), the
    checks that fail must be exactly those: any other set, a check failing besides them or one of
    them passing, is a real failure (`pytest.fail` is not an AssertionError)."""
    failed = safety_failures(m, airborne)
    if consensus and m["consensus_time_s"] is None:
        failed.add("consensus")
    if expected and failed != expected:
        pytest.fail(f"expected exactly {sorted(expected)} to fail, failed: {sorted(failed)}")
    assert not failed, f"failed: {sorted(failed)}; metrics: " + ", ".join(
        f"{k} {m[k]}" for k in ("min_pair_distance_m", "quad_contacts", "obstacle_contacts",
                                "min_obstacle_clearance_m", "min_altitude_m", "flipped_agents", "consensus_time_s"))


def test_an_expected_failure_needs_exactly_its_checks_to_fail():
    """`assert_safe` with expected checks: an AssertionError (the xfail's) only when exactly those fail;
    fewer (one of them passing), none, or more is `pytest.fail`."""
    safe = {"min_pair_distance_m": 3.0, "quad_contacts": 0, "obstacle_contacts": 0, "min_obstacle_clearance_m": None,
            "flipped_agents": [], "min_altitude_m": 2.0, "consensus_time_s": 50.0}
    expected = frozenset({"2 r_s apart", "no quad contact"})
    close = {**safe, "min_pair_distance_m": 1.0}
    touching = {**close, "quad_contacts": 4}
    with pytest.raises(AssertionError):
        assert_safe(touching, expected)
    for m in (close, safe, {**touching, "flipped_agents": [1]}):
        with pytest.raises(pytest.fail.Exception, match="expected exactly"):
            assert_safe(m, expected)
    with pytest.raises(pytest.fail.Exception):  # "consensus" expected, and reached
        assert_safe(touching, expected | {"consensus"}, consensus=True)


def _flight_param(flight: Flight):
    marks = [pytest.mark.xfail(strict=True, raises=AssertionError, reason=flight.reason)] if flight.fails else []
    return pytest.param(flight, id=flight.id, marks=marks)


@pytest.mark.parametrize("scenario", CONTROLS)
def test_without_avoidance_the_agents_touch(scenario):
    """The control runs: the short scenarios are collisions, so the rule flights are not vacuous."""
    m = fly_short(scenario).metrics
    if "obstacle" in scenario:
        assert m["obstacle_contacts"] > 0 and m["min_obstacle_clearance_m"] < SAFETY, m
    else:
        assert m["quad_contacts"] > 0 and m["min_pair_distance_m"] < SAFETY, m


@pytest.mark.parametrize("flight", [_flight_param(f) for f in FLIGHTS])
def test_each_rule_is_active_and_keeps_the_pair_apart(flight):
    result = fly_rule(flight)
    active = result.trajectory["constraint_active"]
    assert active.any(axis=(1, 2)).sum() >= 5, "the rule was (almost) never active"
    assert_safe(result.metrics, flight.fails)


@pytest.mark.parametrize("flight", [pytest.param(f, id=f.id) for f in FLIGHTS])
def test_batched_engine_equals_the_per_agent_engine_in_avoidance(flight):
    """Both engines batch the same per-agent, per-problem computation: identical trajectories, also
    while the rules are active and problems are softened."""
    batched = fly_rule(flight)
    per_agent = fly_rule(flight, "control.engine=per_agent")
    assert batched.trajectory["constraint_active"].any()
    for key in ("position", "euler", "inputs", "constraint_active", "desired"):
        np.testing.assert_array_equal(batched.trajectory[key], per_agent.trajectory[key], err_msg=key)
    for key in ("softened_problems", "qp_failures", "quad_contacts", "obstacle_contacts"):
        assert batched.metrics[key] == per_agent.metrics[key], key


LIMIT_FLIGHTS = [f for f in FLIGHTS if f.rule in ("case2", "case3", "case4") and not f.fails]


@pytest.mark.parametrize("mode", ["barrier", "hard"])
@pytest.mark.parametrize("flight", [pytest.param(f, id=f.id) for f in LIMIT_FLIGHTS])
def test_commands_stay_within_the_limits_and_reach_the_torque_limit(flight, mode):
    """(5.7)-(5.8) in flight: |u| <= the limits on every axis, at every step, while the avoidance
    manoeuvre drives u_x to its torque limit (so the check cannot pass by never coming close)."""
    result = fly_rule(flight, f"control.input_constraint={mode}")
    limits = result.scenario.control.limits.per_axis
    inputs = np.abs(result.trajectory["inputs"])
    assert np.all(inputs <= limits + 1e-9), inputs.max(axis=(0, 1))
    assert inputs[:, :, 0].max() > 0.9 * limits[0]


# -- the thesis' full runs (slow) ----------------------------------------------------------------------

def fly(name, *overrides):
    return simulate(load_scenario(ROOT / "scenarios" / "thesis" / f"{name}.toml", list(overrides))).metrics


def test_baseline_violates_the_safety_distance_so_the_case_tests_are_not_vacuous():
    m = fly("baseline", "duration=8")  # the thesis: Q2-3 and Q1-4 conflict between 3 and 6 s
    assert m["min_pair_distance_m"] < SAFETY and m["quad_contacts"] > 0


def test_case4_baseline_hits_the_obstacles():
    m = fly("case4_baseline", "duration=15")  # the thesis: the agents enter the obstacles between 1 and 13 s
    assert m["min_obstacle_clearance_m"] < SAFETY and m["obstacle_contacts"] > 0


def test_case2_with_two_options_of_ours_is_safe_at_small_tilt_in_mujoco():
    """`avoidance.rule = "side"` with tilt rows at the thesis' small-angle condition (0.245 rad) keeps
    Case 2's pairs 2 r_s apart in MuJoCo, where the file as written does not (docs/readings.md; 20 of 20
    jittered starts there).  The conflicts are over by 25 s."""
    written = fly("case2", "duration=30")
    ours = fly("case2", "duration=30", "avoidance.rule=side", "control.tilt_limit=0.245")
    assert written["min_pair_distance_m"] < SAFETY
    assert ours["min_pair_distance_m"] >= SAFETY and ours["quad_contacts"] == 0
    assert max(ours["max_abs_roll_rad"], ours["max_abs_pitch_rad"]) <= 0.35


@pytest.mark.slow
def test_case2_keeps_every_pair_apart_and_reaches_consensus():
    assert_safe(fly("case2"), airborne=False, consensus=True)


CASE1 = frozenset({"consensus"})


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="Q3 and Q4 start 5.83 m apart (< r_a = 6 m) on the ground: z_max = z - z_e keeps them "
                          "pressed down, and on the ground they cannot translate apart: no consensus "
                          "(docs/avoidance.md)")
def test_case1_with_the_thesis_parameters():
    assert_safe(fly("case1"), CASE1, airborne=False, consensus=True)


CASE3 = frozenset({"not flipped", "consensus"})


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="holding x-y at the current position needs an instant stop: the infeasible constraints "
                          "drive the commands to their limits, the tilt leaves the linear model, Q1 and Q3 flip "
                          "and there is no consensus (the pairs stay 3.4 m apart; docs/avoidance.md)")
def test_case3_with_the_thesis_parameters():
    assert_safe(fly("case3"), CASE3, airborne=False, consensus=True)


CASE4 = frozenset({"no obstacle contact", "obstacle clearance"})


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="Table 5.1 bounds the predicted motion, not the approach to the obstacle: consensus "
                          "pushes agents into the obstacles (docs/avoidance.md)")
def test_case4_with_the_thesis_parameters():
    assert_safe(fly("case4"), CASE4, airborne=False, consensus=True)
