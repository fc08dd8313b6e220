"""A QP's solution when its active rows are guessed right: exact, verified, no solver.

For  minimise 1/2 x'Hx + g'x  s.t.  low <= C x <= high  (H positive
definite, n variables, few active rows): if the set A of rows held at a
bound is known, the optimum solves the equality-constrained KKT system

    [H  A'] [x     ]   [-g]
    [A  0 ] [lambda] = [ b],   rows a_r = s_r C_r, b_r = s_r (high_r or low_r), s_r = +-1

(range-space method: lambda = (A H^-1 A')^-1 (A x_u - b), x = x_u - H^-1 A'
lambda, x_u = -H^-1 g), and it is the optimum of the whole QP if and only if
x satisfies every row and every multiplier lambda_r >= 0 (the KKT
conditions, sufficient for a convex QP).  `verified_solution` tries, for a
batch of problems, the guesses

1. the rows active at the problem's previous solve (and each of them alone),
2. the row the unconstrained optimum x_u violates most in H's metric,
   (C_r x_u - b_r) / sqrt(C_r H^-1 C_r') (if exactly one row is active at
   the optimum, it is this one),
3. the two most violated rows together,

and returns every problem's first guess that passes the check; the others
are left to a QP solver (`mjdmc.control.optimization.qp_backend`).  With
n_u = 2 moves the guess is right most of the time during an avoidance
manoeuvre (BENCHMARKS.md).
"""

from __future__ import annotations

import numpy as np

from mjdmc.control.optimization.linalg import inverse, matvec, rows_times

ROW_TOLERANCE = 1e-7  # a row counts as satisfied within this (absolute, as ProxSuite's eps_abs)
DUAL_TOLERANCE = 1e-12  # a multiplier counts as >= 0 above -this

ActiveSet = list[tuple[int, int]]  # (row, +1 at high / -1 at low)


def rows_satisfied(values: np.ndarray, low: np.ndarray, high: np.ndarray, tolerance: float) -> np.ndarray:
    """(B,) whether every row value (B, m) lies in [low - tolerance, high + tolerance]."""
    return ~((values > high + tolerance) | (values < low - tolerance)).any(axis=1)


def _check(Hinv, unconstrained, C, low, high, rows, sides) -> tuple[np.ndarray, np.ndarray]:
    """KKT check of the guesses rows, sides (P, q) for P problems: (x (P, n), passed (P,))."""
    P = len(rows)
    idx = np.arange(P)[:, None]
    A = C[idx, rows] * sides[:, :, None]  # (P, q, n)
    b = np.where(sides > 0, high[idx, rows], -low[idx, rows])  # (P, q)
    HA = np.matmul(Hinv, A.transpose(0, 2, 1))  # H^-1 A'  (P, n, q)
    M = np.matmul(A, HA)  # (P, q, q)
    residual = rows_times(A, unconstrained) - b
    with np.errstate(divide="ignore", invalid="ignore"):
        if M.shape[1] == 1:
            multipliers = residual / M[:, :, 0]
        elif M.shape[1] == 2:
            multipliers = matvec(inverse(M), residual)
        else:
            multipliers = np.full_like(residual, np.nan)
            for p in range(P):
                try:
                    multipliers[p] = np.linalg.solve(M[p], residual[p])
                except np.linalg.LinAlgError:
                    pass
        x = unconstrained - rows_times(HA, multipliers)
        passed = np.isfinite(x).all(axis=1) & np.isfinite(multipliers).all(axis=1)
        passed &= (multipliers >= -DUAL_TOLERANCE).all(axis=1)
        passed &= (np.abs(rows_times(A, x) - b) <= ROW_TOLERANCE).all(axis=1)
        passed &= rows_satisfied(rows_times(C, x), low, high, ROW_TOLERANCE)
    return x, passed


def verified_solution(H: np.ndarray, g: np.ndarray, C: np.ndarray, low: np.ndarray, high: np.ndarray,
                      previous: list[ActiveSet] | None = None
                      ) -> tuple[np.ndarray, np.ndarray, list[ActiveSet | None] | None]:
    """For B problems H (B, n, n), g (B, n), rows C (B, m, n) with low, high (B, m) (+-inf where
    inactive): (x (B, n), solved (B,), active sets).  With `previous` (each problem's active set at
    its last solve) those are the first guesses and the active set of every solved problem is
    returned (None where unsolved); without it the third item is None."""
    B, n = g.shape
    Hinv = inverse(H)
    unconstrained = -matvec(Hinv, g)
    r = rows_times(C, unconstrained)
    over, under = r - high, low - r
    violation = np.maximum(over, under)
    x = unconstrained.copy()
    solved = ~(violation > 0).any(axis=1)
    active: list[ActiveSet | None] | None = None

    def attempt(problems: np.ndarray, rows: np.ndarray, sides: np.ndarray) -> np.ndarray:
        """Check one guess (rows, sides (P, q)) per problem; keep those that pass; returns passed."""
        if len(problems) == 0 or rows.shape[1] > n:
            return np.zeros(len(problems), dtype=bool)
        found, passed = _check(Hinv[problems], unconstrained[problems], C[problems], low[problems],
                               high[problems], rows, sides)
        x[problems[passed]] = found[passed]
        solved[problems[passed]] = True
        return passed

    if previous is not None:
        active = [[] if s else None for s in solved]
        for p in np.flatnonzero(~solved):
            usable = [(row, side) for row, side in previous[p]
                      if row < C.shape[1] and np.isfinite(high[p, row] if side > 0 else low[p, row])]
            guesses = [usable] + ([[one] for one in usable] if len(usable) > 1 else [])
            for guess in guesses:
                if guess and attempt(np.array([p]), np.array([[row for row, _ in guess]]),
                                     np.array([[side for _, side in guess]], dtype=float))[0]:
                    active[p] = guess
                    break
    todo = np.flatnonzero(~solved)
    if len(todo):
        Ht, Ct = Hinv[todo], C[todo]
        metric = np.sqrt(np.sum(np.matmul(Ct, Ht) * Ct, axis=2))  # sqrt(C_r H^-1 C_r')
        with np.errstate(divide="ignore", invalid="ignore"):
            scaled = np.where(violation[todo] > 0, violation[todo] / np.where(metric > 0, metric, np.inf), -np.inf)
        k = np.arange(len(todo))[:, None]
        first = scaled.argmax(axis=1)
        runner_up = scaled.copy()
        runner_up[k[:, 0], first] = -np.inf
        order = np.column_stack([first, runner_up.argmax(axis=1)])  # the two most violated rows
        sides = np.where(over[todo[:, None], order] > under[todo[:, None], order], 1.0, -1.0)
        valid = scaled[k, order] > 0
        single = valid[:, 0]
        passed = np.zeros(len(todo), dtype=bool)
        passed[single] = attempt(todo[single], order[single, :1], sides[single, :1])
        pair = ~passed & valid[:, 1]
        passed[pair] = attempt(todo[pair], order[pair], sides[pair])
        if active is not None:
            for q, p in enumerate(todo):
                if passed[q]:
                    guess = [(int(order[q, 0]), int(sides[q, 0]))]
                    if pair[q]:
                        guess.append((int(order[q, 1]), int(sides[q, 1])))
                    active[p] = guess
    return x, solved, active
