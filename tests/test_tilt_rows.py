"""The DMC's tilt rows (`control.tilt_limit`): the tilt predicted by the closed-loop model, and bounded."""

import numpy as np
import pytest

from mjdmc.control.avoidance.rules import sampled_steps
from mjdmc.control.dmc.config import DmcConfig
from mjdmc.control.dmc.design import DmcDesign
from mjdmc.control.dmc.problems import TiltRows, move_problems
from mjdmc.control.feedback.state_feedback import StateFeedback, design_feedback
from mjdmc.control.feedback.step_response import closed_loop
from mjdmc.control.optimization.kernel import ProblemSlot, solve_moves
from mjdmc.run import load_scenario, simulate

DESIGN = DmcDesign.build(DmcConfig(), StateFeedback(design_feedback(2.0)))


def test_the_tilt_model_is_the_sampled_closed_loop():
    """tilt_hat(k) = F(k) s + h(k) u_mpc + (H du)(k) equals the tilt of s[k+1] = Acl s[k] + Bd v[k] with
    v = u_mpc + du_1 from now and + du_2 from the next step, for the x and y axes."""
    rng = np.random.default_rng(4)
    states = (rng.normal(size=(3, 4)), rng.normal(size=(3, 4)))
    u_mpc, moves = rng.normal(size=(3, 2)), rng.normal(size=(3, 2, 2))
    free = DESIGN.tilt.free_response(states, u_mpc)
    predicted = free + np.einsum("akq,iaq->iak", DESIGN.tilt.G, moves)
    feedback = DESIGN.feedback.design
    for a, axis in enumerate("xy"):
        Acl, Bd = closed_loop(feedback.models[axis], feedback.gains[axis], DESIGN.config.sample_time)
        for i in range(3):
            s = states[a][i].copy()
            for k in range(DESIGN.n_p):
                v = u_mpc[i, a] + moves[i, a, 0] + (moves[i, a, 1] if k >= 1 else 0.0)
                s = Acl @ s + Bd[:, 0] * v
                assert predicted[i, a, k] == pytest.approx(s[2], abs=1e-9)


def _far_target_problems(tilt):
    """One agent at rest asked to move 40 m in x and y at once (the thesis' tracking error)."""
    n_p = DESIGN.n_p
    error = np.zeros((1, 4, n_p))
    error[0, :2] = 40.0 * DESIGN.approach
    free = np.zeros((1, 4, n_p))
    lower, upper = -DESIGN.limits[None].copy(), DESIGN.limits[None].copy()
    return move_problems(DESIGN.G, DESIGN.hessian, error, free, lower, upper, None, tilt)


@pytest.mark.parametrize("limit", [0.1, 0.3])
def test_tilt_rows_keep_the_predicted_tilt_within_the_limit(limit):
    steps = sampled_steps(DESIGN.n_p, 0.2)
    model = DESIGN.tilt.at(steps)
    zero = (np.zeros((1, 4)), np.zeros((1, 4)))
    rows = TiltRows(model.G, model.free_response(zero, np.zeros((1, 2))), limit)

    def predicted_tilt(tilt):
        moves = np.zeros((2, DESIGN.n_u))
        for group in _far_target_problems(tilt):
            solution = solve_moves(group.batch, [ProblemSlot() for _ in range(group.batch.size)], DESIGN.config.kernel)
            agent, axis, axis_moves = group.axis_moves(solution.moves)
            for k, m in zip(axis, axis_moves):
                if k < 2:
                    moves[k] = m
        return np.einsum("akq,aq->ak", model.G, moves), solution

    bounded, _ = predicted_tilt(rows)
    free, _ = predicted_tilt(None)
    assert np.abs(bounded).max() <= limit + 1e-7
    assert np.abs(bounded).max() == pytest.approx(limit, abs=1e-4)  # the bound binds ...
    assert np.abs(free).max() > 1.5 * limit  # ... because without it the move tilts far more


def _x_plus_half_y_rule(low: float, high: float) -> type:
    """A rule class whose one coupled row per agent, on horizon step 1, keeps (x + y / 2)_hat within
    [low, high] [m] of the agent's own x + y / 2 now."""
    from mjdmc.control.avoidance.rules import OutputRows

    class XPlusHalfY:
        wants_predictions = False

        def __init__(self, config, context):
            pass

        def rows(self, knowledge):
            one = np.ones(knowledge.size, dtype=int)
            now = knowledge.position[:, 0] + 0.5 * knowledge.position[:, 1]
            return OutputRows(np.arange(knowledge.size), np.tile([1.0, 0.5, 0.0], (knowledge.size, 1)), one, one,
                              now + low, now + high)

    return XPlusHalfY


def _sprint(extra):
    """One agent sent 25 m away at once (a lead of 100 m: the desired position is the goal)."""
    return load_scenario("thesis/baseline", [
        "name=sprint", "duration=8", "plant=linear", "agents=[{start = [0.0, 0.0, 0.0, 0.0]}]",
        "topology.adjacency=[[0]]", "formation.shape=goals", "formation.goals=[[25.0, 0.0, 5.0]]",
        "formation.lead=100.0", *extra])


def test_the_flown_tilt_on_the_linear_plant_stays_within_the_limit():
    """On the linear plant the DMC's tilt model is exact at the control instants: the flown tilt is
    bounded by the limit (to the kernel's tolerance), and without the rows it is not."""
    bounded = simulate(_sprint(["control.tilt_limit=0.2"])).metrics
    free = simulate(_sprint([])).metrics
    assert bounded["max_abs_pitch_rad"] <= 0.2 + 1e-6 and bounded["softened_problems"] == 0
    assert bounded["max_abs_pitch_rad"] == pytest.approx(0.2, abs=1e-3)
    assert free["max_abs_pitch_rad"] > 0.4


def test_where_rows_conflict_the_tilt_bound_gives_least():
    """A coupled row no move can meet ((x + y / 2)_hat(1) 3 m ahead of the agent's, every step) is softened at
    every step; the relaxation moves the tilt rows by s / TILT_STIFFNESS only, so the flown tilt stays at
    the limit (linear plant, where the tilt model is exact) while the row is relaxed by metres."""
    from mjdmc.control.avoidance import register_avoidance_rule

    register_avoidance_rule("ahead", _x_plus_half_y_rule(3.0, np.inf), replace=True)
    m = simulate(_sprint(["control.tilt_limit=0.2", "avoidance.method=ahead", "duration=4"])).metrics
    assert m["softened_problems"] >= 70  # softened at (nearly) every step
    assert m["max_abs_pitch_rad"] <= 0.2 + 0.005


def test_coupled_rows_from_a_rule_that_declares_none_load_the_compiled_assembly_when_they_come():
    """A rule that says `couples_axes = False` yet returns rows that weigh x and y, its per-axis problems on
    the NumPy route (`control.solver = "proxqp"`): the compiled coupled assembly is loaded at the first
    coupled rows, and the flight is bit for bit the one of the same rule declaring them."""
    from mjdmc.control.avoidance import register_avoidance_rule

    Ahead = _x_plus_half_y_rule(-1.0, 0.2)

    class AheadUndeclared(Ahead):
        couples_axes = False

    flights = {}
    for name, rule in (("ahead_declared", Ahead), ("ahead_undeclared", AheadUndeclared)):
        register_avoidance_rule(name, rule, replace=True)
        flights[name] = simulate(_sprint([f"avoidance.method={name}", "control.solver=proxqp", "duration=1"]))
    declared, undeclared = flights["ahead_declared"], flights["ahead_undeclared"]
    assert declared.metrics["last_constraint_active_s"] is not None
    np.testing.assert_array_equal(undeclared.trajectory["position"], declared.trajectory["position"])
