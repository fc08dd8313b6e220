"""The thesis' studies without avoidance, flown in MuJoCo (numbers in docs/dmc_studies.md), under the
package's readings (u^-(0) holding each agent, the setpoint from the previous trajectory, the rate bounds
per move).  Under the thesis files' readings (u^-(0) = 0, docs/readings.md) the state feedback pulls every
agent towards the origin at the first step: in MuJoCo the baseline then tilts 0.45 rad and saturates 7
rotor commands, and the spanning tree's root leaves its start by 1.6 m (measured; docs/dmc.md, "Start")."""

from dataclasses import replace

import numpy as np
import pytest

from mjdmc.apps.studies import run_study, study
from mjdmc.plant.linear_model import AXES

SMALL_ANGLE = 0.245  # [rad] the linear model's validity bound (Appendix C)


def package_study(name: str):
    """The study `name` under the package's default readings of (4.4), (4.10) and (5.6)-(5.8)."""
    scenario = study(name)
    control = replace(scenario.control, initial_input="hold", setpoint_start="previous", rate_bounds="command")
    return replace(scenario, control=control)


@pytest.fixture(scope="module")
def baseline():
    return run_study(package_study("baseline"))


def pair_minimum(traj, i, j):
    d = np.linalg.norm(traj["position"][:, i - 1] - traj["position"][:, j - 1], axis=1)
    return d.min(), traj["time"][d.argmin()]


def test_baseline_takes_off_reaches_the_ring_at_15_m_and_reports_consensus(baseline):
    metrics, traj, team = baseline
    assert np.all(traj["position"][0, :, 2] < 0.01)  # started on the ground
    final = traj["position"][-1]
    np.testing.assert_allclose(final[:, 2], 15.0, atol=0.05)
    radii = np.linalg.norm(final[:, :2] - final[:, :2].mean(0), axis=1)
    np.testing.assert_allclose(radii, 7.5, atol=0.05)
    assert metrics["consensus_time_s"] is not None and metrics["consensus_time_s"] < metrics["duration_s"]
    assert metrics["final_formation_error_m"] < 0.05
    # yaw agrees on a common value (the mean start yaw; the thesis reports 0)
    assert np.ptp(metrics["final_yaw_rad"]) < 0.01


def test_commands_sent_to_the_mixer_stay_within_the_control_limits(baseline):
    metrics, traj, team = baseline
    limits = team.config.limits.per_axis
    assert np.all(np.abs(traj["inputs"]) <= limits + 1e-9)
    assert metrics["max_abs_input"]["z"] > 0.9 * limits[2]  # the thrust limit is really reached
    assert metrics["saturated_rotor_commands"] == 0


def test_baseline_reproduces_the_q2_q3_conflict_and_the_physics_sees_it(baseline):
    metrics, traj, _ = baseline
    d23, _ = pair_minimum(traj, 2, 3)
    assert d23 < 1.5  # thesis: 0.0573 m
    assert metrics["safety_violation_s"] > 0
    assert metrics["quad_contacts"] > 0  # they touch in MuJoCo
    assert metrics["max_abs_roll_rad"] < SMALL_ANGLE and metrics["max_abs_pitch_rad"] < SMALL_ANGLE


def test_solve_times_are_recorded_for_every_axis_and_step(baseline):
    metrics, traj, team = baseline
    assert traj["solve_time"].shape == traj["inputs"].shape  # (T, N, 4)
    assert np.all(traj["solve_time"] > 0)
    # the run's statistics are of its own samples, in ms (their definition: tests/test_metrics.py)
    for k, axis in enumerate(AXES):
        assert metrics["solve_time_ms"][axis]["mean"] == pytest.approx(traj["solve_time"][:, :, k].mean() * 1e3)


def test_spanning_tree_root_holds_and_the_others_form_the_ring_around_it():
    metrics, traj, team = run_study(package_study("spanning_tree"))
    root = traj["position"][:, 0, :2]
    assert np.max(np.linalg.norm(root - root[0], axis=1)) < 0.5
    assert metrics["consensus_time_s"] is not None
    final = traj["position"][-1]
    slots = final[0, :2] + team.offsets  # offsets are relative to agent 1's slot
    np.testing.assert_allclose(final[:, :2], slots, atol=0.05)


def test_strongly_connected_topology_reaches_consensus():
    metrics, _, _ = run_study(package_study("strongly_connected"))
    assert metrics["consensus_time_s"] is not None


def test_3d_formation_stacks_altitudes_in_2_m_steps():
    metrics, traj, _ = run_study(study("3d_formation"))
    np.testing.assert_allclose(traj["position"][-1, :, 2], [15, 17, 19, 21], atol=0.05)
    assert metrics["consensus_time_s"] is not None
    assert metrics["quad_contacts"] == 0  # thesis: no collision without avoidance


@pytest.mark.parametrize("name", ["5agents_a", "5agents_b"])
def test_five_agent_studies_reach_consensus(name):
    """Under the package's readings; under the thesis files' (u^-(0) = 0) neither five-agent study, flown
    without avoidance, formed within its 500 s in MuJoCo when this test was run under them."""
    metrics, _, _ = run_study(package_study(name))
    assert metrics["n_agents"] == 5
    assert metrics["consensus_time_s"] is not None


def test_same_study_gives_the_same_trajectory():
    short = replace(study("baseline"), duration=5.0)
    _, a, _ = run_study(short)
    _, b, _ = run_study(short)
    np.testing.assert_array_equal(a["position"], b["position"])
    np.testing.assert_array_equal(a["inputs"], b["inputs"])


def test_hard_bounds_mode_flies_within_the_limits():
    from mjdmc.apps.studies import variant
    metrics, traj, team = run_study(replace(variant(study("baseline"), input_constraint="hard"), duration=20.0))
    assert np.all(np.abs(traj["inputs"]) <= team.config.limits.per_axis + 1e-9)
