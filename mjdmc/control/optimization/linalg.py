"""Batched small dense linear algebra for the move problems: B problems of n variables at once.

The move problems are tiny (n = n_u = 2 per axis, 3 n_u when a rule couples
x, y and z) and many (every agent and axis), so the kernel works on stacks
(B, n, n) / (B, n).  For n = 2 the closed forms below are exact and about
ten times faster than LAPACK's batched calls; for other n, numpy.linalg.
Every caller - one problem or a whole team - goes through these functions,
so a problem gets the same rounding whichever way it is batched.
"""

from __future__ import annotations

import numpy as np


def matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A x for stacks: (B, m, n), (B, n) -> (B, m)."""
    if A.shape[1:] == (2, 2):
        return np.column_stack([A[:, 0, 0] * x[:, 0] + A[:, 0, 1] * x[:, 1],
                                A[:, 1, 0] * x[:, 0] + A[:, 1, 1] * x[:, 1]])
    return np.einsum("bij,bj->bi", A, x)


def quadratic(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """x' A x for stacks: (B, n, n), (B, n) -> (B,)."""
    return np.sum(x * matvec(A, x), axis=1)


def inverse(A: np.ndarray) -> np.ndarray:
    """A^-1 for a stack of invertible (B, n, n) matrices (closed form for 2 x 2)."""
    if A.shape[1:] != (2, 2):
        return np.linalg.inv(A)
    det = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
    inv = np.empty_like(A)
    inv[:, 0, 0], inv[:, 1, 1] = A[:, 1, 1] / det, A[:, 0, 0] / det
    inv[:, 0, 1], inv[:, 1, 0] = -A[:, 0, 1] / det, -A[:, 1, 0] / det
    return inv


def solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A^-1 b for a stack of symmetric positive definite (B, n, n) matrices and (B, n) vectors."""
    if A.shape[1:] == (2, 2):
        return matvec(inverse(A), b)
    return np.linalg.solve(A, b[..., None])[..., 0]


def rows_times(C: np.ndarray, x: np.ndarray) -> np.ndarray:
    """C x for a stack of row matrices: (B, m, n), (B, n) -> (B, m) (one product per problem)."""
    return np.matmul(C, x[:, :, None])[:, :, 0]
