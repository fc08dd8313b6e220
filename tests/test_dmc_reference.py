"""One DMC step of the team against a hand computation of (4.2)-(4.14), and graph roots holding their start.

The step: a one-agent team is given a known prediction (not constant along the horizon, and off the
measurement), stepped once with the unconstrained optimum (barrier_weight = 0, (4.9)), and its move, its
new prediction and the plan it broadcasts next are compared with the textbook DMC written out here: the
dynamic matrix as a Toeplitz matrix of the step response (scipy), the setpoint trajectory (4.4), the
error (4.5) over t + 1 .. t + n_p, the solve (4.9), the update (4.13) and the shift.  The roots: in a flight on the linear plant with noisy
position fixes, an agent that hears nobody has its start (x, y, psi) as its desired position at every
step, exactly (not where it estimates itself), in both engines and every consensus reading.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import toeplitz

from mjdmc.control.avoidance import AvoidanceConfig
from mjdmc.control.dmc.config import CONSENSUS_READINGS, DmcConfig
from mjdmc.control.multiagent.formation import FormationConfig
from mjdmc.control.multiagent.team import build_team
from mjdmc.plant.state import AgentStates
from mjdmc.run import load_scenario, simulate

FORMATION = Path(__file__).resolve().parent / "data" / "formation.toml"
START = np.array([1.0, -2.0, 3.0, 0.2])
ALTITUDE = 4.0


def _state(position, yaw) -> AgentStates:
    zero = np.zeros((1, 3))
    return AgentStates(position=np.array([position], float), velocity=zero.copy(),
                       euler=np.array([[0.0, 0.0, yaw]]), euler_rates=zero.copy(), body_rates=zero.copy())


@pytest.mark.parametrize("rule", ["none", "separating"])
@pytest.mark.parametrize("step_response", ["input", "normalised"])
@pytest.mark.parametrize("setpoint_start", ["previous", "measured"])
@pytest.mark.parametrize("n_u", [1, 3])
def test_one_step_is_the_textbook_dmc_over_a_known_prediction(quad, n_u, setpoint_start, step_response, rule):
    """The first move, the prediction after the step, and (with a rule that wants them) the plan broadcast
    at the next step: the corrected free response plus the planned later moves du_2 .. du_nu through G."""
    config = DmcConfig(barrier_weight=0.0, control_horizon=n_u, setpoint_start=setpoint_start,
                       step_response=step_response, move_suppression={"x": 1.001, "y": 1.5, "z": 2.0, "psi": 1.1})
    team = build_team(START[None], [[0]], FormationConfig(altitude=ALTITUDE), config, quad, AvoidanceConfig(rule))
    n_p, alpha = config.prediction_horizon, config.setpoint_filter
    k = np.arange(n_p + 1)
    known = START[:, None] + np.array([0.3, -0.2, 0.1, 0.05])[:, None] * np.sin(0.05 * k) + 1e-3 * k
    team.dmc.predictions.values[0] = known
    measured = START + np.array([0.04, -0.03, 0.02, 0.01])
    u_mpc = team.dmc.u_mpc[0].copy()
    team.compute(0.0, _state(measured[:3], measured[3]))

    corrected = known + (measured - known[:, 0])[:, None]  # (4.14): the prediction starts at the measurement
    free = corrected[:, 1:]  # t + 1 .. t + n_p
    desired = np.array([START[0], START[1], ALTITUDE, START[3]])  # a root holds its start; z_d preassigned
    origin = START if setpoint_start == "previous" else measured  # where (4.4) starts
    approach = 1.0 - alpha ** np.arange(1, n_p + 1)
    # the decision variable: the input move (scale 1), or a position-reference move applied as K[0] w
    scale = team.design.feedback.output_gain if step_response == "normalised" else np.ones(4)
    moves = np.empty((4, n_u))  # every planned input move du_1 .. du_nu per axis
    G = {}
    for a, axis in enumerate("x y z psi".split()):
        G[a] = toeplitz(team.design.step[a], np.zeros(n_u))  # G[k, q] = g_(k - q + 1), (4.2)
        G_w = scale[a] * G[a]
        lam = config.move_suppression[axis]
        H = G_w.T @ G_w + (lam - 1.0) * np.diag(np.diag(G_w.T @ G_w))
        e = origin[a] + (desired[a] - origin[a]) * approach - free[a]  # (4.4)-(4.5)
        moves[a] = scale[a] * np.linalg.solve(H, G_w.T @ e)  # (4.9)
    np.testing.assert_allclose(team.dmc.u_mpc[0] - u_mpc, moves[:, 0], rtol=1e-9, atol=1e-12)
    after = corrected.copy()
    after[:, 1:] += team.design.step * moves[:, :1]  # (4.13), the first move only
    shifted = np.concatenate([after[:, 1:], after[:, -1:]], axis=1)
    np.testing.assert_allclose(team.dmc.predictions.values[0], shifted, rtol=0, atol=1e-9)
    if rule == "none":
        return
    later = START + np.array([0.01, 0.02, -0.01, 0.0])
    plan = team.broadcasts(0.05, _state(later[:3], later[3])).prediction[0]
    expected = shifted[:3, 1:] + (later[:3] - shifted[:3, 0])[:, None]
    for a in range(3):
        expected[a] += G[a][:, :n_u - 1] @ moves[a, 1:]
    np.testing.assert_allclose(plan, expected, rtol=0, atol=1e-9)


@lru_cache(maxsize=None)
def _tree_flight(consensus: str, engine: str):
    """formation.toml on a spanning tree rooted at agent 3 (index 2, start yaw 0.4), 1 s, with noisy position
    fixes (so that the root's own estimate is never its start, on a plant where nothing else moves it)."""
    tree = "[[0, 1, 1, 0], [0, 0, 1, 0], [0, 0, 0, 0], [1, 0, 0, 0]]"
    return simulate(load_scenario(FORMATION, [f"topology.adjacency={tree}", f"control.consensus={consensus}",
                                              f"control.engine={engine}", "duration=1.0",
                                              "sensing.position_noise=0.02"]))


@pytest.mark.parametrize("engine", ["batched", "per_agent"])
@pytest.mark.parametrize("consensus", CONSENSUS_READINGS)
def test_a_root_desires_exactly_its_start(consensus, engine):
    result = _tree_flight(consensus, engine)
    desired = result.trajectory["desired"]
    start = np.array(result.scenario.starts)
    np.testing.assert_array_equal(desired[:, 2, [0, 1, 3]], np.broadcast_to(start[2, [0, 1, 3]], (len(desired), 3)))
    np.testing.assert_array_equal(desired[:, :, 2], np.broadcast_to(result.scenario.formation.altitudes(4),
                                                                      desired[:, :, 2].shape))
    # the others do not hold theirs: they move towards the formation around the root
    assert np.abs(desired[-1, [0, 1, 3]][:, [0, 1]] - start[[0, 1, 3]][:, :2]).min() > 1e-3
