"""The readings of (4.10)'s initial input, of what (5.4)-(5.5) bound and where, and of cumulative rate bounds:
each against a reference computed here, not by the code it tests."""

import numpy as np
import pytest

from mjdmc.control.avoidance import AvoidanceConfig, Knowledge, RuleContext, avoidance_rule
from mjdmc.control.dmc.config import DmcConfig
from mjdmc.control.messages import Inbox
from mjdmc.control.multiagent.formation import FormationConfig
from mjdmc.control.multiagent.team import build_team
from mjdmc.errors import ConfigError
from mjdmc.plant.quad import load_quad_params
from mjdmc.plant.state import AgentStates
from mjdmc.run import load_scenario, simulate

QUAD = load_quad_params()


def _at_rest(starts: np.ndarray) -> AgentStates:
    n = len(starts)
    euler = np.zeros((n, 3))
    euler[:, 2] = starts[:, 3]
    zeros = np.zeros((n, 3))
    return AgentStates(starts[:, :3].copy(), zeros, euler, zeros.copy(), zeros.copy())


@pytest.mark.parametrize("reading", ["hold", "zero"])
def test_the_initial_input_is_the_hold_input_or_zero(reading):
    """u^-(0) of (4.10): "hold" makes an agent at rest at its start hold it (the first command is the first
    move alone: u_f = -K s cancels K[0] y(0)); "zero" leaves the feedback alone, -K s."""
    starts = np.array([[2.0, 1.0, 0.0, 0.3], [-3.0, -7.0, 0.0, 0.1]])
    team = build_team(starts, [[0, 1], [1, 0]], FormationConfig(radius=7.5), DmcConfig(initial_input=reading), QUAD)
    gains = np.array([team.design.feedback.design.gains[a][0] for a in ("x", "y", "z", "psi")])
    expected = gains * starts if reading == "hold" else np.zeros_like(starts)
    np.testing.assert_array_equal(team.dmc.u_mpc, expected)


def test_the_zero_initial_input_pulls_the_baseline_together_early():
    """On the thesis' linear model the baseline's Q2-Q3 and Q1-Q4 conflicts come at 3-6 s with u^-(0) = 0 (the
    thesis: 0.0573 m and 0.6462 m between 3 and 6 s) and only after 10 s with the hold input."""
    def fly(reading):
        return simulate(load_scenario("thesis/baseline", ["plant=linear", "duration=20",
                                                           f"control.initial_input={reading}"])).metrics
    zero, hold = fly("zero"), fly("hold")
    for pair, depth in (("Q2-3", 0.2), ("Q1-4", 1.0)):
        assert zero["pair_min_distance_m"][pair] <= depth and 3.0 <= zero["pair_min_time_s"][pair] <= 6.0
    assert hold["pair_min_time_s"]["Q2-3"] > 10.0


def _case2_knowledge(free_x: np.ndarray, neighbour_x: float):
    """One agent at x = free_x[0] heading +x with its prediction free_x over the horizon, a neighbour ahead."""
    n_p = len(free_x)
    free = np.zeros((1, 3, n_p))
    free[0, 0] = free_x
    free[0, 2] = 15.0
    inbox = Inbox(np.zeros(1, dtype=int), np.array([1]), np.array([[neighbour_x, 0.0, 15.0]]), np.zeros(1),
                  np.zeros(1))
    return Knowledge(np.array([0]), 0.0, np.array([[free_x[0], 0.0, 15.0]]), np.zeros((1, 3)), free, inbox,
                     np.zeros((0, 3)), np.zeros(0))


@pytest.mark.parametrize("steps", ["horizon", "conflict", "from_conflict"])
def test_case_2_rows_carry_the_steps_the_reading_names(steps):
    n_p = 40
    free_x = 0.5 * np.arange(1, n_p + 1)  # heading +x at 0.5 m per step
    config = AvoidanceConfig(method="case2", distance=7.0, directions=("x", "z"), rows=steps)
    config.validate(2)
    rule = avoidance_rule("case2").factory(config, RuleContext(2, n_p, 0.05, np.zeros((0, 3)), np.zeros(0)))
    rows = rule.rows(_case2_knowledge(free_x, neighbour_x=18.0))
    k1 = next(k for k in range(n_p) if abs(free_x[k] - 18.0) <= 7.0)  # the earliest conflict step (5.3)
    assert len(rows) == 1 and rows.weights[0].tolist() == [1.0, 0.0, 0.0]
    assert rows.upper[0] == free_x[k1] and rows.lower[0] == -np.inf  # Table 5.1 (a): x_max = sigma_1
    first, last = {"horizon": (1, n_p), "conflict": (k1 + 1, k1 + 1), "from_conflict": (k1 + 1, n_p)}[steps]
    assert (rows.first[0], rows.last[0]) == (first, last)


def _captured_rows(bound: str):
    """The x problem's rows of agent 1 (Case 2, direction x) at the first step of a head-on approach: both
    predictions moving towards each other at 1 m/s."""
    starts = np.array([[0.0, 0.0, 15.0, 0.0], [6.0, 0.0, 15.0, 0.0]])
    avoidance = AvoidanceConfig(method="case2", distance=7.0, directions=("x", "x"), bound=bound)
    seen = []
    team = build_team(starts, [[0, 1], [1, 0]], FormationConfig(radius=8.0), DmcConfig(), QUAD, avoidance,
                      problem_hook=lambda group, agents: seen.append(group))
    states = _at_rest(starts)
    team.dmc.predictions.values[:, 0, 1:] += np.array([[1.0], [-1.0]]) * 0.05 * np.arange(1, team.design.n_p + 1)
    free = team.dmc.predictions.values[:, :, 1:].copy()
    team.compute(0.0, states)
    group = next(g for g in seen if 0 in g.agent.tolist() and 0 in g.slot[g.agent == 0].tolist())
    p = int(np.flatnonzero((group.agent == 0) & (group.slot == 0))[0])
    return group.batch.rows.high[p], free[0, 0], starts[0, 0]  # (the correction (4.14) is zero here)


def test_the_moves_bound_reads_5_4_from_the_measured_output():
    """(5.4) G du <= x_max - x_sp + e_x: with e_x the prediction error the rows are x_max - x_hat; with e_x
    the current error x_sp - x_m they are x_max - x_m, the same at every step."""
    high_p, free, x_m = _captured_rows("prediction")
    high_m, _, _ = _captured_rows("moves")
    finite = np.isfinite(high_p)
    assert finite.any()
    x_max = high_p[finite] + free[finite]  # the bound the rule set (constant over the horizon)
    np.testing.assert_allclose(x_max, x_max[0])
    np.testing.assert_allclose(high_m[finite], x_max[0] - x_m)


@pytest.mark.parametrize("mode", ["hard", "barrier"])
def test_cumulative_rate_bounds_bound_the_input_each_move_leaves(mode):
    """rate_bounds = "cumulative": lower <= du(1) + .. + du(q) <= upper for every q (here with the box
    [-1, 1]), against the same QP posed directly on the moves with those sums as rows (qpsolvers, DAQP;
    the barrier mode with a tiny mu tends to it); a setpoint running away makes both moves push the same
    way, so that the per-move box alone would let their sum reach 2."""
    import qpsolvers

    from mjdmc.control.dmc.design import DmcDesign
    from mjdmc.control.dmc.dynamic_matrix import move_suppressed_hessian
    from mjdmc.control.dmc.problems import move_problems
    from mjdmc.control.feedback.state_feedback import StateFeedback, design_feedback
    from mjdmc.control.optimization.kernel import KernelSettings, ProblemSlot, solve_moves

    feedback = StateFeedback(design_feedback(QUAD.mass, QUAD.gravity))
    config = DmcConfig(rate_bounds="cumulative", input_constraint=mode, barrier_weight=1e-9 if mode == "barrier" else 1.0)
    design = DmcDesign.build(config, feedback)
    n_p = design.n_p
    error = np.zeros((1, 4, n_p))
    error[0, 0] = 0.05 * np.arange(1, n_p + 1) ** 1.5
    lower, upper = -np.ones((1, 4)), np.ones((1, 4))
    (group,) = move_problems(design.G_problem, design.hessian, error, np.zeros((1, 4, n_p)), lower, upper, None)
    solution = solve_moves(group.batch, [ProblemSlot("daqp") for _ in range(4)], config.kernel)
    moves = (solution.moves @ design.to_moves.T)[0]  # x axis first
    G = design.G_decision[0]
    H, c = move_suppressed_hessian(G, 1.001), -G.T @ error[0, 0]
    sums = np.array([[1.0, 0.0], [1.0, 1.0]])
    reference = qpsolvers.solve_qp(H, c, G=np.vstack([sums, -sums]), h=np.ones(4), solver="daqp")
    np.testing.assert_allclose(moves, reference, atol=1e-4 if mode == "barrier" else 1e-9)
    per_move = qpsolvers.solve_qp(H, c, lb=-np.ones(2), ub=np.ones(2), solver="daqp")
    assert per_move.sum() > 1.5 and abs(reference.sum()) <= 1.0 + 1e-9


def test_cumulative_bounds_go_with_the_per_axis_problems_only():
    with pytest.raises(ConfigError, match=r"^control.rate_bounds: 'cumulative'.*tilt_limit \(set control.rate_bounds = "
                                          r"\"command\"\)$"):
        DmcConfig(rate_bounds="cumulative", tilt_limit=0.3)
    with pytest.raises(ConfigError, match="^control.rate_bounds: 'cumulative'"):
        build_team(np.array([[0.0, 0, 0, 0], [5.0, 0, 0, 0]]), [[0, 1], [1, 0]], FormationConfig(), DmcConfig(
            rate_bounds="cumulative"), QUAD, AvoidanceConfig(method="separating"))


@pytest.mark.parametrize("key, value", [("bound", "measured"), ("rows", "all")])
def test_a_bad_avoidance_reading_is_one_line_naming_the_key(key, value):
    with pytest.raises(ConfigError, match=f"^avoidance.{key}: expected one of"):
        AvoidanceConfig(method="case2", directions=("x", "x"), **{key: value}).validate(2)


def test_the_softened_share_is_softened_over_constrained_problems():
    m = simulate(load_scenario("thesis/case2", ["plant=linear", "duration=8"])).metrics
    assert m["constrained_problems"] > 0 and m["softened_problems"] <= m["constrained_problems"]
    assert m["softened_share"] == m["softened_problems"] / m["constrained_problems"]
    free = simulate(load_scenario("thesis/baseline", ["plant=linear", "duration=1"])).metrics
    assert free["constrained_problems"] == 0 and free["softened_share"] is None


def test_half_altitude_times():
    from mjdmc.sim.metrics import half_altitude_times

    t = np.arange(5) * 0.5
    z = np.array([[0, 0], [4, 1], [8, 2], [9, 7.6], [9, 8.0]], float)  # slots at 15 m: half is 7.5 m
    position = np.zeros((5, 2, 3))
    position[:, :, 2] = z
    assert half_altitude_times(t, position, np.array([15.0, 15.0])) == [1.0, 1.5]
    assert half_altitude_times(t, position, np.array([15.0, 30.0])) == [1.0, None]


def test_the_compiled_route_flies_the_rows_on_the_moves_and_cumulative_bounds_as_proxqp():
    """Case 2 as the thesis file writes it (rows on the moves), and with cumulative rate bounds: the compiled
    per-axis route against ProxSuite's (the reference), 3 s in MuJoCo with the rows switching on from 0.2 s."""
    from mjdmc.run import load_scenario, simulate

    for extra in ([], ["control.rate_bounds=cumulative"]):
        runs = {solver: simulate(load_scenario("thesis/case2", ["duration=3", f"control.solver={solver}", *extra]))
                for solver in ("proxqp", "compiled")}
        assert runs["proxqp"].trajectory["constraint_active"].any()
        assert runs["proxqp"].metrics["softened_problems"] > 0  # the relaxation LP ran
        gap = np.abs(runs["proxqp"].trajectory["position"] - runs["compiled"].trajectory["position"]).max()
        assert gap < 1e-4, (extra, gap)
