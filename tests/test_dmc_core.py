from types import SimpleNamespace

import numpy as np
import pytest

from mjdmc.control.dmc.config import DmcConfig
from mjdmc.control.dmc.dynamic_matrix import AxisDmcModel, dynamic_matrix
from mjdmc.control.dmc.prediction import FreeResponses
from mjdmc.control.feedback.step_response import closed_loop, step_response
from mjdmc.control.multiagent.consensus import consensus_update, has_spanning_tree, validate_adjacency
from mjdmc.control.multiagent.formation import altitudes, relative_offsets, ring_offsets
from mjdmc.control.optimization.kernel import KernelSettings, ProblemSlot, solve_moves
from mjdmc.control.optimization.problem import MoveBatch, Rows
from mjdmc.errors import ConfigError
from mjdmc.apps.studies import FIVE_A, FIVE_B, RING, SPANNING_TREE, STRONGLY_CONNECTED


class MoveOptimizer:
    """One axis problem through the kernel (a batch of one), as the DMC poses it."""

    def __init__(self, model, mode="barrier", barrier_weight=1.0):
        self.model, self.settings, self.slot = model, KernelSettings(mode, barrier_weight), ProblemSlot()

    def solve(self, error, lower, upper, low=None, high=None):
        m = self.model
        one = np.ones((1, m.n_u))
        rows = None if low is None else Rows(m.G[None], np.asarray(low)[None], np.asarray(high)[None])
        batch = MoveBatch(m.hessian[None], -(m.G.T @ error)[None], lower * one, upper * one, rows)
        solution = solve_moves(batch, [self.slot], self.settings)
        return SimpleNamespace(moves=solution.moves[0], status=solution.status[0], qp_calls=solution.qp_calls[0],
                               relaxation=solution.relaxation[0])

TOPOLOGIES = {"ring": RING, "strongly_connected": STRONGLY_CONNECTED, "spanning_tree": SPANNING_TREE,
              "5a": FIVE_A, "5b": FIVE_B}


@pytest.fixture(scope="module")
def x_axis(feedback):
    design = feedback.design
    return design.models["x"], design.gains["x"], step_response(design.models["x"], design.gains["x"], 0.05, 180)


def test_dynamic_matrix_is_lower_triangular_toeplitz_of_the_step_response(x_axis):
    _, _, g = x_axis
    G = dynamic_matrix(g, 3)
    assert G.shape == (180, 3)
    for k in range(180):
        for q in range(3):
            assert G[k, q] == (g[k - q] if k >= q else 0.0)


def test_ring_offsets_reproduce_the_chapter_2_example():
    r = ring_offsets(6, 10.0)
    printed = [(0, 0), (-5, 8.6), (-15, 8.6), (-20, 0), (-15, -8.6), (-5, -8.6)]
    # the thesis prints 10 sin 60 deg = 8.660 as 8.6
    np.testing.assert_allclose(r, printed, atol=0.07)
    np.testing.assert_allclose(np.abs(r[1, 1]), 10 * np.sin(np.pi / 3), atol=1e-12)
    rel = relative_offsets(r)
    np.testing.assert_allclose(rel[1, 3], r[3] - r[1])  # x_r,ij = r_j1 - r_i1 (2.12)


def test_altitudes_and_their_validation():
    np.testing.assert_allclose(altitudes(4, 15.0, 2.0), [15, 17, 19, 21])
    with pytest.raises(ConfigError, match="formation.altitude"):
        altitudes(4, -1.0)
    with pytest.raises(ConfigError, match="formation.radius"):
        ring_offsets(4, 0.0)


def test_first_move_equals_the_analytic_4_9_solution_with_barrier_weight_zero(x_axis):
    _, _, g = x_axis
    model = AxisDmcModel.build(g, 2, 1.001)
    G = model.G
    R = 0.001 * np.diag(np.diag(G.T @ G))  # lambda multiplies the diagonal of G^T G
    rng = np.random.default_rng(1)
    for _ in range(5):
        e = rng.normal(scale=2.0, size=180)
        analytic = np.linalg.solve(G.T @ G + R, G.T @ e)
        moves = MoveOptimizer(model, "barrier", barrier_weight=0.0).solve(e, -12.0, 12.0).moves
        assert moves[0] == pytest.approx(analytic[0], abs=1e-6)


def test_barrier_solution_is_strictly_inside_the_bounds_and_stationary(x_axis):
    _, _, g = x_axis
    model = AxisDmcModel.build(g, 2, 1.001)
    e = np.full(180, 50.0)  # would need moves far beyond the bounds
    lower, upper = -0.5, 0.3
    sol = MoveOptimizer(model, "barrier", barrier_weight=1.0).solve(e, lower, upper)
    x = sol.moves
    assert np.all(x > lower) and np.all(x < upper)
    grad = model.hessian @ x - model.G.T @ e + 1.0 * (1 / (upper - x) - 1 / (x - lower))
    assert np.max(np.abs(grad)) < 1e-4 * np.max(np.abs(model.G.T @ e))
    assert sol.qp_calls == 0 and sol.status == "optimal"


def test_hard_bounds_mode_is_a_box_qp(x_axis):
    _, _, g = x_axis
    model = AxisDmcModel.build(g, 1, 1.001)
    e = np.full(180, 50.0)
    sol = MoveOptimizer(model, "hard").solve(e, -0.5, 0.3)
    assert sol.moves[0] == pytest.approx(0.3, abs=1e-6)  # 1-D: the clipped unconstrained optimum
    assert sol.qp_calls == 1
    inside = MoveOptimizer(model, "hard").solve(np.full(180, 0.01), -0.5, 0.3)
    assert inside.moves[0] == pytest.approx(model.unconstrained_moves(np.full(180, 0.01))[0], abs=1e-6)


@pytest.mark.parametrize("mode", ["barrier", "hard"])
def test_output_constraints_are_hard_and_infeasible_ones_are_softened(x_axis, mode):
    _, _, g = x_axis
    model = AxisDmcModel.build(g, 2, 1.001)
    e = np.full(180, 5.0)
    G = model.G
    free_rise = np.max(G[:60] @ MoveOptimizer(model, mode).solve(e, -1.0, 1.0).moves)
    low, high = np.full(180, -np.inf), np.full(180, np.inf)
    high[:60] = 0.5 * free_rise  # the predicted rise over the first 3 s limited to half of what it would be
    sol = MoveOptimizer(model, mode).solve(e, -1.0, 1.0, low, high)
    assert sol.status == "optimal" and sol.qp_calls >= 1
    assert np.all(G[:60] @ sol.moves <= high[:60] + 1e-6)
    assert np.max(G[:60] @ sol.moves) > 0.99 * high[0]  # the constraint is active, not vacuous
    # a rise >= 20 m by step 10 cannot be met with moves within [-1, 1]: the least relaxation
    # is 20 m minus the largest reachable rise, G[9] @ (1, 1)
    low, high = np.full(180, -np.inf), np.full(180, np.inf)
    low[9] = 20.0
    infeasible = MoveOptimizer(model, mode).solve(e, -1.0, 1.0, low, high)
    assert infeasible.status == "softened"
    reachable = model.G[9] @ np.ones(2)
    bound = 1.0 if mode == "hard" else 1.0 - 1e-3 * 2.0  # the barrier's phase 1 keeps 0.1 % inside
    assert infeasible.relaxation == pytest.approx(20.0 - model.G[9] @ np.full(2, bound), rel=1e-4)
    assert model.G[9] @ infeasible.moves >= 20.0 - infeasible.relaxation - 1e-6
    assert np.all(np.abs(infeasible.moves) <= 1.0) and reachable < 20.0


def test_bad_dmc_configuration_is_rejected():
    with pytest.raises(ConfigError, match="control.solver: expected one of the installed"):
        DmcConfig(solver="no_such_solver")
    with pytest.raises(ConfigError, match="control.move_suppression"):
        AxisDmcModel.build(np.ones(3), 1, 0.5)
    with pytest.raises(ConfigError, match="control.control_horizon"):
        DmcConfig(control_horizon=0)
    with pytest.raises(ConfigError, match="control.setpoint_filter"):
        DmcConfig(setpoint_filter=1.0)
    with pytest.raises(ConfigError, match="control.barrier_weight"):
        DmcConfig(barrier_weight=-1.0)
    with pytest.raises(ConfigError, match="^control.consensus: expected one of"):
        DmcConfig(consensus="mean")
    with pytest.raises(ConfigError, match="control.move_suppression: expected a number or a table"):
        DmcConfig(move_suppression={"x": 1.1})


def test_prediction_is_exact_on_the_linear_plant(x_axis):
    """(4.13)-(4.14) with the exact model: the one-step prediction has no error."""
    model, k, g = x_axis
    Acl, Bd = closed_loop(model, k, 0.05)
    s = np.zeros((4, 1))
    v = 0.0
    pred = FreeResponses(np.stack([g] * 4), np.zeros((1, 4)))
    one = np.array([0])
    rng = np.random.default_rng(2)
    for _ in range(100):
        assert np.abs(pred.correct(one, np.full((1, 4), s[0, 0]))).max() < 1e-9
        move = rng.normal(scale=0.1)
        v += move
        pred.apply(one, np.full((1, 4), move))
        pred.shift(one)
        s = Acl @ s + Bd * v


def test_topologies_without_a_spanning_tree_are_rejected():
    two_pairs = [[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]]
    assert not has_spanning_tree(np.array(two_pairs))
    with pytest.raises(ConfigError, match="no directed spanning tree"):
        validate_adjacency(two_pairs, 4)
    with pytest.raises(ConfigError, match="expected a square matrix"):
        validate_adjacency([[0, 1, 0], [1, 0, 1]], 2)
    with pytest.raises(ConfigError, match="expected 4x4 for 4 agents"):
        validate_adjacency([[0, 1], [1, 0]], 4)
    with pytest.raises(ConfigError, match="self edges"):
        validate_adjacency([[1, 1], [1, 0]], 2)
    for adjacency in TOPOLOGIES.values():
        assert has_spanning_tree(np.array(adjacency))


def test_spanning_tree_search_agrees_with_reachability_on_random_graphs_and_long_chains():
    """A directed spanning tree exists iff some agent reaches every other one along j -> i (i hears j)."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        n = int(rng.integers(1, 9))
        a = (rng.random((n, n)) < rng.uniform(0.05, 0.5)).astype(int)
        np.fill_diagonal(a, 0)
        reach = np.eye(n, dtype=bool) | a.T.astype(bool)  # reach[j, i]: j's information reaches i
        for k in range(n):  # Warshall's transitive closure
            reach |= reach[:, [k]] & reach[[k], :]
        assert has_spanning_tree(a) == bool(reach.all(axis=1).any()), a
    n = 512
    chain = np.zeros((n, n), dtype=int)
    chain[np.arange(n - 1), np.arange(1, n)] = 1  # i hears i + 1: the root is the last agent
    assert has_spanning_tree(chain)
    chain[0, 1] = 0  # the first agent hears nobody: two roots
    assert not has_spanning_tree(chain)


def _formation_error(x, offsets):
    return np.max(np.abs((x - x.mean(0)) - (offsets - offsets.mean(0))))


@pytest.mark.parametrize("name", TOPOLOGIES)
def test_information_states_converge_for_every_topology(name):
    """Reading (a) of (4.3): xi_i <- xi_i + delta sum_j a_ij (xi_j - xi_i - r_ij)."""
    a = np.array(TOPOLOGIES[name], dtype=float)
    n = len(a)
    offsets = ring_offsets(n, 7.5)
    rel = relative_offsets(offsets)
    xi = np.random.default_rng(3).uniform(-10, 10, (n, 2))
    receiver, sender = np.nonzero(a)
    for _ in range(int(300 / 0.05)):
        xi = consensus_update("information_state", xi, xi[sender], receiver, rel[receiver, sender], a.sum(1), 0.05)
    assert _formation_error(xi, offsets) < 1e-6


@pytest.mark.parametrize("reading", ["euler_step", "normalised"])
@pytest.mark.parametrize("name", TOPOLOGIES)
def test_desired_position_readings_converge_for_every_topology(name, reading):
    """Agents that track their desired positions with a first-order lag (5 % of the way per step,
    a 1 s time constant) reach the formation; a root stays put."""
    a = np.array(TOPOLOGIES[name], dtype=float)
    n = len(a)
    offsets = ring_offsets(n, 7.5)
    rel = relative_offsets(offsets)
    start = np.random.default_rng(4).uniform(-10, 10, (n, 2))
    x = start.copy()
    receiver, sender = np.nonzero(a)
    for _ in range(20000):
        desired = consensus_update(reading, x, x[sender], receiver, rel[receiver, sender], a.sum(1), 0.05)
        x = x + 0.05 * (desired - x)
    assert _formation_error(x, offsets) < 1e-6
    for root in np.flatnonzero(a.sum(1) == 0):
        np.testing.assert_allclose(x[root], start[root])


def test_correction_starts_the_prediction_at_the_measurement():
    """(4.14) with a measured offset: the corrected prediction of each stepped agent starts at its
    measurement and keeps its shape (the whole vector moves by the error); other agents are untouched."""
    rng = np.random.default_rng(5)
    pred = FreeResponses(np.ones((4, 6)), np.zeros((3, 4)))
    pred.values[:] = rng.normal(size=pred.values.shape)
    before = pred.values.copy()
    agents = np.array([0, 2])
    measured = rng.normal(size=(2, 4))
    error = pred.correct(agents, measured)
    np.testing.assert_allclose(error, measured - before[agents, :, 0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(pred.values[agents, :, 0], measured, rtol=0, atol=1e-15)
    np.testing.assert_allclose(pred.values[agents] - before[agents], np.repeat(error[:, :, None], 7, axis=2),
                               rtol=0, atol=1e-14)
    np.testing.assert_array_equal(pred.values[1], before[1])


class Disturbed:
    """A team whose commands reach the plant with a constant input disturbance added."""

    def __init__(self, team, disturbance: np.ndarray):
        self.team, self.disturbance = team, disturbance

    def compute(self, time: float, states) -> np.ndarray:
        return self.team.compute(time, states) + self.disturbance

    def telemetry(self):
        return self.team.telemetry()


def test_a_constant_input_disturbance_is_rejected_on_the_linear_plant():
    """The correction (4.14) is the DMC's integral action: an agent holding its start under a constant
    input disturbance on every axis returns to it (without the correction it settles metres away)."""
    from pathlib import Path

    from mjdmc.control.multiagent.team import build_team
    from mjdmc.plant.quad import load_quad_params
    from mjdmc.run import load_scenario, simulate

    scenario = load_scenario(Path(__file__).parent / "data" / "hover.toml")
    team = build_team(np.array(scenario.starts), np.array(scenario.adjacency), scenario.formation,
                      scenario.control, load_quad_params())
    result = simulate(scenario, controller=Disturbed(team, np.array([[0.3, -0.3, 2.0, 0.2]])))
    traj = result.trajectory
    error = np.column_stack([traj["position"][:, 0] - scenario.starts[0][:3], traj["euler"][:, 0, 2]])
    assert np.abs(error[len(error) // 4]).max() > 0.2  # the disturbance did push the agent off
    np.testing.assert_allclose(error[-1], 0.0, rtol=0, atol=5e-3)


def test_barrier_weight_zero_with_output_rows_is_the_qp_under_the_rows(x_axis):
    """mu = 0: no box, the QP under the rows only; its optimum equals the hard-bounds QP's with a box too
    wide to matter, and it sits on the constraint."""
    _, _, g = x_axis
    model = AxisDmcModel.build(g, 2, 1.001)
    e = np.full(180, 5.0)
    unconstrained = model.unconstrained_moves(e)
    low, high = np.full(180, -np.inf), np.full(180, np.inf)
    high[:60] = 0.5 * np.max(model.G[:60] @ unconstrained)
    sol = MoveOptimizer(model, "barrier", barrier_weight=0.0).solve(e, -1.0, 1.0, low, high)
    assert sol.qp_calls == 1 and sol.status == "optimal"
    assert np.max(model.G[:60] @ sol.moves) == pytest.approx(high[0], abs=1e-6)
    wide = MoveOptimizer(model, "hard").solve(e, -1e3, 1e3, low, high)
    np.testing.assert_allclose(sol.moves, wide.moves, rtol=0, atol=1e-6)
    assert np.abs(unconstrained).max() > 1.0  # outside the box [-1, 1] that mu = 0 ignores


def test_timer_adds_the_blocks_time_over_its_parts_to_the_indexed_entries_only():
    import time

    from mjdmc.control.dmc.agents import timer

    record = np.zeros((3, 4))
    start = time.perf_counter()
    with timer(record, (np.array([0, 2]), slice(0, 3)), parts=3):
        time.sleep(0.03)
    elapsed = time.perf_counter() - start
    assert np.count_nonzero(record) == 6 and 0.03 / 3 <= record[0, 0] == record[2, 2] <= elapsed / 3
    with pytest.raises(ValueError), timer(record, 1):
        raise ValueError  # the time of a block that raises is recorded too
    assert np.count_nonzero(record[1]) == 4


def test_the_normalised_consensus_divides_by_the_in_degree_by_hand():
    """Agent 0 hears 1 and 2 (d_0 = 2), agent 1 hears 0 (d_1 = 1), agent 2 hears nobody: own + (1/d_i) sum_j
    (x_j - x_i - x_r,ij)."""
    own = np.array([[0.0, 0.0], [4.0, 2.0], [1.0, -3.0]])
    receiver, sender = np.array([0, 0, 1]), np.array([1, 2, 0])
    relative = np.array([[1.0, 0.0], [0.0, -1.0], [-1.0, 0.0]])
    out = consensus_update("normalised", own, own[sender], receiver, relative, np.array([2, 1, 0]), 0.05)
    by_hand = [[((4 - 0 - 1) + (1 - 0 - 0)) / 2, ((2 - 0 - 0) + (-3 - 0 + 1)) / 2], [4 + (0 - 4 + 1), 2 + (0 - 2 - 0)],
               [1.0, -3.0]]
    np.testing.assert_allclose(out, by_hand)


def test_predictions_started_from_integer_outputs_hold_fractional_values():
    """Starts given as whole numbers (a list of ints) still give a float prediction: the corrections and
    moves of later steps add fractions of a metre to it."""
    pred = FreeResponses([[1, 2, 3]] * 4, [[2, 1, 0, 0]])
    one = np.array([0])
    pred.correct(one, np.array([[2.25, 1.0, 0.0, 0.0]]))
    pred.apply(one, np.array([[0.5, 0.0, 0.0, 0.0]]))
    np.testing.assert_allclose(pred.values[0, 0], [2.25, 2.75, 3.25, 3.75], rtol=0, atol=1e-15)


@pytest.mark.parametrize("n_u", [0, 4])
def test_a_control_horizon_outside_1_to_n_p_is_named_in_one_line(n_u):
    from mjdmc.control.dmc.dynamic_matrix import dynamic_matrix

    with pytest.raises(ConfigError, match=rf"^control\.control_horizon: expected 1 <= n_u <= n_p = 3, got {n_u}$"):
        dynamic_matrix([0.1, 0.2, 0.3], n_u)
    np.testing.assert_array_equal(dynamic_matrix([0.1, 0.2, 0.3], 2), [[0.1, 0.0], [0.2, 0.1], [0.3, 0.2]])
