"""The verified active-set guesses and the kernel's edges, case by case (mjdmc.control.optimization):
written against what mutation testing found unguarded (docs/testing.md)."""

import numpy as np

from mjdmc.control.avoidance.thesis_cases import _first_conflict_bounds
from mjdmc.control.optimization.active_set import verified_solution
from mjdmc.control.optimization.kernel import solve_moves
from mjdmc.control.optimization.problem import MoveBatch

H = np.eye(2)[None]
G = np.array([[-1.0, -1.0]])  # the unconstrained optimum of 1/2 |x|^2 + g x is (1, 1)


def test_one_active_row_is_found_as_a_single_guess():
    """x1 <= 0.5 with the optimum at (1, 1): one row active, the answer (0.5, 1), and the active set
    returned is that row alone at its upper bound."""
    C = np.array([[[1.0, 0.0], [0.0, 0.0]]])
    x, solved, active = verified_solution(H, G, C, np.array([[-np.inf, -np.inf]]), np.array([[0.5, np.inf]]),
                                          previous=[[]])
    assert solved[0]
    np.testing.assert_allclose(x[0], [0.5, 1.0], atol=1e-12)
    assert active == [[(0, 1)]]


def test_two_active_rows_are_found_as_a_pair_guess():
    """x1 <= 0.5 and x2 <= 0.25: both rows active at the optimum (0.5, 0.25)."""
    C = np.array([[[1.0, 0.0], [0.0, 1.0]]])
    x, solved, active = verified_solution(H, G, C, np.full((1, 2), -np.inf), np.array([[0.5, 0.25]]), previous=[[]])
    assert solved[0]
    np.testing.assert_allclose(x[0], [0.5, 0.25], atol=1e-12)
    assert sorted(active[0]) == [(0, 1), (1, 1)]


def test_a_previous_active_set_of_three_rows_is_verified():
    """H = diag(1, 2, 4), g = -(1, 2, 4) (unconstrained optimum (1, 1, 1)) and x_i <= 0.5: the problem is
    separable, every row is active and the optimum is (0.5, 0.5, 0.5); no single row or pair solves it, so
    only the previous active set of all three rows does, and it is returned as the active set."""
    H3 = np.diag([1.0, 2.0, 4.0])[None]
    g = np.array([[-1.0, -2.0, -4.0]])
    guess = [(0, 1), (1, 1), (2, 1)]
    x, solved, active = verified_solution(H3, g, np.eye(3)[None], np.full((1, 3), -np.inf), np.full((1, 3), 0.5),
                                          previous=[guess])
    assert solved[0]
    np.testing.assert_allclose(x[0], [0.5, 0.5, 0.5], atol=1e-12)
    assert active == [guess]


def test_a_problem_no_guess_solves_has_no_active_set():
    """Rows that cannot hold together (x1 <= 0 and x1 >= 1): unsolved, active set None."""
    C = np.array([[[1.0, 0.0], [1.0, 0.0]]])
    _, solved, active = verified_solution(H, G, C, np.array([[-np.inf, 1.0]]), np.array([[0.0, np.inf]]),
                                          previous=[[]])
    assert not solved[0] and active == [None]


def test_an_empty_batch_has_no_moves():
    batch = MoveBatch(np.zeros((0, 2, 2)), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)))
    solution = solve_moves(batch, [])
    assert solution.moves.shape == (0, 2) and solution.status == []


def test_the_side_variant_keeps_the_agent_on_its_side_of_the_other_body():
    """rule = "side": beyond the other body along the axis (sigma_1 >= other) the prediction is floored at
    the nearer of now and sigma_1; short of it, capped at the nearer of the two."""
    distance = np.array([[5.0, 1.0, 1.0], [5.0, 1.0, 1.0]])
    along = np.array([[4.0, 3.0, 2.5], [-4.0, -3.0, -2.5]])  # row 0 beyond the body at 0, row 1 short of it
    rows, low, high, _ = _first_conflict_bounds(distance, along, np.zeros(2), np.zeros(2, dtype=int), 2.0, True)
    np.testing.assert_array_equal(rows, [0, 1])
    np.testing.assert_array_equal(low, [3.0, -np.inf])  # min(sigma_1 = 3, now = 4)
    np.testing.assert_array_equal(high, [np.inf, -3.0])  # max(sigma_1 = -3, now = -4)


class _FailingQp:
    """A QP backend that never finds a solution (ProxSuite's None)."""

    def solve(self, *args, **kwargs):
        return None


class _FailingSlot:
    qp = _FailingQp()

    def least_relaxation(self, C, low, high, lower, upper):  # pragma: no cover - not reached here
        raise AssertionError("no relaxation expected")


def _batch(rows=None):
    from mjdmc.control.optimization.problem import Rows

    batch = MoveBatch(np.eye(2)[None] * 2.0, np.array([[-1.0, 1.0]]), np.full((1, 2), -0.5), np.full((1, 2), 0.5))
    if rows is None:
        return batch
    C, low, high = rows
    return MoveBatch(batch.hessian, batch.linear, batch.lower, batch.upper, Rows(C, low, high))


def test_hard_mode_keeps_the_feasible_zero_move_when_the_qp_fails_and_says_so():
    """Box as hard bounds, rows that du = 0 satisfies, a QP backend that fails: the move is the clipped
    zero move (the phase-1 point) and the problem is marked "inexact", not "optimal"."""
    from mjdmc.control.optimization.kernel import KernelSettings

    rows = (np.array([[[1.0, 0.0]]]), np.array([[-1.0]]), np.array([[1.0]]))
    out = solve_moves(_batch(rows), [_FailingSlot()], KernelSettings(mode="hard"))
    np.testing.assert_array_equal(out.moves, [[0.0, 0.0]])
    assert out.status == ["inexact"] and out.qp_calls.tolist() == [1]


def test_hard_mode_without_rows_and_a_failing_qp_is_a_one_line_simulation_error():
    import pytest

    from mjdmc.control.optimization.kernel import KernelSettings
    from mjdmc.errors import SimulationError

    with pytest.raises(SimulationError) as err:
        solve_moves(_batch(), [_FailingSlot()], KernelSettings(mode="hard"))
    assert str(err.value) == "QP solver failed on a box-constrained move problem"


def test_plain_mode_with_rows_and_a_failing_qp_is_a_one_line_simulation_error():
    import pytest

    from mjdmc.control.optimization.kernel import KernelSettings
    from mjdmc.errors import SimulationError

    rows = (np.array([[[1.0, 0.0]]]), np.array([[-1.0]]), np.array([[1.0]]))
    with pytest.raises(SimulationError) as err:
        solve_moves(_batch(rows), [_FailingSlot()], KernelSettings(barrier_weight=0.0))
    assert str(err.value) == "QP solver failed on an unbounded problem with output constraints"


class _SofteningSlotWithFailingQp:
    """The relaxation LP of a real problem slot, and a QP backend that never finds a solution."""

    qp = _FailingQp()

    def __init__(self):
        from mjdmc.control.optimization.kernel import ProblemSlot

        self._slot = ProblemSlot("daqp")

    def least_relaxation(self, C, low, high, lower, upper):
        return self._slot.least_relaxation(C, low, high, lower, upper)


def test_a_softened_problem_whose_qp_fails_is_counted_as_a_failure_too(monkeypatch):
    """Rows that no move meets (x0 >= 0.3 and x0 <= 0.1) are softened; the Newton step towards the optimum
    (0.5, -0.5) leaves the relaxed rows, no active-set guess is verified (patched out, so the backend
    decides), and the backend's QP fails: the status stays "softened", and `failed` says that the last
    feasible iterate was kept (what `qp_failures` counts)."""
    from mjdmc.control.optimization import kernel

    monkeypatch.setattr(kernel, "verified_solution", lambda H, g, C, low, high: (
        np.zeros_like(g), np.zeros(len(g), dtype=bool), None))
    rows = (np.array([[[1.0, 0.0], [1.0, 0.0]]]), np.array([[0.3, -np.inf]]), np.array([[np.inf, 0.1]]))
    out = solve_moves(_batch(rows), [_SofteningSlotWithFailingQp()])
    assert out.status == ["softened"] and out.relaxation[0] > 0.09
    assert out.failed.tolist() == [True] and out.qp_calls.tolist() == [1]


def test_a_problem_solved_without_failure_is_not_counted():
    from mjdmc.control.optimization.kernel import ProblemSlot

    rows = (np.array([[[1.0, 0.0], [1.0, 0.0]]]), np.array([[0.3, -np.inf]]), np.array([[np.inf, 0.1]]))
    out = solve_moves(_batch(rows), [ProblemSlot("daqp")])
    assert out.status == ["softened"] and out.failed.tolist() == [False]


def test_hard_mode_failure_is_counted():
    from mjdmc.control.optimization.kernel import KernelSettings

    rows = (np.array([[[1.0, 0.0]]]), np.array([[-1.0]]), np.array([[1.0]]))
    out = solve_moves(_batch(rows), [_FailingSlot()], KernelSettings(mode="hard"))
    assert out.failed.tolist() == [True]


def test_the_compiled_route_counts_a_newton_system_it_cannot_factor_as_a_failure():
    """A Hessian that is not positive definite: the compiled kernel keeps its start, says "inexact", and
    `failed` is set (the team's `qp_failures`)."""
    from mjdmc.control.optimization.compiled import solve_moves_compiled

    batch = _batch()
    bad = MoveBatch(-batch.hessian, batch.linear, batch.lower, batch.upper)
    out = solve_moves_compiled(bad)
    assert out.status == ["inexact"] and out.failed.tolist() == [True]
    assert solve_moves_compiled(batch).failed.tolist() == [False]
