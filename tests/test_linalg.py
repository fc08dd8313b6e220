"""The batched small linear algebra of the move problems (`mjdmc.control.optimization.linalg`):
the 2 x 2 closed forms against numpy's general routines, and the same rounding whichever way a
problem is batched."""

import numpy as np
import pytest

from mjdmc.control.optimization.linalg import (add_to_diagonal, inverse, matvec, quadratic, row_sum, rows_times,
                                               solve)


def _spd(rng, B: int, n: int) -> np.ndarray:
    M = rng.normal(size=(B, n, n))
    return M @ M.transpose(0, 2, 1) + n * np.eye(n)


@pytest.mark.parametrize("n", [2, 3, 6])
def test_closed_forms_agree_with_numpy(n):
    rng = np.random.default_rng(n)
    A, x = _spd(rng, 50, n), rng.normal(size=(50, n))
    np.testing.assert_allclose(matvec(A, x), np.einsum("bij,bj->bi", A, x), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(quadratic(A, x), np.einsum("bi,bij,bj->b", x, A, x), rtol=1e-12)
    np.testing.assert_allclose(inverse(A), np.linalg.inv(A), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(solve(A, x), np.linalg.solve(A, x[..., None])[..., 0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(row_sum(x), x.sum(axis=1), rtol=1e-15, atol=0)
    C = rng.normal(size=(50, 4, n))
    np.testing.assert_allclose(rows_times(C, x), np.einsum("bmi,bi->bm", C, x), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("n", [2, 3])
def test_add_to_diagonal_adds_only_the_diagonal(n):
    rng = np.random.default_rng(1)
    A, d = rng.normal(size=(7, n, n)), rng.normal(size=(7, n))
    expected = A + d[:, :, None] * np.eye(n)
    add_to_diagonal(A, d)
    np.testing.assert_array_equal(A, expected)


def test_two_by_two_solve_is_the_inverse_times_b_bit_for_bit():
    """The 2 x 2 solve makes exactly the operations of inverse(A) then A^-1 b (the kernel's rounding
    did not move when the inverse stopped being formed)."""
    rng = np.random.default_rng(2)
    A, b = _spd(rng, 200, 2), rng.normal(size=(200, 2)) * 10.0 ** rng.integers(-6, 6, size=(200, 1))
    np.testing.assert_array_equal(solve(A, b), matvec(inverse(A), b))
    np.testing.assert_array_equal(row_sum(b), np.sum(b, axis=1))


def test_one_problem_gets_the_same_rounding_alone_or_in_a_batch():
    rng = np.random.default_rng(3)
    A, b = _spd(rng, 30, 2), rng.normal(size=(30, 2))
    batch = solve(A, b)
    for k in (0, 11, 29):
        np.testing.assert_array_equal(solve(A[k:k + 1], b[k:k + 1])[0], batch[k])
        np.testing.assert_array_equal(quadratic(A[k:k + 1], b[k:k + 1])[0], quadratic(A, b)[k])
