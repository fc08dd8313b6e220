"""A QP's solution when its active constraints are guessed right: exact, verified, no solver.

For  minimise 1/2 x'Hx + g'x  s.t.  l <= C x <= u  (H positive definite, n
variables, few active rows): if the set A of rows held at a bound is known,
the optimum solves the equality-constrained KKT system

    [H  A'] [x     ]   [-g]
    [A  0 ] [lambda] = [ b],   rows a_r = s_r C_r, b_r = s_r (u_r or l_r), s_r = +-1

(solved by the range-space method from H^-1),
and it is the optimum of the whole QP if and only if x satisfies every row
and every multiplier lambda_r >= 0 (the KKT conditions; sufficient for a
convex QP).  `verified_solution` tries a few guesses of A - the rows active
at the previous solve (and each of them alone), then the row the
unconstrained optimum x_u violates most in H's metric, (C_r x_u - b_r) /
sqrt(C_r H^-1 C_r') (if exactly one row is active at the optimum, it is
this one), then the two most violated together - and returns the first x
that passes the check, else None (the caller then asks the QP solver).  With n_u = 2 moves the guess is right most of the
time during an avoidance manoeuvre (BENCHMARKS.md); the result is the
solver's to within the same tolerance.
"""

from __future__ import annotations

import numpy as np

ROW_TOLERANCE = 1e-7  # a row counts as satisfied within this (absolute, as ProxSuite's eps_abs)
DUAL_TOLERANCE = 1e-12  # a multiplier counts as >= 0 above -this


def kkt_solution(Hinv: np.ndarray, unconstrained: np.ndarray, A: np.ndarray,
                 b: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """(x, lambda) of min 1/2 x'Hx + g'x s.t. A x = b by the range-space method, from H^-1 and the
    unconstrained optimum x_u = -H^-1 g: lambda = (A H^-1 A')^-1 (A x_u - b), x = x_u - H^-1 A' lambda.
    None if A H^-1 A' is singular or the active rows are not met (nearly parallel rows)."""
    HA = Hinv @ A.T
    try:
        multipliers = np.linalg.solve(A @ HA, A @ unconstrained - b)
    except np.linalg.LinAlgError:
        return None
    x = unconstrained - HA @ multipliers
    if not np.isfinite(x).all() or (np.abs(A @ x - b) > ROW_TOLERANCE).any():
        return None
    return x, multipliers


def verified_solution(H: np.ndarray, g: np.ndarray, C: np.ndarray, l: np.ndarray, u: np.ndarray,
                      previous: list[tuple[int, int]]) -> tuple[np.ndarray, list[tuple[int, int]]] | None:
    """(x, active rows as (row, side)) for the QP with rows l <= C x <= u (+-inf where inactive),
    if one of the guessed active sets passes the KKT check; `previous` is the last solve's set."""
    Hinv = np.linalg.inv(H)
    unconstrained = -(Hinv @ g)
    r = C @ unconstrained
    over, under = r - u, l - r
    violation = np.maximum(over, under)
    if not (violation > 0).any():
        return unconstrained, []

    def check(active):
        if len(active) > len(g):
            return None
        rows = [row for row, _ in active]
        sides = np.array([side for _, side in active], dtype=float)
        A = C[rows] * sides[:, None]
        b = np.where(sides > 0, u[rows], -l[rows])
        solution = kkt_solution(Hinv, unconstrained, A, b)
        if solution is None or (solution[1] < -DUAL_TOLERANCE).any():
            return None
        r = C @ solution[0]
        if (r > u + ROW_TOLERANCE).any() or (r < l - ROW_TOLERANCE).any():
            return None
        return solution[0], active

    tried = []
    previous = [(row, side) for row, side in previous if np.isfinite(u[row] if side > 0 else l[row])]
    for guess in [previous] + ([[p] for p in previous] if len(previous) > 1 else []):
        if guess:
            tried.append(guess)
            found = check(guess)
            if found is not None:
                return found
    metric = np.sqrt(np.einsum("ki,ij,kj->k", C, Hinv, C))
    scaled = np.where(violation > 0, violation / np.where(metric > 0, metric, np.inf), -np.inf)
    order = np.argsort(-scaled)[:2]
    picks = [(int(k), 1 if over[k] > under[k] else -1) for k in order if scaled[k] > 0]
    for guess in ([picks[0]], picks) if picks else ():
        if guess not in tried:
            found = check(guess)
            if found is not None:
                return found
    return None
