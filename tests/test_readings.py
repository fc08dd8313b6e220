"""The readings of the thesis' open passages (mjdmc.control.dmc.config.READINGS): each does what it says."""

import numpy as np
import pytest

from mjdmc.control.dmc.config import READINGS, DmcConfig
from mjdmc.control.dmc.dynamic_matrix import move_suppressed_hessian
from mjdmc.errors import ConfigError
from mjdmc.run import load_scenario, simulate
from tests.package_readings import PACKAGE_READINGS


def fly(*overrides, name="baseline", seconds=3):
    """The thesis file `name` on the linear plant under the package's readings, then `overrides`."""
    return simulate(load_scenario(f"thesis/{name}", [f"duration={seconds}", "plant=linear", *PACKAGE_READINGS,
                                                     *overrides]))


@pytest.fixture(scope="module")
def reference():
    return fly()


def test_normalised_step_response_only_rescales_the_decision_variable(reference):
    """Fig. 6.1's normalised G with moves in metres (du = K[0] w): with R proportional to G'G's diagonal and
    the bounds converted, the optimum is the same, so the flight is the same to the Newton iteration's
    stopping test (it compares the decrement with the cost, which the change of unit shifts by a constant)."""
    normalised = fly("control.step_response=normalised")
    np.testing.assert_allclose(normalised.trajectory["inputs"], reference.trajectory["inputs"], atol=1e-4, rtol=0)
    # with R = lambda I the suppression depends on the variable's unit: the flight differs
    identity = fly("control.step_response=normalised", "control.move_suppression_form=identity")
    assert np.abs(identity.trajectory["inputs"] - reference.trajectory["inputs"]).max() > 1e-3


def test_move_suppression_forms():
    G = np.tril(np.ones((5, 2))) * [[1.0, 2.0]]
    gtg = G.T @ G
    np.testing.assert_allclose(move_suppressed_hessian(G, 1.5, "diagonal"), gtg + 0.5 * np.diag(np.diag(gtg)))
    np.testing.assert_allclose(move_suppressed_hessian(G, 1.5, "identity"), gtg + 1.5 * np.eye(2))
    np.testing.assert_allclose(move_suppressed_hessian(G, 1.5, "diagonal_added"), gtg + 1.5 * np.diag(np.diag(gtg)))


@pytest.mark.parametrize("reading, feedback_counted", [("command", True), ("mpc", False), ("mixed_units", True)])
def test_rate_bounds_readings(reading, feedback_counted):
    """(5.7)-(5.8): "command" bounds u_f + u^- + du, "mpc" u^- + du; with the normalised step response
    "mixed_units" applies the input-unit bounds to the moves in metres as they are."""
    from mjdmc.control.multiagent.team import build_team
    from mjdmc.control.multiagent.formation import FormationConfig
    from mjdmc.plant.quad import load_quad_params

    starts = np.array([[0.0, 0.0, 0.0, 0.0], [5.0, 0.0, 0.0, 0.0]])
    config = DmcConfig(rate_bounds=reading, step_response="normalised")
    team = build_team(starts, [[0, 1], [1, 0]], FormationConfig(radius=2.5), config, load_quad_params())
    team.dmc.u_mpc[:] = [[1.0, 2.0, 3.0, 4.0], [0.5, 0.5, 0.5, 0.5]]
    u_f = np.array([[0.25, -0.5, 1.0, 2.0], [0.0, 0.0, 0.0, 0.0]])
    lower, upper = team.dmc.rate_bounds(np.array([0, 1]), u_f)
    limits, scale = team.design.limits, team.design.scale
    held = team.dmc.u_mpc + (u_f if feedback_counted else 0.0)
    expected = np.sort(np.stack([-limits - held, limits - held]), axis=0)
    if reading != "mixed_units":
        expected = np.sort(np.stack([(-limits - held) / scale, (limits - held) / scale]), axis=0)
    np.testing.assert_allclose(lower, expected[0])
    np.testing.assert_allclose(upper, expected[1])


def test_setpoint_start_and_correction_readings_change_the_flight(reference):
    for reading in ("control.setpoint_start=measured", "control.correction=printed"):
        other = fly(reading)
        assert np.abs(other.trajectory["inputs"] - reference.trajectory["inputs"]).max() > 1e-6, reading


def test_printed_correction_compares_with_the_next_instants_prediction():
    from mjdmc.control.dmc.prediction import FreeResponses

    p = FreeResponses(np.ones((4, 3)), np.zeros((1, 4)))
    p.values[0, :, :] = [[0.0, 1.0, 2.0, 3.0]] * 4
    p.correct(np.array([0]), np.full((1, 4), 5.0), ahead=1)  # (4.14) as printed: y_m - y_hat(t + 1)
    np.testing.assert_allclose(p.values[0, 0], [4.0, 5.0, 6.0, 7.0])


def test_case1_ground_row_adds_the_complementary_z_min():
    without = fly("avoidance.method=case1", name="case1", seconds=4)
    with_row = fly("avoidance.method=case1", "avoidance.ground_row=true", name="case1", seconds=4)
    assert without.metrics["min_altitude_m"] < -0.05  # z_max = z - z_e from the current z: the agents sink
    assert with_row.metrics["min_altitude_m"] > without.metrics["min_altitude_m"]


@pytest.mark.parametrize("key", sorted(READINGS))
def test_a_bad_reading_is_one_line_naming_the_key(key):
    with pytest.raises(ConfigError, match=f"^control.{key}: expected one of"):
        DmcConfig(**{key: "nonsense"})
