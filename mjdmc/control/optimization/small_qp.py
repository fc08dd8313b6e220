"""Exact solution of the two-variable QPs of the per-axis problems (n_u = 2) by enumeration.

    minimise 1/2 x^T H x + g^T x   s.t.  l <= C x <= u        (x in R^2, H positive definite)

The optimum of a strictly convex QP in two variables has at most two linearly independent
active rows, so it is one of: the unconstrained minimiser, the minimiser on one row's bound
(a line), or the point where two rows' bounds meet.  Every such candidate is formed at once
(numpy, no iteration) and the feasible one of least cost is the optimum: it is feasible, and
the optimum is among the candidates.  The working-set QPs of `qp_backend` (a few rows each)
go here instead of ProxSuite (why: docs/dmc.md, "Measurements behind the implementation"); an
infeasible problem returns None, and the caller's full QP decides.
"""

from __future__ import annotations

import numpy as np

from mjdmc.control.optimization.active_set import ROW_TOLERANCE

#: the largest number of rows enumerated (the pairs grow as its square); larger problems go to ProxSuite
MAX_ROWS = 32
FINITE = 1e19  # bounds beyond this (ProxSuite's 1e20 stand-in, inf) are absent


def two_variable_qp(H: np.ndarray, g: np.ndarray, C: np.ndarray, l: np.ndarray,
                    u: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """(x (2,), the rows' multipliers z (m,): H x + g + C^T z = 0, z > 0 at an upper bound, < 0 at a
    lower), or None when no candidate is feasible (the rows cannot be met)."""
    upper, lower = np.abs(u) < FINITE, np.abs(l) < FINITE
    rows = np.concatenate([np.flatnonzero(upper), np.flatnonzero(lower)])
    a = C[rows]  # (K, 2) the bounds that can be active, as a x = b
    b = np.concatenate([u[upper], l[lower]])
    Hinv = np.linalg.inv(H)
    x0 = -Hinv @ g
    # one active bound: x = x0 - H^-1 a (a x0 - b) / (a H^-1 a)
    Ha = a @ Hinv  # (K, 2) (H symmetric)
    curvature = np.einsum("ki,ki->k", Ha, a)
    usable = curvature > 1e-300
    step = np.where(usable, (a @ x0 - b) / np.where(usable, curvature, 1.0), 0.0)
    singles = x0[None, :] - step[:, None] * Ha
    # two active bounds: solve [a_i; a_j] x = [b_i, b_j]
    i, j = np.triu_indices(len(a), 1)
    det = a[i, 0] * a[j, 1] - a[i, 1] * a[j, 0]
    scale = np.sqrt(np.einsum("ki,ki->k", a[i], a[i]) * np.einsum("ki,ki->k", a[j], a[j]))
    independent = np.abs(det) > 1e-12 * np.maximum(scale, 1e-300)
    i, j, det = i[independent], j[independent], det[independent]
    pairs = np.column_stack([(b[i] * a[j, 1] - b[j] * a[i, 1]) / det, (a[i, 0] * b[j] - a[j, 0] * b[i]) / det])
    candidates = np.vstack([x0[None, :], singles[usable], pairs])
    values = candidates @ C.T  # (candidates, m)
    tolerance = ROW_TOLERANCE * (1 + np.minimum(np.abs(l), np.abs(u)))
    feasible = np.all((values <= u + tolerance) & (values >= l - tolerance), axis=1)
    if not feasible.any():
        return None
    cost = 0.5 * np.einsum("ki,ij,kj->k", candidates, H, candidates) + candidates @ g
    best = int(np.flatnonzero(feasible)[np.argmin(cost[feasible])])
    x = candidates[best]
    gradient = H @ x + g
    z = np.zeros(len(C))
    n_single = int(usable.sum())
    if 1 <= best <= n_single:
        k = np.flatnonzero(usable)[best - 1]
        z[rows[k]] = -(gradient @ a[k]) / (a[k] @ a[k])
    elif best > n_single:
        k1, k2 = i[best - 1 - n_single], j[best - 1 - n_single]
        z_pair = np.linalg.solve(np.column_stack([a[k1], a[k2]]), -gradient)
        z[rows[k1]] += z_pair[0]
        z[rows[k2]] += z_pair[1]
    return x, z
