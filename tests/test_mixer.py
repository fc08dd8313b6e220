import numpy as np
import pytest

from mjdmc.plant.actuation import Actuation, euler_to_body, euler_to_body_dot
from mjdmc.plant.mixer import Mixer
from mjdmc.plant.state import AgentStates, body_rates_to_euler_rates


def _states(n=1, euler=None, rates=None):
    z = np.zeros((n, 3))
    e = z if euler is None else np.atleast_2d(euler)
    r = z if rates is None else np.atleast_2d(rates)
    return AgentStates(position=z, velocity=z, euler=e, euler_rates=body_rates_to_euler_rates(e, r),
                       body_rates=r)


def test_allocation_is_thesis_3_10_3_11(quad):
    mixer = Mixer(quad)
    f = np.array([[1.0, 2.0, 3.0, 4.0]])
    T, tau_phi, tau_theta, tau_psi = mixer.wrench(f)[0]
    l, c = 0.3, abs(quad.drag_ratio[0])
    assert T == pytest.approx(10.0)
    assert tau_phi == pytest.approx(l * (4.0 - 2.0))
    assert tau_theta == pytest.approx(l * (3.0 - 1.0))
    assert tau_psi == pytest.approx(c * (-1.0 + 2.0 - 3.0 + 4.0))


def test_mix_inverts_the_allocation(quad):
    mixer = Mixer(quad)
    wrench = np.array([[20.0, 0.1, -0.2, 0.03], [25.0, -0.3, 0.0, -0.02]])
    result = mixer.mix(wrench)
    assert not result.saturated.any()
    np.testing.assert_allclose(mixer.wrench(result.forces), wrench, atol=1e-12)


def test_mix_clips_to_ctrlrange_and_counts(quad):
    mixer = Mixer(quad)
    result = mixer.mix(np.array([[100.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [40.0, 7.5, 0.0, 0.0]]))
    assert np.all(result.forces >= 0) and np.all(result.forces <= quad.max_rotor_force)
    assert result.saturated[0].all()
    assert not result.saturated[1].any()
    assert result.saturated[2].sum() == 2  # rotor 2 below 0, rotor 4 above f_max


def test_pure_yaw_input_produces_no_roll_or_pitch_torque(quad):
    act = Actuation(quad)
    wrench = act.body_wrench(np.array([[0.0, 0.0, 0.0, 1.0]]), _states())
    assert wrench[0, 1] == 0.0 and wrench[0, 2] == 0.0
    assert wrench[0, 3] == pytest.approx(quad.inertia[2, 2])
    forces = act.mixer.mix(wrench).forces[0]
    assert forces[0] == pytest.approx(forces[2]) and forces[1] == pytest.approx(forces[3])


def test_normalised_inputs_become_inertia_times_acceleration(quad):
    act = Actuation(quad, coriolis=False)
    wrench = act.body_wrench(np.array([[0.5, -0.25, 3.0, 0.0]]), _states())
    assert wrench[0, 0] == pytest.approx(quad.hover_thrust + 3.0)
    assert wrench[0, 1] == pytest.approx(-0.25 * quad.inertia[0, 0])  # roll: phi_ddot = u_y
    assert wrench[0, 2] == pytest.approx(0.5 * quad.inertia[1, 1])  # pitch: theta_ddot = u_x


def test_coriolis_compensation_is_the_3_17_term_in_body_frame(quad):
    euler, rates = np.array([[0.1, -0.05, 0.3]]), np.array([[0.3, -0.2, 1.0]])
    states = _states(euler=euler, rates=rates)
    plain = Actuation(quad, coriolis=False).body_wrench(np.zeros((1, 4)), states)
    comp = Actuation(quad, coriolis=True).body_wrench(np.zeros((1, 4)), states)
    np.testing.assert_allclose(plain[0, 1:], 0.0)
    nu = rates[0]
    expected = quad.inertia @ euler_to_body_dot(euler, states.euler_rates)[0] + np.cross(nu, quad.inertia @ nu)
    np.testing.assert_allclose(comp[0, 1:], expected, atol=1e-12)
    # at level attitude with a pure yaw rate, the compensation vanishes (no gyroscopic coupling)
    level = _states(rates=np.array([[0.0, 0.0, 1.0]]))
    np.testing.assert_allclose(Actuation(quad).body_wrench(np.zeros((1, 4)), level)[0, 1:], 0.0, atol=1e-12)


def test_w_matrix_round_trip():
    rng = np.random.default_rng(0)
    euler = rng.uniform(-0.4, 0.4, (5, 3))
    rates = rng.normal(size=(5, 3))
    np.testing.assert_allclose(euler_to_body(euler, body_rates_to_euler_rates(euler, rates)), rates, atol=1e-12)
