"""`MoveOptimizer`'s barrier problem with output rows, for many axis problems at once (n_u = 2).

The same algorithm as `MoveOptimizer._solve_barrier` (phase 1 start, damped
Newton steps with fraction-to-boundary and Armijo backtracking, the same
stopping test), stepped for P problems together with masks.  Each Newton
step whose unconstrained version leaves the output rows is a QP; it is
solved without a solver when a guessed active set passes the KKT check
(`mjdmc.control.active_set`: the row the unconstrained step violates most
in the Hessian's metric, then the two most violated), vectorised over the
problems; the QPs left over go one by one to the problem's own
`MoveOptimizer` backend (ProxSuite).  Phase 1's linear programme (HiGHS)
runs only for the problems whose cheap start points are infeasible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.control.active_set import DUAL_TOLERANCE, ROW_TOLERANCE
from mjdmc.control.optimizer import _FEASIBILITY, _FRACTION_TO_BOUNDARY, _INTERIOR, MoveOptimizer


@dataclass
class BatchResult:
    """Per problem: first moves (P,), status, Newton iterations, QP subproblems."""

    moves: np.ndarray
    status: list[str]
    iterations: np.ndarray
    qp_calls: np.ndarray


def _inv2(A: np.ndarray) -> np.ndarray:
    """Batched inverse of 2 x 2 matrices (P, 2, 2)."""
    det = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
    inv = np.empty_like(A)
    inv[:, 0, 0], inv[:, 1, 1] = A[:, 1, 1] / det, A[:, 0, 0] / det
    inv[:, 0, 1], inv[:, 1, 0] = -A[:, 0, 1] / det, -A[:, 1, 0] / det
    return inv


def _mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.einsum("pij,pj->pi", A, x)


def _rows_ok(r: np.ndarray, low: np.ndarray, high: np.ndarray, tol: float) -> np.ndarray:
    """(P,) whether every row value r (P, n_p) lies in [low - tol, high + tol]."""
    return ~((r > high + tol) | (r < low - tol)).any(axis=1)


def _qp_by_guess(hess: np.ndarray, grad: np.ndarray, G: np.ndarray, low: np.ndarray,
                 high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """min 1/2 s'Hs + g's s.t. low <= G s <= high for P problems: (s (P, 2), solved (P,)) from the
    active-set guesses verified by the KKT conditions; unsolved problems are left to the caller."""
    P = len(grad)
    Hinv = _inv2(hess)
    free = -_mv(Hinv, grad)  # unconstrained step
    r = np.einsum("pki,pi->pk", G, free)
    over, under = r - high, low - r
    violation = np.maximum(over, under)
    g0, g1 = G[:, :, 0], G[:, :, 1]
    metric = np.sqrt(Hinv[:, 0, 0, None] * g0 * g0 + (Hinv[:, 0, 1] + Hinv[:, 1, 0])[:, None] * g0 * g1
                     + Hinv[:, 1, 1, None] * g1 * g1)  # sqrt(C_r H^-1 C_r')
    scaled = np.where(violation > 0, violation / np.where(metric > 0, metric, np.inf), -np.inf)
    idx = np.arange(P)
    first = scaled.argmax(axis=1)
    runner_up = scaled.copy()
    runner_up[idx, first] = -np.inf
    order = np.column_stack([first, runner_up.argmax(axis=1)])  # the two most violated rows
    side = np.where(over[idx[:, None], order] > under[idx[:, None], order], 1.0, -1.0)  # (P, 2)
    a = G[idx[:, None], order] * side[:, :, None]  # (P, 2, 2): the two candidate rows as a s <= b
    b = np.where(side > 0, high[idx[:, None], order], -low[idx[:, None], order])
    step = np.zeros((P, 2))
    solved = np.zeros(P, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        # one row: lambda = (a s_u - b) / (a H^-1 a'), s = s_u - H^-1 a' lambda
        a1 = a[:, 0]
        Ha = _mv(Hinv, a1)
        lam = (np.sum(a1 * free, axis=1) - b[:, 0]) / np.sum(a1 * Ha, axis=1)
        s1 = free - Ha * lam[:, None]
        ok = (lam >= -DUAL_TOLERANCE) & np.isfinite(s1).all(axis=1)
        ok &= _rows_ok(np.einsum("pki,pi->pk", G, s1), low, high, ROW_TOLERANCE)
        step[ok], solved[ok] = s1[ok], True
        # two rows: lambda = (A H^-1 A')^-1 (A s_u - b), s = s_u - H^-1 A' lambda
        rest = ~solved & (scaled[idx, order[:, 1]] > 0)
        if rest.any():
            A, Hi, fr, bb = a[rest], Hinv[rest], free[rest], b[rest]
            HA = np.einsum("pij,pkj->pik", Hi, A)  # H^-1 A'
            M = np.einsum("pki,pij->pkj", A, HA)
            lam2 = _mv(_inv2(M), _mv(A, fr) - bb)
            s2 = fr - _mv(HA, lam2)
            ok2 = (lam2 >= -DUAL_TOLERANCE).all(axis=1) & np.isfinite(s2).all(axis=1)
            ok2 &= (np.abs(_mv(A, s2) - bb) <= ROW_TOLERANCE).all(axis=1)
            ok2 &= _rows_ok(np.einsum("pki,pi->pk", G[rest], s2), low[rest], high[rest], ROW_TOLERANCE)
            where = np.flatnonzero(rest)[ok2]
            step[where], solved[where] = s2[ok2], True
    return step, solved


def solve_barrier_batch(optimizers: list[MoveOptimizer], H: np.ndarray, G: np.ndarray, c: np.ndarray,
                        lower: np.ndarray, upper: np.ndarray, low: np.ndarray, high: np.ndarray) -> BatchResult:
    """P barrier problems with output rows low <= G du <= high (P, n_p), each with its optimiser
    (for mu, tolerance, the QP backend and the LP); its model's Hessian H (P, 2, 2) and dynamic
    matrix G (P, n_p, 2), c (P, 2), rate bounds (P,)."""
    P = len(optimizers)
    mu, tol, max_newton = optimizers[0].mu, optimizers[0].tolerance, optimizers[0].max_newton
    margin = _INTERIOR * (upper - lower)
    inner_low, inner_up = lower + margin, upper - margin
    status = ["optimal"] * P
    qp_calls = np.zeros(P, dtype=int)
    low, high = low.copy(), high.copy()
    x = np.clip(-_mv(_inv2(H), c), inner_low[:, None], inner_up[:, None])
    # phase 1: the clipped unconstrained optimum, else du = 0, else the clipped optimum under the rows,
    # else the relaxation LP
    feasible = _rows_ok(np.einsum("pki,pi->pk", G, x), low, high, _FEASIBILITY)
    zero = np.clip(np.zeros((P, 2)), inner_low[:, None], inner_up[:, None])
    use_zero = ~feasible & _rows_ok(np.einsum("pki,pi->pk", G, zero), low, high, _FEASIBILITY)
    x = np.where(use_zero[:, None], zero, x)
    rest = np.flatnonzero(~feasible & ~use_zero)
    if len(rest):  # the cost's minimiser under the rows alone, clipped into the bounds
        guess, solved = _qp_by_guess(H[rest], c[rest], G[rest], low[rest], high[rest])
        guess = np.clip(guess, inner_low[rest, None], inner_up[rest, None])
        ok = solved & _rows_ok(np.einsum("pki,pi->pk", G[rest], guess), low[rest], high[rest], _FEASIBILITY)
        x[rest[ok]] = guess[ok]
        rest = rest[~ok]
    for p in rest:
        relax, x[p] = optimizers[p]._least_relaxation((low[p], high[p]), inner_low[p], inner_up[p])
        if relax > 2e-4:  # the LP's optimum is 0 up to the margin it adds
            low[p], high[p] = low[p] - relax, high[p] + relax
            status[p] = "softened"
    lo, up = lower[:, None], upper[:, None]

    def cost(z):
        return (0.5 * np.einsum("pi,pij,pj->p", z, H, z) + np.sum(c * z, axis=1)
                - mu * np.sum(np.log(up - z) + np.log(z - lo), axis=1))

    iterations = np.zeros(P, dtype=int)
    done = np.zeros(P, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        f0 = cost(x)
        for it in range(1, max_newton + 1):
            iterations[~done] = it
            to_up, to_low = up - x, x - lo
            grad = _mv(H, x) + c + mu * (1.0 / to_up - 1.0 / to_low)
            hess = H.copy()
            hess[:, [0, 1], [0, 1]] += mu * (1.0 / to_up**2 + 1.0 / to_low**2)
            step = -_mv(_inv2(hess), grad)
            gx = np.einsum("pki,pi->pk", G, x)
            leaves = ~done & ~_rows_ok(gx + np.einsum("pki,pi->pk", G, step), low, high, _FEASIBILITY)
            if leaves.any():
                q = np.flatnonzero(leaves)
                qp_calls[q] += 1
                guess, solved = _qp_by_guess(hess[q], grad[q], G[q], low[q] - gx[q], high[q] - gx[q])
                step[q[solved]] = guess[solved]
                for p in q[~solved]:  # the solver decides
                    s = optimizers[p]._qp(hess[p], grad[p], (low[p] - gx[p], high[p] - gx[p]))
                    if s is None:  # keep the feasible iterate, flag it
                        status[p] = "inexact" if status[p] == "optimal" else status[p]
                        done[p] = True
                    else:
                        step[p] = s
            decrement = -np.sum(grad * step, axis=1)
            done |= decrement <= 2 * tol * np.maximum(1.0, np.abs(f0))
            if done.all():
                break
            damped_update(x, f0, step, to_up, to_low, decrement, ~done, cost)
    return BatchResult(x[:, 0], status, iterations, qp_calls)


def damped_update(x: np.ndarray, f0: np.ndarray, step: np.ndarray, to_up: np.ndarray, to_low: np.ndarray,
                  decrement: np.ndarray, going: np.ndarray, cost) -> None:
    """The Newton update of `MoveOptimizer._solve_barrier` for the `going` problems, in place:
    fraction-to-boundary step length, Armijo backtracking (halving), x += t step, f0 = cost(x).
    The accepted trial's cost is the new iterate's (x + t step is computed the same way)."""
    limit_up = np.where(step > 0, to_up / step, np.inf).min(axis=1)
    limit_low = np.where(step < 0, to_low / -step, np.inf).min(axis=1)
    t = np.minimum(1.0, _FRACTION_TO_BOUNDARY * np.minimum(limit_up, limit_low))
    search = going.copy()
    while True:
        trial = cost(x + t[:, None] * step)
        search &= (trial > f0 - 0.25 * t * decrement) & (t > 1e-12)
        if not search.any():
            break
        t[search] *= 0.5
    x[going] += t[going, None] * step[going]
    f0[going] = trial[going]
