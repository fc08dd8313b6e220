"""The compiled barrier kernel (`control.coupled_solver = "compiled"`, ours) solves the NumPy kernel's problems.

Its QP (Goldfarb-Idnani) against DAQP, its relaxation LP against HiGHS, the whole barrier method against
the NumPy kernel (with DAQP), the rows it leaves out, the compiled assembly of the coupled problems
against the NumPy one, and the route's configuration."""

from __future__ import annotations

import os

import numpy as np
import pytest

from mjdmc.control.avoidance.rules import OutputRows
from mjdmc.control.dmc.config import DmcConfig
from mjdmc.control.dmc.coupled_assembly import compiled_coupled_groups
from mjdmc.control.dmc.problems import TiltRows, coupled_groups
from mjdmc.control.optimization import compiled
from mjdmc.control.optimization.kernel import KernelSettings, ProblemSlot, solve_moves
from mjdmc.control.optimization.problem import MoveBatch, Rows
from mjdmc.control.optimization.qp_backend import DaqpBackend
from mjdmc.control.optimization.relaxation import RelaxationLp
from mjdmc.errors import ConfigError, SimulationError
from mjdmc.run import load_scenario
from tests.test_qp_backends import random_problem


def _one_sided(C, low, high):
    """low <= C x <= high as the compiled kernel's rows A x >= b: a finite lower side as C_r x >= low_r, a
    finite upper side as -C_r x >= -high_r (in that order per row), with |C_r| as each row's norm."""
    A, b, norms = [], [], []
    for row, lo, hi in zip(C, low, high):
        norm = float(np.linalg.norm(row)) or 1.0
        if np.isfinite(lo):
            A.append(row), b.append(lo), norms.append(norm)
        if np.isfinite(hi):
            A.append(-row), b.append(-hi), norms.append(norm)
    n = C.shape[1]
    return np.array(A, dtype=float).reshape(-1, n), np.array(b, dtype=float), np.array(norms, dtype=float)


def test_the_qp_returns_daqps_optimum():
    rng = np.random.default_rng(5)
    bound = 0
    for _ in range(300):
        n, m = int(rng.integers(2, 8)), int(rng.integers(1, 80))
        H, g, C, low, high = random_problem(rng, n, m)
        x = np.zeros(n)
        assert compiled._qp(np.linalg.inv(H), g, *_one_sided(C, low, high), x)
        reference = DaqpBackend().solve(H, g, C, low, high)
        np.testing.assert_allclose(x, reference, rtol=1e-7, atol=1e-8)
        assert np.all(C @ x >= low - 1e-8) and np.all(C @ x <= high + 1e-8)
        bound += not np.allclose(x, np.linalg.solve(H, -g))
    assert bound > 150  # most problems have rows at a bound


def test_the_cholesky_inverse_inverts_and_rejects_matrices_that_are_not_positive_definite():
    rng = np.random.default_rng(1)
    for n in range(1, 8):
        M = rng.normal(size=(n, n))
        H = M @ M.T + 0.1 * np.eye(n)
        out = np.empty((n, n))
        assert compiled._cholesky_inverse(H, out)
        np.testing.assert_allclose(out @ H, np.eye(n), atol=1e-9)
    assert not compiled._cholesky_inverse(np.array([[1.0, 2.0], [2.0, 1.0]]), np.empty((2, 2)))


def test_the_qp_reports_infeasible_rows():
    H, g = np.eye(3), np.zeros(3)
    C = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    low, high = np.array([2.0, -np.inf, -1.0]), np.array([np.inf, 1.0, 1.0])  # x0 >= 2 and x0 <= 1
    assert not compiled._qp(np.linalg.inv(H), g, *_one_sided(C, low, high), np.zeros(3))


def test_a_warm_started_qp_returns_daqps_optimum_whatever_the_guess():
    """The guessed rows are added first, if violated, then the most violated as usual: the optimum is DAQP's
    for the optimum's own active set, a wrong guess, a guess in reverse order, and no guess; the rows it
    reports active are tight there and at most one per variable."""
    rng = np.random.default_rng(11)
    warm_differs = 0
    for _ in range(200):
        n, m = int(rng.integers(2, 7)), int(rng.integers(1, 60))
        H, g, C, low, high = random_problem(rng, n, m)
        A, b, norms = _one_sided(C, low, high)
        reference = DaqpBackend().solve(H, g, C, low, high)
        Hinv = np.linalg.inv(H)
        active = np.zeros(n, dtype=np.int64)
        x = np.zeros(n)
        q = compiled._qp_warm(Hinv, g, A, b, norms, x, active, 0)
        assert 0 <= q <= n
        tight = active[:q].copy()
        guesses = [tight, tight[::-1], rng.choice(len(b), size=min(n, len(b)), replace=False)]
        for guess in guesses:
            given = np.zeros(n, dtype=np.int64)
            given[:len(guess)] = guess
            y = np.zeros(n)
            q = compiled._qp_warm(Hinv, g, A, b, norms, y, given, len(guess))
            assert 0 <= q <= n
            np.testing.assert_allclose(y, reference, rtol=1e-7, atol=1e-8)
            np.testing.assert_allclose(A[given[:q]] @ y, b[given[:q]], rtol=0, atol=1e-8)
            warm_differs += not np.array_equal(np.sort(given[:q]), np.sort(tight))
        np.testing.assert_allclose(x, reference, rtol=1e-7, atol=1e-8)
        np.testing.assert_allclose(A[tight] @ x, b[tight], rtol=0, atol=1e-8)
    assert warm_differs < 20  # the same optimum has the same active set, but for degenerate ties


def test_a_warm_started_qp_reports_infeasible_rows():
    H, g = np.eye(2), np.zeros(2)
    C = np.array([[1.0, 0.0], [1.0, 0.0]])
    A, b, norms = _one_sided(C, np.array([2.0, -np.inf]), np.array([np.inf, 1.0]))  # x0 >= 2 and x0 <= 1
    for guess in ([0], [1], [1, 0]):
        given = np.zeros(2, dtype=np.int64)
        given[:len(guess)] = guess
        assert compiled._qp_warm(np.linalg.inv(H), g, A, b, norms, np.zeros(2), given, len(guess)) == -1


@pytest.mark.parametrize("bad", [0.5, np.nan])
def test_an_empty_rate_box_is_named_and_nothing_is_solved(bad):
    n = 2
    lower, upper = -np.ones((3, n)), np.ones((3, n))
    lower[1, 0] = bad if np.isnan(bad) else 2.0
    upper[1, 0] = bad if np.isnan(bad) else 1.0 + bad
    batch = MoveBatch(np.stack([np.eye(n)] * 3), np.zeros((3, n)), lower, upper)
    with pytest.raises(SimulationError, match=r"move bounds are empty: lower \[.*\] >= upper \[.*\]"):
        compiled.solve_moves_compiled(batch)


def _infeasible_rows(rng, n, m):
    """Rows l <= C x <= u over the box [-1, 1]^n, half of them pushed beyond what the box reaches."""
    C = rng.normal(size=(m, n))
    low, high = np.full(m, -np.inf), np.full(m, np.inf)
    reach = np.sum(np.abs(C), axis=1)
    lower_side = rng.random(m) < 0.5
    low[lower_side] = rng.uniform(-0.5, 1.2, size=lower_side.sum()) * reach[lower_side]
    high[~lower_side] = rng.uniform(-1.2, 0.5, size=(~lower_side).sum()) * reach[~lower_side]
    return C, low, high


def test_the_relaxation_lp_prints_nothing(capfd):
    """HiGHS writes its banner and its solve logs to file descriptor 1 unless silenced: a run's output must
    not carry them."""
    C, low, high = _infeasible_rows(np.random.default_rng(2), 3, 10)
    capfd.readouterr()
    lp = RelaxationLp()
    for _ in range(2):
        lp.solve(C, low, high, -np.ones(3), np.ones(3))
    assert capfd.readouterr() == ("", "")


def test_the_relaxation_lp_finds_highs_optimum():
    rng = np.random.default_rng(8)
    positive = 0
    for _ in range(200):
        n, m = int(rng.integers(2, 8)), int(rng.integers(2, 60))
        C, low, high = _infeasible_rows(rng, n, m)
        box_low, box_up = -np.ones(n), np.ones(n)
        reference, _ = RelaxationLp().solve(C, low, high, box_low, box_up)
        x = np.zeros(n)
        A, b, _ = _one_sided(C, low, high)
        s, converged = compiled._lp(A, b, box_low, box_up, rng.uniform(-1, 1, n), x)
        assert converged
        assert s == pytest.approx(reference, rel=1e-6, abs=1e-7)
        # x attains it: inside the box, every row violated by at most s
        assert np.all(x >= box_low - 1e-9) and np.all(x <= box_up + 1e-9)
        v = C @ x
        assert np.all(v >= low - s - 1e-7) and np.all(v <= high + s + 1e-7)
        positive += reference > 1e-6
    assert positive > 100  # most of them are infeasible without relaxation


def _barrier_batch(rng, B, n, m, infeasible=False):
    H = np.empty((B, n, n))
    c, C, low, high = np.empty((B, n)), np.empty((B, m, n)), np.empty((B, m)), np.empty((B, m))
    for b in range(B):
        H[b], g, C_b, lo, hi = random_problem(rng, n, m)
        if infeasible:
            C_b, lo, hi = _infeasible_rows(rng, n, m)
        c[b], C[b], low[b], high[b] = g * 20, C_b, lo, hi
    lower, upper = -rng.uniform(0.5, 2, (B, n)), rng.uniform(0.5, 2, (B, n))
    return MoveBatch(H, c, lower, upper, Rows(C, low, high))


@pytest.mark.parametrize("infeasible", [False, True], ids=["feasible rows", "rows beyond the box"])
def test_the_barrier_method_equals_the_numpy_kernels(infeasible):
    rng = np.random.default_rng(21 + infeasible)
    batch = _barrier_batch(rng, 60, 6, 40, infeasible)
    settings = KernelSettings()
    ours = compiled.solve_moves_compiled(batch, settings)
    reference = solve_moves(batch, [ProblemSlot("daqp") for _ in range(batch.size)], settings)
    assert ours.status == reference.status
    if infeasible:
        assert ours.status.count("softened") > 20
        np.testing.assert_allclose(ours.relaxation, reference.relaxation, rtol=1e-5, atol=1e-7)
        # from the LP's start both take the same damped Newton steps (the feasible rows' phase 1 differs:
        # the NumPy kernel tries one- and two-row guesses, the compiled one solves the QP under the rows)
        assert np.mean(ours.newton_iterations == reference.newton_iterations) > 0.9
    # the same optimum: the barrier cost (under the rows, relaxed alike where softened) agrees to the Newton
    # stopping test (decrement <= 2e-10 max(1, |J|)), and the moves to what so flat a cost lets them differ
    assert np.all(ours.moves > batch.lower) and np.all(ours.moves < batch.upper)
    for b in range(batch.size):
        J_ours, J_reference = _barrier_cost(batch, b, ours.moves[b]), _barrier_cost(batch, b, reference.moves[b])
        assert abs(J_ours - J_reference) <= 1e-8 * max(1.0, abs(J_reference)), b
        relax = reference.relaxation[b] * 1.0001 + 1e-9
        v = batch.rows.matrix[b] @ ours.moves[b]
        assert np.all(v >= batch.rows.low[b] - relax - 1e-7) and np.all(v <= batch.rows.high[b] + relax + 1e-7)
    np.testing.assert_allclose(ours.moves, reference.moves, atol=1e-3)
    assert np.median(np.abs(ours.moves - reference.moves)) < 1e-7
    assert ours.qp_calls.sum() > 0 and np.all(ours.newton_iterations >= 1)


def _barrier_cost(batch: MoveBatch, b: int, x: np.ndarray) -> float:
    """J(du) of (5.6) with mu = 1: 1/2 x'Hx + c'x - sum ln(ub - x) + ln(x - lb)."""
    H, c, lower, upper = batch.hessian[b], batch.linear[b], batch.lower[b], batch.upper[b]
    return float(0.5 * x @ H @ x + c @ x - np.sum(np.log(upper - x) + np.log(x - lower)))


def test_a_problem_is_solved_alike_alone_and_in_a_batch():
    batch = _barrier_batch(np.random.default_rng(4), 12, 6, 30)
    together = compiled.solve_moves_compiled(batch)
    for b in range(batch.size):
        alone = compiled.solve_moves_compiled(batch.take(np.array([b])))
        assert alone.moves[0].tobytes() == together.moves[b].tobytes()


def test_rows_that_the_whole_box_satisfies_are_left_out_without_changing_the_answer():
    rng = np.random.default_rng(9)
    batch = _barrier_batch(rng, 30, 6, 20)
    C, low, high = batch.rows.matrix, batch.rows.low, batch.rows.high
    reach = np.sum(np.abs(C) * np.maximum(-batch.lower, batch.upper)[:, None, :], axis=2)
    # a second copy of every row, loosened so that every point of the box satisfies it
    padded = Rows(np.concatenate([C, C], axis=1), np.concatenate([low, -reach - 1], axis=1),
                  np.concatenate([high, reach + 1], axis=1))
    loose = compiled.solve_moves_compiled(MoveBatch(batch.hessian, batch.linear, batch.lower, batch.upper, padded))
    plain = compiled.solve_moves_compiled(batch)
    assert loose.moves.tobytes() == plain.moves.tobytes()
    # and a row that the box does not satisfy everywhere is kept: it moves the answer
    unconstrained = compiled.solve_moves_compiled(MoveBatch(batch.hessian, batch.linear, batch.lower, batch.upper))
    assert not np.allclose(plain.moves, unconstrained.moves)


def _coupled_inputs(rng, A=3, n_p=12, n_u=2, tilt=True):
    G = rng.normal(size=(4, n_p, n_u))
    H = np.stack([(lambda M: M @ M.T + np.eye(n_u))(rng.normal(size=(n_u, n_u))) for _ in range(4)])
    c = rng.normal(size=(A, 4, n_u))
    lower, upper = -rng.uniform(1, 2, (A, 4)), rng.uniform(1, 2, (A, 4))
    free = rng.normal(size=(A, 4, n_p))
    R = 9
    agent = rng.integers(0, A, R)
    first = rng.integers(1, n_p - 2, R)
    last = first + rng.integers(0, 3, R)
    weights = rng.normal(size=(R, 3))
    weights[0, 1:] = 0.0  # one row on x only (still in the coupled problem of its agent)
    rows = OutputRows(agent, weights, first, last, rng.normal(size=R), np.where(rng.random(R) < 0.5, np.inf, 5.0))
    tilt_rows = TiltRows(rng.normal(size=(2, 4, n_u)), rng.normal(size=(A, 2, 4)), 0.3, 7.0) if tilt else None
    planned = rng.normal(size=(A, 4, n_u))
    agents = np.unique(agent)
    return agents, rows, G, H, c, lower, upper, free, tilt_rows, planned


@pytest.mark.parametrize("tilt", [True, False], ids=["with tilt rows", "without"])
@pytest.mark.parametrize("around", [True, False], ids=["around the plan", "around zero"])
def test_the_compiled_assembly_poses_the_numpy_assemblys_problems(tilt, around):
    args = list(_coupled_inputs(np.random.default_rng(2), tilt=tilt))
    if not around:
        args[-1] = None
    ours = compiled_coupled_groups(*args)
    assert len(ours) == 1
    ours = ours[0]
    reference = {int(a): (g, q) for g in coupled_groups(*args) for q, a in enumerate(g.agent)}
    assert sorted(reference) == list(ours.agent)
    for p, agent in enumerate(ours.agent):
        g, q = reference[int(agent)]
        mine = np.isfinite(ours.batch.rows.low[p]) | np.isfinite(ours.batch.rows.high[p])
        theirs = np.isfinite(g.batch.rows.low[q]) | np.isfinite(g.batch.rows.high[q])
        for a, b in ((ours.batch.rows.matrix[p][mine], g.batch.rows.matrix[q][theirs]),
                     (ours.batch.rows.low[p][mine], g.batch.rows.low[q][theirs]),
                     (ours.batch.rows.high[p][mine], g.batch.rows.high[q][theirs]),
                     (ours.batch.hessian[p], g.batch.hessian[q]), (ours.batch.linear[p], g.batch.linear[q]),
                     (ours.batch.lower[p], g.batch.lower[q]), (ours.batch.upper[p], g.batch.upper[q])):
            np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)
        if around:
            np.testing.assert_array_equal(ours.origin[p], g.origin[q])
            np.testing.assert_allclose(ours.scale[p], g.scale[q], rtol=1e-15)
        else:
            assert ours.origin is None and g.origin is None


def test_the_default_coupled_route_is_compiled_in_the_barrier_mode_and_daqp_otherwise():
    assert DmcConfig().coupled_route == "compiled"
    assert DmcConfig(input_constraint="hard").coupled_route == "daqp"
    assert DmcConfig(barrier_weight=0.0).coupled_route == "daqp"
    assert DmcConfig(coupled_solver="proxqp").coupled_route == "proxqp"


def test_the_default_per_axis_route_is_compiled_in_the_barrier_mode_and_proxqp_otherwise():
    assert DmcConfig().axis_route == "compiled"
    assert DmcConfig(input_constraint="hard").axis_route == "proxqp"
    assert DmcConfig(barrier_weight=0.0).axis_route == "proxqp"
    assert DmcConfig(solver="daqp").axis_route == "daqp"


def test_a_thesis_file_flies_its_per_axis_problems_on_the_compiled_kernel():
    """The files name no route: they fly the package's default (docs/routes.md)."""
    assert load_scenario("thesis/case2").control.axis_route == "compiled"
    assert load_scenario("thesis/case2", ["control.input_constraint=hard"]).control.axis_route == "proxqp"


def test_the_compiled_route_outside_the_barrier_mode_is_a_one_line_error():
    with pytest.raises(ConfigError, match=r"^control.coupled_solver: 'compiled' solves the barrier mode") as e:
        DmcConfig(coupled_solver="compiled", input_constraint="hard")
    assert "\n" not in str(e.value)
    with pytest.raises(ConfigError, match=r"^control.solver: 'compiled' solves the barrier mode"):
        DmcConfig(solver="compiled", barrier_weight=0.0)


def test_the_lp_stops_at_zero_relaxation_on_a_degenerate_problem_from_flight():
    """A relaxation LP recorded in flight (the 16-agent swap, seed 14: 288 nearly parallel rows whose least
    relaxation is 0 up to HiGHS' tolerance, 2e-8) on which the LP once ran out of steps near s = 0: s = 0 is
    the optimum (s >= 0 is a row), so the LP stops there."""
    data = np.load(os.path.join(os.path.dirname(__file__), "data", "lp_at_zero_relaxation.npz"))
    C, low, high, rows = data["C"], data["low"], data["high"], data["rows"]
    A, b, _ = _one_sided(C[rows], low[rows], high[rows])
    x = np.zeros(6)
    s, converged = compiled._lp(A, b, data["box_low"], data["box_up"], data["start"], x)
    assert converged and 0 <= s <= 1e-6
    # s is what x attains: no row violated by more
    assert np.maximum(low - C @ x, C @ x - high)[rows].max() <= s + 1e-12  # (NumPy sums in another order)


def _highs_least_relaxation(A, b, low, up):
    """min s: A x + s >= b, low <= x <= up, s >= 0, by SciPy's HiGHS (the independent reference)."""
    from scipy.optimize import linprog

    n = A.shape[1]
    cost = np.zeros(n + 1)
    cost[-1] = 1.0
    res = linprog(cost, A_ub=-np.hstack([A, np.ones((len(b), 1))]), b_ub=-b, bounds=[*zip(low, up), (0, None)],
                  method="highs")
    assert res.status == 0
    return res.fun


def test_the_lp_reaches_highs_optimum_on_rows_with_tiny_coefficients_and_long_steps():
    """A relaxation LP recorded in flight (ORCA's rows one control period ahead, 4-agent swap: x and y hardly
    respond within one period, so 91 rows of rank 4 with coefficients down to 3e-8 in a box 1000 wide). A single
    Gram-Schmidt pass, and a unit direction scaled up from a projection 1e-8 short, let the LP's long steps
    drift off its active rows (it ended below the optimum, infeasible, and cycled until it gave up)."""
    data = np.load(os.path.join(os.path.dirname(__file__), "data", "lp_tiny_coefficients.npz"))
    A, b, low, up, start = (data[f"slow_rows_{k}"] for k in ("A", "b", "lo", "up", "x0"))
    assert np.linalg.matrix_rank(A) == 4 and np.linalg.norm(A, axis=1).min() < 1e-7
    reference = _highs_least_relaxation(A, b, low, up)
    x = np.zeros(A.shape[1])
    s, converged = compiled._lp(A, b, low, up, start, x)
    assert converged
    assert s == pytest.approx(reference, rel=1e-6)
    assert np.all(x >= low - 1e-9) and np.all(x <= up + 1e-9)
    assert (b - A @ x).max() <= s + 1e-9  # x attains s


def test_the_lp_leaves_a_degenerate_vertex_under_blands_rule():
    """A per-axis relaxation LP recorded in flight (Case 2 with the rows on the moves, `avoidance.bound =
    "moves"`: 180 rows G_k du >= x_max - x_m with one right-hand side, all through du = 0), on which the LP
    cycles among the rows tight there until Bland's rule takes over; Bland's rule then has to find a first
    blocking row (its tie test must not compare with inf - inf)."""
    data = np.load(os.path.join(os.path.dirname(__file__), "data", "lp_tiny_coefficients.npz"))
    A, b, low, up, start = (data[f"degenerate_{k}"] for k in ("A", "b", "lo", "up", "x0"))
    assert np.ptp(b) == 0 and A.shape == (180, 2)
    reference = _highs_least_relaxation(A, b, low, up)
    x = np.zeros(2)
    s, converged = compiled._lp(A, b, low, up, start, x)
    assert converged
    assert s == pytest.approx(reference, rel=1e-6)
    assert np.all(x >= low - 1e-9) and np.all(x <= up + 1e-9) and (b - A @ x).max() <= s + 1e-9


def test_the_lp_runs_to_its_optimum_so_that_the_barrier_starts_inside_the_rows():
    """A per-axis problem recorded in flight (the crowded 16-agent ring, agent 7's y axis: 180 lower rows
    that du = 0 and the QP guess miss, least relaxation 0): an LP stopped at the first s below the softening
    threshold handed the barrier a start 2.8e-5 m outside the rows, and it ended there, 0.63 from the
    optimum; run to its optimum (as HiGHS is) the start is inside, and both kernels reach the same moves."""
    data = np.load(os.path.join(os.path.dirname(__file__), "data", "axis_lp_start_in_flight.npz"))
    batch = MoveBatch(data["hessian"][None], data["linear"][None], data["lower"][None], data["upper"][None],
                      Rows(data["C"][None], data["low"][None], data["high"][None]))
    settings = DmcConfig().kernel
    ours = compiled.solve_moves_compiled(batch, settings)
    reference = solve_moves(batch, [ProblemSlot("proxqp")], settings)
    assert ours.status == reference.status == ["optimal"]
    rows = data["C"] @ ours.moves[0]
    assert np.all(rows >= data["low"] - settings.feasibility)
    np.testing.assert_allclose(ours.moves[0], reference.moves[0], rtol=0, atol=1e-6)


@pytest.mark.parametrize("name", ["case1", "case2", "case3", "case4"])
def test_the_per_axis_problems_recorded_in_a_thesis_flight_reach_the_numpy_kernels_optimum(name):
    """Every constrained per-axis problem of 3 s of a thesis file (its own readings: rows on the moves;
    Case 1's rows infeasible, so softened), recorded in flight and solved again by both kernels: the same
    status and relaxation, the first moves (the ones applied) to 1e-3 and in the median to rounding.  The
    barrier cost agrees to the Newton stopping test where the problem is well posed (Cases 2, 3); in
    Case 1's softened problems and Case 4's rows infeasible by less than the relaxation threshold it does
    not: both kernels stop on the rows at points whose costs differ, for a reason not established
    (docs/routes.md, "The same optima")."""
    from mjdmc.control.multiagent.team import dmc_controller
    from mjdmc.run import simulate

    recorded = []

    def record(group, agents):
        if not group.coupled:
            recorded.append(group.batch)

    scenario = load_scenario(f"thesis/{name}", ["duration=3"])
    simulate(scenario, controller=lambda flown, built, links: dmc_controller(flown, built, links,
                                                                             problem_hook=record))
    settings = KernelSettings(barrier_weight=scenario.control.barrier_weight)
    first, every, same_cost, softened = [], [], [], 0
    for batch in recorded:
        ours = compiled.solve_moves_compiled(batch, settings)
        reference = solve_moves(batch, [ProblemSlot("proxqp") for _ in range(batch.size)], settings)
        assert ours.status == reference.status
        softened += ours.status.count("softened")
        np.testing.assert_allclose(ours.relaxation, reference.relaxation, rtol=1e-5, atol=1e-7)
        first += list(np.abs(ours.moves[:, 0] - reference.moves[:, 0]))
        every += list(np.abs(ours.moves - reference.moves).ravel())
        for b in range(batch.size):
            J_ours, J_reference = _barrier_cost(batch, b, ours.moves[b]), _barrier_cost(batch, b, reference.moves[b])
            same_cost.append(abs(J_ours - J_reference) <= 1e-8 * max(1.0, abs(J_reference)))
    assert len(first) > 50
    assert max(first) < 1e-3 and np.median(every) < 1e-7
    if name == "case1":
        assert softened == len(first)  # every constrained problem
    if name in ("case2", "case3"):
        assert np.mean(same_cost) > 0.99, np.mean(same_cost)
