"""Batched small dense linear algebra for the move problems: B problems of n variables at once.

The move problems are tiny (n = n_u = 2 per axis, 3 n_u when a rule couples
x, y and z) and many (every agent and axis), so the kernel works on stacks
(B, n, n) / (B, n).  For n = 2 the closed forms below are exact (and faster than LAPACK's
batched calls: docs/dmc.md, "Measurements behind the implementation"); for other n, numpy.linalg.
Every caller - one problem or a whole team - goes through these functions,
so a problem gets the same rounding whichever way it is batched.
"""

from __future__ import annotations

import numpy as np


def matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A x for stacks: (B, m, n), (B, n) -> (B, m)."""
    if A.shape[1:] == (2, 2):
        out = np.empty((len(A), 2))
        x0, x1 = x[:, 0], x[:, 1]
        out[:, 0] = A[:, 0, 0] * x0 + A[:, 0, 1] * x1
        out[:, 1] = A[:, 1, 0] * x0 + A[:, 1, 1] * x1
        return out
    return np.einsum("bij,bj->bi", A, x)


def quadratic(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """x' A x for stacks: (B, n, n), (B, n) -> (B,)."""
    if A.shape[1:] == (2, 2):
        return row_sum(x * matvec(A, x))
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
    if A.shape[1:] == (2, 2):  # inverse(A) times b, without forming the inverse (the same operations)
        a00, a01, a10, a11 = A[:, 0, 0], A[:, 0, 1], A[:, 1, 0], A[:, 1, 1]
        det = a00 * a11 - a01 * a10
        b0, b1 = b[:, 0], b[:, 1]
        out = np.empty((len(A), 2))
        out[:, 0] = (a11 / det) * b0 + (-a01 / det) * b1
        out[:, 1] = (-a10 / det) * b0 + (a00 / det) * b1
        return out
    return np.linalg.solve(A, b[..., None])[..., 0]


def row_sum(a: np.ndarray) -> np.ndarray:
    """The sum of each row of (B, n): for n = 2 the one addition a[:, 0] + a[:, 1] that np.sum makes."""
    if a.shape[1] == 2:
        return a[:, 0] + a[:, 1]
    return np.sum(a, axis=1)


def add_to_diagonal(A: np.ndarray, d: np.ndarray) -> None:
    """A[b, i, i] += d[b, i] in place, for a stack (B, n, n) and (B, n)."""
    if A.shape[1] == 2:
        A[:, 0, 0] += d[:, 0]
        A[:, 1, 1] += d[:, 1]
        return
    i = np.arange(A.shape[1])
    A[:, i, i] += d


def rows_times(C: np.ndarray, x: np.ndarray) -> np.ndarray:
    """C x for a stack of row matrices: (B, m, n), (B, n) -> (B, m) (one product per problem)."""
    return np.matmul(C, x[:, :, None])[:, :, 0]
