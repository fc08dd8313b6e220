"""Flights in MuJoCo that prove the plant follows the controller's linear model."""

import numpy as np
import pytest

from mjdmc.control.feedback.hold import PositionHold
from mjdmc.control.feedback.step_response import step_response
from mjdmc.sim.loop import fly

AXIS_INDEX = {"x": 0, "y": 1, "z": 2, "psi": 3}


def output_of(traj, axis):
    i = AXIS_INDEX[axis]
    return traj["position"][:, 0, i] if i < 3 else traj["euler"][:, 0, 2]


def test_quad_rests_level_on_its_landing_gear(make_sim, quad):
    sim = make_sim([(0, 0, 0, 0.3)])
    sim.apply_rotor_forces(np.zeros((1, 4)))
    for _ in range(40):
        sim.advance()
    s = sim.observe()
    assert abs(s.position[0, 2]) < 2e-3
    assert np.all(np.abs(s.euler[0, :2]) < 1e-3)
    assert abs(s.euler[0, 2] - 0.3) < 1e-3


def test_pure_yaw_command_produces_no_roll_or_pitch(make_sim, open_loop, quad):
    sim = make_sim([(0, 0, 2.0, 0.0)])
    traj = fly(sim, open_loop([0.0, 0.0, 0.0, 1.0], hold_z=2.0), 2.0).arrays()
    s = sim.observe()
    assert np.max(np.abs(traj["euler"][:, 0, :2])) < 1e-3
    assert np.all(np.abs(s.euler[0, :2]) < 1e-3)
    assert s.euler[0, 2] == pytest.approx(0.5 * 1.0 * 2.0**2, rel=0.05)  # psi_ddot = u_psi
    assert sim.saturated_rotor_commands == 0


@pytest.mark.parametrize("axis, angle, moves", [("x", 1, (0, +1)), ("y", 0, (1, -1))])
def test_pitch_and_roll_commands_turn_the_body_as_the_linear_model_says(make_sim, open_loop, axis, angle, moves):
    """u_x = theta_ddot with x_ddot = +g theta; u_y = phi_ddot with y_ddot = -g phi."""
    u = np.zeros(4)
    u[AXIS_INDEX[axis]] = 0.5
    sim = make_sim([(0, 0, 3.0, 0.0)])
    fly(sim, open_loop(u, hold_z=3.0), 0.4)
    s = sim.observe()
    assert s.euler[0, angle] == pytest.approx(0.5 * 0.5 * 0.4**2, rel=0.05)
    assert abs(s.euler[0, 1 - angle]) < 1e-6
    moved, sign = moves
    x_expected = sign * 9.81 * 0.5 * 0.4**4 / 24  # fourth integral of a constant
    assert s.position[0, moved] == pytest.approx(x_expected, rel=0.1)


def test_state_feedback_takes_off_to_one_metre_and_holds(make_sim, feedback):
    sim = make_sim([(0.0, 0.0, 0.0, 0.0)])
    traj = fly(sim, PositionHold(feedback, np.array([[0.0, 0.0, 1.0, 0.0]])), 15.0).arrays()
    hold = traj["time"] >= 10.0
    assert np.all(np.abs(traj["position"][hold, 0, 2] - 1.0) < 0.02)
    assert np.all(np.abs(traj["position"][hold, 0, :2]) < 0.02)
    assert np.max(np.abs(traj["euler"][:, 0, :2])) < 0.01
    assert traj["position"][0, 0, 2] == pytest.approx(0.0, abs=2e-3)  # started on the ground


@pytest.mark.parametrize("axis, step, yaw", [("x", 0.5, 0.0), ("y", 0.5, 0.0), ("z", 0.5, 0.0),
                                              ("psi", 0.2, 0.0), ("x", 0.5, 0.5), ("y", 0.5, 0.5)])
def test_small_steps_match_the_linear_closed_loop_step_response(make_sim, feedback, axis, step, yaw):
    sim = make_sim([(0.0, 0.0, 2.0, yaw)])
    target = np.array([[0.0, 0.0, 2.0, yaw]])
    controller = PositionHold(feedback, target)
    fly(sim, controller, 1.0)
    i = AXIS_INDEX[axis]
    controller.targets = target.copy()
    controller.targets[0, i] += step
    traj = fly(sim, controller, 12.0).arrays()
    out = output_of(traj, axis) - target[0, i]
    g = step_response(feedback.design.models[axis], feedback.design.gains[axis], 0.05, len(out))
    predicted = np.concatenate([[0.0], g[:-1]]) * feedback.output_gain[i] * step
    assert np.max(np.abs(out - predicted)) < 0.05 * step
    assert out[-1] > 0.9 * step  # the step really happened


@pytest.mark.parametrize("coriolis", [True, False])
def test_coriolis_compensation_keeps_euler_rates_constant(make_sim, open_loop, coriolis):
    """(3.17): with tau = C eta_dot + J tau_bar and tau_bar = 0, eta_ddot = 0 in MuJoCo."""
    sim = make_sim([(0.0, 0.0, 5.0, 0.0)], coriolis=coriolis)
    rates = np.array([0.2, -0.3, 1.5])  # body rates p, q, r [rad/s]
    sim.scene.data.qvel[sim.scene.qvel_adr[0] + 3: sim.scene.qvel_adr[0] + 6] = rates
    import mujoco
    mujoco.mj_forward(sim.scene.model, sim.scene.data)
    start = sim.observe().euler_rates[0]
    fly(sim, open_loop([0.0, 0.0, 0.0, 0.0]), 0.5)
    drift = np.max(np.abs(sim.observe().euler_rates[0] - start))
    if coriolis:
        assert drift < 0.02
    else:
        assert drift > 0.05


def test_unstable_physics_stops_the_run_with_a_clear_error():
    import pytest

    from mjdmc.errors import SimulationError
    from mjdmc.plant.scene import SceneConfig, build_scene
    from mjdmc.sim.stepping import Simulation

    sim = Simulation(build_scene(SceneConfig(starts=((0.0, 0.0, 0.0, 0.0),))))
    sim.scene.data.qvel[:] = 1e30  # MuJoCo flags the accelerations and resets the state
    with pytest.raises(SimulationError, match="physics unstable .*mjWARN_BADQVEL"):
        sim.advance()


def test_an_override_of_a_controller_that_returns_integers_keeps_its_fractions():
    """The caller's inputs for the agents it commands are written into a float copy of the controller's: a
    controller that answers with integers (a plug-in's zeros) neither truncates them nor sees its own array
    changed."""
    from types import SimpleNamespace

    from mjdmc.sim.loop import Override, control_step

    answer = np.zeros((2, 4), dtype=int)

    class Integers:
        def compute(self, time, states):
            return answer

    applied = []
    sim = SimpleNamespace(time=0.0, apply=lambda u, seen: applied.append(u) or SimpleNamespace(
        forces=np.zeros((2, 4)), saturated=np.zeros(2, dtype=bool)))
    override = Override(agents=np.array([1]), inputs=np.array([[0.25, -0.5, 1.75, 0.1]]))
    record = control_step(sim, Integers(), None, None, override)
    np.testing.assert_array_equal(applied[0][1], [0.25, -0.5, 1.75, 0.1])
    np.testing.assert_array_equal(record.inputs[1], [0.25, -0.5, 1.75, 0.1])
    assert not answer.any()


def test_with_sensing_the_controller_reads_the_estimate_at_each_steps_time_and_the_log_the_true_state(make_sim):
    """`fly(..., sensing=...)`: a source that reports every agent 1 m higher than it is, and records when it
    was asked; the controller sees the reported altitudes at the control instants, the trajectory and
    `on_step` the plant's own."""
    from dataclasses import replace

    sim = make_sim([(0.0, 0.0, 0.0, 0.0)])
    asked, seen_z, logged_z = [], [], []

    class OneMetreHigh:
        def estimate(self, time, states):
            asked.append(time)
            return replace(states, position=states.position + [0.0, 0.0, 1.0])

    class Still:
        def compute(self, time, states):
            seen_z.append(float(states.position[0, 2]))
            return np.zeros((1, 4))

    traj = fly(sim, Still(), 0.2, on_step=lambda t, s, u: logged_z.append(float(s.position[0, 2])),
               sensing=OneMetreHigh()).arrays()
    np.testing.assert_allclose(asked, traj["time"], rtol=0, atol=1e-12)
    assert len(asked) == 4 and asked[0] == 0.0
    np.testing.assert_allclose(seen_z, traj["position"][:, 0, 2] + 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(logged_z, traj["position"][:, 0, 2], rtol=0, atol=1e-12)


def test_an_override_with_rotor_forces_holds_them_on_the_plant_with_its_count_of_commands_out_of_range():
    """A caller's rotor forces for agent 2 replace the mixer's in what the plant is given, with the caller's
    out-of-range commands counted in place of the mixer's saturated ones for that agent."""
    from types import SimpleNamespace

    from mjdmc.sim.loop import Override, control_step

    class Hover:
        def compute(self, time, states):
            return np.zeros((2, 4))

    mixed = np.full((2, 4), 4.9)
    held = []
    saturated = np.array([[True, False, False, False], [True, True, True, False]])  # the mixer's: 1 and 3
    sim = SimpleNamespace(time=0.0, apply=lambda u, seen: SimpleNamespace(forces=mixed, saturated=saturated),
                          apply_rotor_forces=lambda forces, extra: held.append((forces.copy(), extra)))
    mine = np.array([[1.0, 2.0, 3.0, 30.0]])
    override = Override(agents=np.array([1]), inputs=np.zeros((1, 4)), rotor_forces=mine, out_of_range=1)
    record = control_step(sim, Hover(), None, None, override)
    (forces, extra), = held
    np.testing.assert_array_equal(forces, [[4.9] * 4, [1.0, 2.0, 3.0, 30.0]])
    assert extra == 1 - 3  # the caller's one command out of range in place of the mixer's three of agent 2
    np.testing.assert_array_equal(record.rotor_forces, forces)
    assert np.all(mixed == 4.9)  # the mixer's array is left alone
