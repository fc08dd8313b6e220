import numpy as np
import pytest

from mjdmc.plant.actuation import Actuation, euler_to_body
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


def _euler_to_quat(euler: np.ndarray) -> np.ndarray:
    """Z-Y-X Euler angles -> MuJoCo quaternion (w, x, y, z), composed by MuJoCo itself."""
    import mujoco

    q, tmp = np.zeros(4), np.zeros(4)
    qz, qy, qx = np.zeros(4), np.zeros(4), np.zeros(4)
    mujoco.mju_axisAngle2Quat(qz, np.array([0.0, 0.0, 1.0]), euler[2])
    mujoco.mju_axisAngle2Quat(qy, np.array([0.0, 1.0, 0.0]), euler[1])
    mujoco.mju_axisAngle2Quat(qx, np.array([1.0, 0.0, 0.0]), euler[0])
    mujoco.mju_mulQuat(tmp, qz, qy)
    mujoco.mju_mulQuat(q, tmp, qx)
    return q


def _euler_accelerations_in_mujoco(quad_inputs: np.ndarray, euler: np.ndarray, body_rates: np.ndarray,
                                   coriolis: bool) -> tuple[np.ndarray, np.ndarray]:
    """One quad in MuJoCo at attitude `euler`, spinning at `body_rates`, driven by the rotor forces the
    actuation computes for `quad_inputs`: (measured, commanded) Euler accelerations [rad/s^2].

    Measured: finite difference over one MuJoCo step of h = 1e-6 s of the Euler rates that MuJoCo's
    own body rates give ((3.7), `StateReader`); commanded: (phi_ddot, theta_ddot) of the tilt inputs
    (`heading_accelerations`) and psi_ddot = u_psi."""
    import mujoco

    from mjdmc.plant.rotors import ThrustAxes
    from mjdmc.plant.scene import SceneConfig, build_scene
    from mjdmc.plant.state import StateReader
    from mjdmc.plant.tilt import heading_accelerations

    h = 1e-6
    scene = build_scene(SceneConfig(starts=((0.0, 0.0, 5.0, 0.0),), timestep=h))
    model, data = scene.model, scene.data
    a, v = scene.qpos_adr[0], scene.qvel_adr[0]
    data.qpos[a + 3:a + 7] = _euler_to_quat(euler)
    data.qvel[v + 3:v + 6] = body_rates  # a free joint's angular velocity is in the body frame
    mujoco.mj_forward(model, data)
    reader = StateReader(scene)
    before = reader.read()
    mix = Actuation(scene.quad, coriolis=coriolis).rotor_forces(quad_inputs, before)
    assert not mix.saturated.any()
    data.ctrl[scene.actuator_ids.reshape(-1)] = mix.forces.reshape(-1)
    ThrustAxes(scene).update()  # the thrust along the tilted body's z axis (mjdmc.plant.rotors)
    mujoco.mj_step(model, data)
    measured = (reader.read().euler_rates - before.euler_rates)[0] / h
    phi_ddot, theta_ddot = heading_accelerations(quad_inputs[:, 0], quad_inputs[:, 1], before.euler[:, 2])
    return measured, np.array([phi_ddot[0], theta_ddot[0], quad_inputs[0, 3]])


def test_commanded_euler_accelerations_are_what_mujoco_does_with_the_coriolis_term():
    """(3.17) with tau = I (W eta_ddot + W_dot eta_dot) + nu x I nu: MuJoCo's rigid body, spinning and
    tilted, accelerates its Euler angles exactly as commanded (to the finite difference's O(h)); without
    the W_dot and gyroscopic terms it does not, by far more than that tolerance."""
    rng = np.random.default_rng(0)
    for _ in range(5):
        euler, rates = rng.uniform(-0.4, 0.4, 3), rng.uniform(-1.5, 1.5, 3)
        u = np.array([[rng.uniform(-3, 3), rng.uniform(-3, 3), 0.0, rng.uniform(-2, 2)]])
        measured, commanded = _euler_accelerations_in_mujoco(u, euler, rates, coriolis=True)
        np.testing.assert_allclose(measured, commanded, rtol=0, atol=1e-4)
        measured, commanded = _euler_accelerations_in_mujoco(u, euler, rates, coriolis=False)
        assert np.abs(measured - commanded).max() > 0.05


def test_the_actuation_compensates_the_coriolis_terms_unless_told_not_to(quad):
    """By default the body wrench carries (3.17)'s W_dot eta_dot and nu x I nu (the test above shows MuJoCo
    needs them): on a tilted, spinning quad it is the explicit `coriolis=True` one, and the torques differ
    without the terms by nu x I nu + I W_dot eta_dot."""
    from mjdmc.plant.actuation import euler_to_body_dot

    states = _states(euler=[0.2, -0.3, 0.4], rates=[0.8, -1.1, 0.6])
    u = np.array([[1.0, -2.0, 0.5, 0.3]])
    default = Actuation(quad).body_wrench(u, states)
    np.testing.assert_array_equal(default, Actuation(quad, coriolis=True).body_wrench(u, states))
    plain = Actuation(quad, coriolis=False).body_wrench(u, states)
    nu, inertia = states.body_rates[0], quad.inertia
    terms = inertia @ euler_to_body_dot(states.euler, states.euler_rates)[0] + np.cross(nu, inertia @ nu)
    np.testing.assert_allclose(default[0, 1:] - plain[0, 1:], terms, rtol=1e-12, atol=1e-12)
    assert np.abs(terms).max() > 0.01


def test_level_attitude_with_a_pure_yaw_rate_needs_no_compensation(quad):
    level = _states(rates=np.array([[0.0, 0.0, 1.0]]))
    np.testing.assert_allclose(Actuation(quad).body_wrench(np.zeros((1, 4)), level)[0, 1:], 0.0, atol=1e-12)


def test_w_matrix_round_trip():
    rng = np.random.default_rng(0)
    euler = rng.uniform(-0.4, 0.4, (5, 3))
    rates = rng.normal(size=(5, 3))
    np.testing.assert_allclose(euler_to_body(euler, body_rates_to_euler_rates(euler, rates)), rates, atol=1e-12)


def test_a_clipped_mix_reports_the_forces_it_was_asked_for(quad):
    """`requested` is the unclipped allocation: the wrench it gives back is the wrench asked for."""
    mixer = Mixer(quad)
    wrench = np.array([[100.0, 0.0, 0.0, 0.0], [40.0, 7.5, 0.0, 0.0]])
    result = mixer.mix(wrench)
    assert result.saturated.any()
    np.testing.assert_allclose(mixer.wrench(result.requested), wrench, atol=1e-9)
    np.testing.assert_array_equal(result.saturated, result.forces != result.requested)


def test_the_attitude_first_mixer_keeps_the_torques_and_moves_the_thrust(quad):
    """Low thrust with a large pitch torque: clipping loses the torque, attitude first keeps it exactly
    with the nearest thrust at which every force fits; where nothing saturates both mixers agree."""
    clip, first = Mixer(quad, "clip"), Mixer(quad, "attitude")
    f_max = quad.max_rotor_force
    low_thrust = np.array([[0.5, 0.0, 1.5, 0.02], [58.0, 0.4, -0.9, 0.0]])  # near 0 N; near 4 f_max
    kept = first.mix(low_thrust)
    assert np.all(kept.forces >= 0) and np.all(kept.forces <= f_max)
    np.testing.assert_allclose(first.wrench(kept.forces)[:, 1:], low_thrust[:, 1:], rtol=0, atol=1e-12)
    assert kept.saturated.any(axis=1).all()
    # the nearest feasible thrust: one rotor at 0 (row 0) or at f_max (row 1)
    assert kept.forces[0].min() == pytest.approx(0.0, abs=1e-12)
    assert kept.forces[1].max() == pytest.approx(f_max, abs=1e-12)
    clipped = clip.mix(low_thrust)
    assert np.abs(clip.wrench(clipped.forces)[0, 2] - low_thrust[0, 2]) > 0.5  # the torque lost
    fits = np.array([[20.0, 0.1, -0.2, 0.03]])
    assert first.mix(fits).forces.tobytes() == clip.mix(fits).forces.tobytes()


def test_the_attitude_first_mixer_scales_torques_that_cannot_fit_keeping_their_direction(quad):
    first = Mixer(quad, "attitude")
    f_max = quad.max_rotor_force
    wrench = np.array([[20.0, 6.0, -3.0, 0.0]])  # l (f4 - f2) = 6 N m needs a 20 N spread > f_max
    result = first.mix(wrench)
    assert np.all(result.forces >= -1e-12) and np.all(result.forces <= f_max + 1e-12)
    torque = first.wrench(result.forces)[0, 1:]
    assert np.ptp(result.forces) == pytest.approx(f_max)
    np.testing.assert_allclose(torque / np.linalg.norm(torque), wrench[0, 1:] / np.linalg.norm(wrench[0, 1:]),
                               atol=1e-12)


def test_the_mixer_mode_is_checked(quad):
    from mjdmc.errors import ConfigError

    with pytest.raises(ConfigError, match=r"^physics.mixer: expected one of \['clip', 'attitude'\], got 'tilt'$"):
        Mixer(quad, "tilt")


@pytest.mark.parametrize("mixer, keeps_torque", [("clip", False), ("attitude", True)])
def test_in_mujoco_a_pitch_command_at_low_thrust_pitches_only_with_attitude_first(make_sim, mixer, keeps_torque):
    """A hovering quad told to pitch at 6 rad/s^2 while cutting thrust to near zero (what the
    separating rule's swaps command when an agent dives): MuJoCo's pitch acceleration over one control
    period is the commanded one with attitude first, and about half of it with each rotor clipped (the
    rotor that should slow down cannot go below 0 N: measured 3.2 rad/s^2)."""
    sim = make_sim([(0.0, 0.0, 5.0, 0.0)], mixer=mixer)
    before = sim.observe()
    u = np.array([[6.0, 0.0, -19.5, 0.0]])  # u_x = pitch input [rad/s^2]; T = mg - 19.5 N (about 0.1 N)
    sim.apply(u, before)
    sim.advance()
    after = sim.observe()
    theta_ddot = (after.euler_rates[0, 1] - before.euler_rates[0, 1]) / sim.control_period
    if keeps_torque:
        assert theta_ddot == pytest.approx(6.0, rel=0.02)
    else:
        assert 0.0 < theta_ddot < 0.6 * 6.0


def test_the_scenario_key_reaches_the_plant_and_bad_values_are_refused():
    from mjdmc.errors import ConfigError
    from mjdmc.run import simulate
    from mjdmc.scenario import load_scenario

    for plant in ("mujoco", "linear"):
        scenario = load_scenario("thesis/case2", ['physics.mixer="attitude"', "duration=0.1", f'plant="{plant}"'])
        assert scenario.mixer == "attitude"
        assert simulate(scenario).simulation.actuation.mixer.mode == "attitude"
    assert load_scenario("thesis/case2").mixer == "clip"
    with pytest.raises(ConfigError, match=r"^physics.mixer: expected one of \['clip', 'attitude'\], got 'x'$"):
        load_scenario("thesis/case2", ['physics.mixer="x"'])
    with pytest.raises(ConfigError, match=r"^physics.mixer: expected a string"):
        load_scenario("thesis/case2", ["physics.mixer=1"])


def test_attitude_first_leaves_a_quad_whose_forces_fit_alone_whatever_the_others_do(quad):
    first = Mixer(quad, "attitude")
    # the second: forces from about 0 to 15 N, where (f - mean) + mean is not f in floating point
    fits = np.array([[20.0, 0.1, -0.2, 0.03], [22.74831826, 2.97367876, 2.80338159, 0.0644503]])
    alone = first.mix(fits)
    mixed = first.mix(np.vstack([fits, [[0.5, 0.0, 1.5, 0.02]]]))  # a third quad diving with a pitch torque
    assert mixed.forces[:2].tobytes() == alone.forces.tobytes() == (fits @ first._inverse_t).tobytes()
    assert not mixed.saturated[:2].any() and mixed.saturated[2].any()


def test_the_attitude_first_mixer_mixes_each_quad_alone_in_a_batch(quad):
    """Two saturated quads with different torque demands: each one's forces in the batch are its forces mixed
    alone (the collective's range is per quad, never the batch's)."""
    mixer = Mixer(quad, "attitude")
    f = quad.max_rotor_force
    requested = np.array([[-0.2 * f, 0.3 * f, 0.4 * f, 0.5 * f], [0.9 * f, 1.1 * f, 0.95 * f, 0.2 * f]])
    wrench = requested @ mixer.allocation.T
    together = mixer.mix(wrench).forces
    for k in range(2):
        np.testing.assert_allclose(together[k], mixer.mix(wrench[k:k + 1]).forces[0], atol=1e-12)
    assert np.all((together >= 0) & (together <= f))
