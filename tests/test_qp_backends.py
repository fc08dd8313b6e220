"""The direct DAQP backend answers bit for bit as qpsolvers' DAQP interface, which it replaces."""

from __future__ import annotations

import numpy as np
import pytest
import qpsolvers

from mjdmc.control.optimization.qp_backend import DaqpBackend, QpsolversBackend, make_backend


def random_problem(rng: np.random.Generator, n: int, m: int):
    """A strictly convex QP with m two-sided rows (some sides infinite) whose bounds hold at a random point."""
    M = rng.normal(size=(n, n))
    H = M @ M.T + 0.1 * np.eye(n)
    g = rng.normal(size=n) * 5
    C = rng.normal(size=(m, n))
    inside = rng.uniform(-0.5, 0.5, size=n)
    value = C @ inside
    low = value - rng.uniform(0.05, 1.0, size=m)
    high = value + rng.uniform(0.05, 1.0, size=m)
    low[rng.random(m) < 0.4] = -np.inf
    high[rng.random(m) < 0.4] = np.inf
    return H, g, C, low, high


@pytest.mark.parametrize("box", [False, True], ids=["rows only", "rows and box"])
def test_the_direct_daqp_backend_equals_qpsolvers_bit_for_bit(box):
    rng = np.random.default_rng(12)
    direct, generic = DaqpBackend(), QpsolversBackend("daqp")
    active = 0
    for _ in range(200):
        n, m = int(rng.integers(2, 8)), int(rng.integers(1, 60))
        H, g, C, low, high = random_problem(rng, n, m)
        lb, ub = (-np.ones(n), np.ones(n)) if box else (None, None)
        x, y = direct.solve(H, g, C, low, high, lb, ub), generic.solve(H, g, C, low, high, lb, ub)
        assert x is not None and y is not None
        assert x.tobytes() == y.tobytes()
        unconstrained = np.linalg.solve(H, -g)
        active += not np.allclose(x, unconstrained)
    assert active > 100  # most of the problems have rows (or the box) at a bound


def test_the_direct_daqp_backend_handles_no_finite_rows_and_an_infeasible_problem():
    rng = np.random.default_rng(3)
    H, g, C, _, _ = random_problem(rng, 4, 5)
    free = np.full(5, np.inf)
    x = DaqpBackend().solve(H, g, C, -free, free, -np.ones(4), np.ones(4))
    assert x.tobytes() == QpsolversBackend("daqp").solve(H, g, C, -free, free, -np.ones(4), np.ones(4)).tobytes()
    assert np.all(np.abs(x) <= 1 + 1e-12)
    # x_0 >= 2 and x_0 <= 1: no solution, None as from qpsolvers
    row = np.array([[1.0, 0, 0, 0], [1.0, 0, 0, 0]])
    assert DaqpBackend().solve(H, g, row, np.array([2.0, -np.inf]), np.array([np.inf, 1.0])) is None
    assert QpsolversBackend("daqp").solve(H, g, row, np.array([2.0, -np.inf]), np.array([np.inf, 1.0])) is None


def test_each_solver_name_gets_its_backend():
    assert isinstance(make_backend("daqp"), DaqpBackend)
    other = next(s for s in qpsolvers.available_solvers if s not in ("daqp", "proxqp"))
    assert isinstance(make_backend(other), QpsolversBackend)
