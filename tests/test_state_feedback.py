import numpy as np
import pytest

from mjdmc.control.feedback.ackermann import ackermann
from mjdmc.control.feedback.state_feedback import THESIS_POLES, design_feedback
from mjdmc.control.feedback.step_response import closed_loop, step_response
from mjdmc.errors import ConfigError
from mjdmc.plant.linear_model import AXES, axis_models, discretise

TABLE_6_1 = {
    "x": [-0.1019, -0.4077, 6, 4],
    "y": [0.1019, 0.4077, 6, 4],
    "z": [2, 4],
    "psi": [1, 2],
}


def test_ackermann_reproduces_table_6_1_in_thesis_convention():
    design = design_feedback(mass=2.0, gravity=9.81, convention="thesis")
    for axis, expected in TABLE_6_1.items():
        np.testing.assert_allclose(design.gains[axis], expected, atol=1e-4)


@pytest.mark.parametrize("convention", ["thesis", "mujoco"])
def test_closed_loop_eigenvalues_equal_requested_poles(convention):
    design = design_feedback(mass=2.0, gravity=9.81, convention=convention)
    for axis in AXES:
        model = design.models[axis]
        acl = model.A - model.B @ design.gains[axis].reshape(1, -1)
        # a repeated pole of multiplicity n is only determined to ~eps**(1/n): compare polynomials
        np.testing.assert_allclose(np.poly(acl), np.poly(THESIS_POLES[axis]), atol=1e-9)
        np.testing.assert_allclose(np.linalg.eigvals(acl).real, THESIS_POLES[axis], atol=1e-3)


def test_mujoco_convention_flips_the_gravity_coupling_of_x_and_y():
    thesis = axis_models(2.0, 9.81, "thesis")
    mujoco = axis_models(2.0, 9.81, "mujoco")
    assert thesis["x"].A[1, 2] == -9.81 and mujoco["x"].A[1, 2] == 9.81
    assert thesis["y"].A[1, 2] == 9.81 and mujoco["y"].A[1, 2] == -9.81


def test_thesis_gains_destabilise_the_mujoco_plant():
    """(3.27)-(3.28): Table 6.1's K_x on the plant MuJoCo really is gives an unstable loop."""
    mujoco = axis_models(2.0, 9.81, "mujoco")
    acl = mujoco["x"].A - mujoco["x"].B @ np.array([TABLE_6_1["x"]])
    assert np.max(np.linalg.eigvals(acl).real) > 0


def test_ackermann_places_arbitrary_distinct_and_complex_poles():
    model = axis_models(2.0, 9.81)["x"]
    poles = [-1.0, -2.0, -1.5 + 0.5j, -1.5 - 0.5j]
    k = ackermann(model.A, model.B, poles)
    eig = np.linalg.eigvals(model.A - model.B @ k.reshape(1, -1))
    np.testing.assert_allclose(np.sort_complex(eig), np.sort_complex(np.array(poles)), atol=1e-8)


def test_ackermann_rejects_bad_input():
    A = np.diag([1.0, 2.0])
    for B, poles, message in (
            (np.array([1.0, 0.0]), [-1, -2], "ackermann: the axis model is not controllable"),
            (np.array([1.0, 1.0]), [-1], "poles: expected 2 poles for this axis, got 1"),
            (np.array([1.0, 1.0]), [-1 + 1j, -2], "poles: complex poles must come in conjugate pairs, got "
                                                  "[(-1+1j), (-2+0j)]"),
            (np.array([1.0, 1.0, 1.0]), [-1, -2], "ackermann: A must be square and B match it, got A (2, 2), "
                                                  "B (3, 1)")):
        with pytest.raises(ConfigError) as err:
            ackermann(A, B, poles)
        assert str(err.value) == message


def test_zoh_discretisation_of_a_double_integrator():
    model = axis_models(2.0, 9.81)["z"]
    Ad, Bd = discretise(model, 0.05)
    np.testing.assert_allclose(Ad, [[1, 0.05], [0, 1]])
    np.testing.assert_allclose(Bd.ravel(), [0.05**2 / 2 / 2.0, 0.05 / 2.0])


def test_step_response_reaches_the_closed_loop_dc_gain():
    design = design_feedback(2.0, 9.81)
    for axis in AXES:
        model, k = design.models[axis], design.gains[axis]
        g = step_response(model, k, 0.05, 600)
        Acl, Bd = closed_loop(model, k, 0.05)
        dc = np.linalg.solve(np.eye(model.order) - Acl, Bd)[0, 0]
        assert dc == pytest.approx(1 / k[0], rel=1e-9)
        assert g[-1] == pytest.approx(dc, rel=1e-3)
    # 95 % of the DC gain: poles (-1)^4 give 1 - e^-t (1 + t + t^2/2 + t^3/6) = 0.95 at t = 7.75 s
    # (the thesis quotes "about 7.25 s"; see docs/plant.md).  n_p = 180 (9 s) covers it.
    g = step_response(design.models["x"], design.gains["x"], 0.05, 180)
    t95 = (np.argmax(g >= 0.95 / design.gains["x"][0]) + 1) * 0.05
    assert t95 == pytest.approx(7.75, abs=0.051)


def test_the_feedback_is_minus_table_6_1s_gains_times_each_axis_state():
    """u_f = -K s per axis, against the designed gains and the states written out: at yaw 0 the world tilt is
    the body tilt, so s_x = (x, vx, theta, theta_dot), s_y = (y, vy, phi, phi_dot), s_z = (z, vz),
    s_psi = (psi, psi_dot) (yaw 0, yaw rate r: the world tilt rates gain the r-terms of `world_tilt`)."""
    from mjdmc.control.feedback.state_feedback import StateFeedback, axis_states
    from mjdmc.plant.state import AgentStates

    rng = np.random.default_rng(3)
    n = 5
    position, velocity = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    euler = np.column_stack([rng.normal(scale=0.1, size=(n, 2)), np.zeros(n)])
    rates = rng.normal(scale=0.1, size=(n, 3))
    states = AgentStates(position, velocity, euler, rates, np.zeros((n, 3)))
    design = design_feedback(mass=2.0, gravity=9.81, convention="thesis")  # its gains are Table 6.1's (test above)
    u = StateFeedback(design).feedback(states)
    phi, theta = euler[:, 0], euler[:, 1]
    phi_dot, theta_dot, yaw_rate = rates.T
    K = design.gains
    by_hand = np.column_stack([
        -(K["x"] @ np.array([position[:, 0], velocity[:, 0], theta, theta_dot + yaw_rate * phi])),
        -(K["y"] @ np.array([position[:, 1], velocity[:, 1], phi, phi_dot - yaw_rate * theta])),
        -(K["z"] @ np.array([position[:, 2], velocity[:, 2]])),
        -(K["psi"] @ np.array([np.zeros(n), yaw_rate])),
    ])
    np.testing.assert_allclose(u, by_hand, rtol=0, atol=1e-12)
    s = axis_states(states)  # the states the tilt rows' free responses read, the same by hand
    assert list(s) == ["x", "y", "z", "psi"]
    np.testing.assert_allclose(s["x"], np.column_stack([position[:, 0], velocity[:, 0], theta,
                                                        theta_dot + yaw_rate * phi]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(s["y"], np.column_stack([position[:, 1], velocity[:, 1], phi,
                                                        phi_dot - yaw_rate * theta]), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(s["z"], np.column_stack([position[:, 2], velocity[:, 2]]))
    np.testing.assert_array_equal(s["psi"], np.column_stack([np.zeros(n), yaw_rate]))


def test_the_control_limits_clip_each_axis_to_its_own_symmetric_bound():
    from mjdmc.control.feedback.limits import ControlLimits

    limits = ControlLimits(torque=3.0, thrust=5.0)
    inputs = np.array([[-100.0, 100.0, -100.0, 100.0], [100.0, -100.0, 100.0, -100.0], [1.0, -2.0, 4.5, -2.5]])
    np.testing.assert_array_equal(limits.clip(inputs), [[-3.0, 3.0, -5.0, 3.0], [3.0, -3.0, 5.0, -3.0],
                                                        [1.0, -2.0, 4.5, -2.5]])


def test_the_axis_models_take_any_positive_mass_and_name_a_bad_one():
    """(3.19)-(3.22) for a 0.5 kg quad: z'' = u_z / m, the tilt axes' g coupling and the yaw's unit gain; a mass
    that is not positive is one line."""
    light = axis_models(0.5, 9.81, "thesis")
    np.testing.assert_array_equal(light["z"].B, [[0.0], [2.0]])
    assert light["x"].A[1, 2] == -9.81 and light["y"].A[1, 2] == 9.81
    np.testing.assert_array_equal(light["psi"].B, [[0.0], [1.0]])
    for mass in (0.0, -2.0, float("nan")):
        with pytest.raises(ConfigError) as err:
            axis_models(mass, 9.81)
        assert str(err.value) == f"mass: expected a positive number, got {mass}"
