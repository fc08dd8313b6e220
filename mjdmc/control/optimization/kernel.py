"""The move optimisation (5.9)/(5.10): one solver kernel for every batch of move problems.

Cost of each problem (`mjdmc.control.optimization.problem.MoveBatch`; the
1/2 factors of (5.9)):

    J(du) = 1/2 du' H du + c' du + B(du),   s.t.  low <= C du <= high,

with H = G'G + R and c = -G'e for the thesis' per-axis problems, and the
rows C the output constraints (5.4)-(5.5) (`mjdmc.control.dmc.problems`).

Input-rate limits, two modes (`KernelSettings.mode`):

* ``"barrier"`` (the thesis, (5.6)): B(du) = -mu sum_q [ln(ub_q - du_q) +
  ln(du_q - lb_q)].  The barrier is not a QP term, so J is minimised by
  damped Newton steps.  Phase 1 finds a start strictly inside the box
  (shrunk by `interior` of its width) that satisfies the rows: the clipped
  unconstrained optimum, du = 0, or the clipped optimum of the quadratic
  cost under the rows alone (a verified active-set guess) when one of them
  does, else the relaxation LP below.  Each Newton step is the QP of J's
  quadratic model (barrier Hessian mu (1/(ub-du)^2 + 1/(du-lb)^2) on the
  diagonal) under the rows; when the unconstrained Newton step already
  satisfies them it is that QP's solution and no solver is called, else a
  verified active-set guess (`active_set`), else the problem slot's QP
  backend (`qp_backend`: ProxSuite by default).  A fraction-to-boundary
  rule and Armijo backtracking keep du strictly inside (lb, ub).  With
  mu = 0 the problem is the plain QP without the box.
* ``"hard"``: plain QP, lb <= du <= ub as hard bounds (one solver call).

Infeasible rows (they conflict with each other or with the rate box) are
softened deliberately, never dropped: a linear programme (HiGHS,
`relaxation`) finds the least uniform relaxation s* >= 0 such that
low - s* <= C du <= high + s* has a solution within the box (the smallest
worst-case violation of the predicted output bounds, in the output's
unit); the problem is then solved on the relaxed rows and reports status
"softened" (the metric `softened_problems`).  A QP the solver fails on
reports "inexact": the last feasible iterate is kept (the metric
`qp_failures`).

The barrier mode also exists compiled (`mjdmc.control.optimization.compiled`,
route "compiled", ours: the same steps one problem at a time, with its own
QP and LP solvers), the default route of every problem in the barrier mode
with mu > 0 (`control.solver`, `control.coupled_solver`).

The kernel works on a batch of B problems of one shape at once (masks
freeze the converged ones, so each problem takes exactly the iterates it
would take alone); a single problem is a batch of one.  Both engines of the
DMC team (`mjdmc.control.multiagent.team`) call it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mjdmc.control.optimization.active_set import rows_satisfied, verified_solution
from mjdmc.control.optimization.linalg import add_to_diagonal, matvec, quadratic, row_sum, rows_times, solve
from mjdmc.control.optimization.problem import BatchSolution, MoveBatch
from mjdmc.control.optimization.qp_backend import check_solver, make_backend
from mjdmc.control.optimization.relaxation import RelaxationLp
from mjdmc.errors import ConfigError, SimulationError

INPUT_CONSTRAINT_MODES = ("barrier", "hard")
#: the route of `control.solver` / `control.coupled_solver` that solves the barrier mode compiled
#: (`mjdmc.control.optimization.compiled`, ours) instead of through a qpsolvers backend
COMPILED = "compiled"

__all__ = ["COMPILED", "INPUT_CONSTRAINT_MODES", "KernelSettings", "ProblemSlot", "check_bounds", "check_route", "check_solver",
           "solve_moves"]


@dataclass(frozen=True)
class KernelSettings:
    """How the move problems are solved.

    Attributes:
        mode: "barrier" (5.6) or "hard" (box as hard bounds).
        barrier_weight: mu of (5.6), >= 0.
        tolerance: Newton stopping test, decrement <= 2 tolerance max(1, |J|).
        max_newton: Newton iterations at most.
        interior: phase 1 shrinks the box by this fraction of its width.
        fraction_to_boundary: a Newton step goes at most this far towards the box.
        armijo: sufficient-decrease factor of the backtracking line search.
        feasibility: tolerance on the rows when accepting a point without a solver.
        relaxation_threshold: an LP optimum at or below this [output unit] counts as feasible
            (the LP adds a margin of 1e-4 so that the relaxed set has an interior).
    """

    mode: str = "barrier"
    barrier_weight: float = 1.0
    tolerance: float = 1e-10
    max_newton: int = 50
    interior: float = 1e-3
    fraction_to_boundary: float = 0.99
    armijo: float = 0.25
    feasibility: float = 1e-7
    relaxation_threshold: float = 2e-4

    def __post_init__(self) -> None:
        if self.mode not in INPUT_CONSTRAINT_MODES:
            raise ConfigError(f"control.input_constraint: expected one of {INPUT_CONSTRAINT_MODES}, "
                              f"got {self.mode!r}")
        if not (np.isfinite(self.barrier_weight) and self.barrier_weight >= 0):
            raise ConfigError(f"control.barrier_weight: expected a number >= 0, got {self.barrier_weight}")


def check_route(name: str, key: str, settings: KernelSettings) -> str:
    """`name` if it solves problems under `settings`: "compiled" (the barrier mode with mu > 0 only) or
    an installed qpsolvers backend; else a one-line ConfigError naming `key`."""
    if name != COMPILED:
        return check_solver(name, key)
    if settings.mode != "barrier" or not settings.barrier_weight > 0:
        raise ConfigError(f"{key}: {COMPILED!r} solves the barrier mode with barrier_weight > 0 only, got "
                          f"input_constraint={settings.mode!r}, barrier_weight={settings.barrier_weight}")
    return name


class ProblemSlot:
    """The persistent solver state of one problem slot (an agent's axis, or its coupled x-y-z problem):
    its QP backend (warm starts, working set) and, when first needed, its relaxation LP."""

    def __init__(self, solver: str = "proxqp"):
        self.qp = make_backend(solver)
        self._lp: RelaxationLp | None = None

    def least_relaxation(self, C: np.ndarray, low: np.ndarray, high: np.ndarray, lower: np.ndarray,
                         upper: np.ndarray) -> tuple[float, np.ndarray]:
        """Smallest s >= 0 with the rows relaxed by s feasible for some du in the box, and that du."""
        if self._lp is None:
            self._lp = RelaxationLp()
        s, x = self._lp.solve(C, low, high, lower, upper)
        # a little more than the optimum (1e-4 in the output's unit), so that the relaxed set has an interior
        return s * (1 + 1e-6) + 1e-4, np.clip(x, lower, upper)


def check_bounds(batch: MoveBatch) -> None:
    """SimulationError naming the first problem whose rate box is empty (lower >= upper somewhere)."""
    if not np.all(batch.lower < batch.upper):
        b = int(np.flatnonzero(~(batch.lower < batch.upper).all(axis=1))[0])
        raise SimulationError(f"move bounds are empty: lower {batch.lower[b]} >= upper {batch.upper[b]}")


def solve_moves(batch: MoveBatch, slots: Sequence[ProblemSlot], settings: KernelSettings = KernelSettings()
                ) -> BatchSolution:
    """Solve the B problems of `batch`; `slots[b]` holds problem b's persistent solvers."""
    if batch.size == 0:
        return BatchSolution.empty(0, batch.n)
    check_bounds(batch)
    if settings.mode == "hard":
        return _solve_hard(batch, slots, settings)
    if settings.barrier_weight == 0.0:
        return _solve_plain(batch, slots)
    return _solve_barrier(batch, slots, settings)


def _solve_plain(batch: MoveBatch, slots) -> BatchSolution:
    """mu = 0: the unconstrained optimum, or the QP under the rows (no box)."""
    out = BatchSolution.empty(batch.size, batch.n)
    out.moves[:] = solve(batch.hessian, -batch.linear)
    if batch.rows is not None:
        rows = batch.rows
        for b in range(batch.size):
            x = slots[b].qp.solve(batch.hessian[b], batch.linear[b], rows.matrix[b], rows.low[b], rows.high[b])
            if x is None:
                raise SimulationError("QP solver failed on an unbounded problem with output constraints")
            out.moves[b], out.qp_calls[b] = x, 1
    return out


def _solve_hard(batch: MoveBatch, slots, settings: KernelSettings) -> BatchSolution:
    """The box as hard bounds: one QP per problem (after softening infeasible rows)."""
    out = BatchSolution.empty(batch.size, batch.n)
    for b in range(batch.size):
        H, c, lb, ub = batch.hessian[b], batch.linear[b], batch.lower[b], batch.upper[b]
        if batch.rows is None:
            C, low, high = np.zeros((1, batch.n)), np.array([-np.inf]), np.array([np.inf])
        else:
            C, low, high = batch.rows.matrix[b], batch.rows.low[b].copy(), batch.rows.high[b].copy()
        fallback = None
        if batch.rows is not None:
            zero = np.clip(np.zeros(batch.n), lb, ub)
            if rows_satisfied((C @ zero)[None], low[None], high[None], settings.feasibility)[0]:
                fallback = zero
            else:
                relax, fallback = slots[b].least_relaxation(C, low, high, lb, ub)
                if relax > settings.relaxation_threshold:
                    low, high = low - relax, high + relax
                    out.status[b], out.relaxation[b] = "softened", relax
        x = slots[b].qp.solve(H, c, C, low, high, lb, ub)
        out.qp_calls[b] = 1
        if x is None:
            if fallback is None:
                raise SimulationError("QP solver failed on a box-constrained move problem")
            # keep the phase-1 point (feasible, or least violation), and say so
            x = fallback
            out.status[b] = "inexact" if out.status[b] == "optimal" else out.status[b]
            out.failed[b] = True
        # the clip removes the solver's residual (<= its tolerance) so the limits hold exactly
        out.moves[b] = np.clip(x, lb, ub)
    return out


def _solve_barrier(batch: MoveBatch, slots, settings: KernelSettings) -> BatchSolution:
    H, c, lower, upper = batch.hessian, batch.linear, batch.lower, batch.upper
    mu, tol, feasibility = settings.barrier_weight, settings.tolerance, settings.feasibility
    out = BatchSolution.empty(batch.size, batch.n)
    margin = settings.interior * (upper - lower)
    inner_low, inner_up = lower + margin, upper - margin
    x = np.clip(solve(H, -c), inner_low, inner_up)
    rows = batch.rows
    if rows is not None:
        C, low, high = rows.matrix, rows.low.copy(), rows.high.copy()
        x = _phase_one(x, H, c, C, low, high, inner_low, inner_up, slots, settings, out)

    def cost(z):
        return 0.5 * quadratic(H, z) + row_sum(c * z) - mu * row_sum(np.log(upper - z) + np.log(z - lower))

    iterations = out.newton_iterations
    done = np.zeros(batch.size, dtype=bool)
    # a vanishing step component makes to_up / step overflow to inf in the step-length limit, which
    # is then the right answer (no limit); the log barrier's log(0) and 0 / 0 are handled likewise
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        f0 = cost(x)
        for it in range(1, settings.max_newton + 1):
            iterations[~done] = it
            to_up, to_low = upper - x, x - lower
            inv_up, inv_low = 1.0 / to_up, 1.0 / to_low
            grad = matvec(H, x) + c + mu * (inv_up - inv_low)
            hess = H.copy()
            add_to_diagonal(hess, mu * (inv_up * inv_up + inv_low * inv_low))
            step = -solve(hess, grad)
            if rows is not None:
                gx = rows_times(C, x)
                leaves = ~done & ~rows_satisfied(gx + rows_times(C, step), low, high, feasibility)
                if leaves.any():
                    # the unconstrained Newton step leaves the rows: the QP of the quadratic model decides
                    q = np.flatnonzero(leaves)
                    out.qp_calls[q] += 1
                    guess, solved, _ = verified_solution(hess[q], grad[q], C[q], low[q] - gx[q], high[q] - gx[q])
                    step[q[solved]] = guess[solved]
                    for p in q[~solved]:  # the solver decides
                        s = slots[p].qp.solve(hess[p], grad[p], C[p], low[p] - gx[p], high[p] - gx[p])
                        if s is None:  # keep the feasible iterate, flag it
                            out.status[p] = "inexact" if out.status[p] == "optimal" else out.status[p]
                            out.failed[p] = True
                            done[p] = True
                        else:
                            step[p] = s
            decrement = -row_sum(grad * step)
            done |= decrement <= 2 * tol * np.maximum(1.0, np.abs(f0))
            if done.all():
                break
            _damped_update(x, f0, step, to_up, to_low, decrement, ~done, cost, settings)
    out.moves[:] = x
    return out


def _phase_one(x, H, c, C, low, high, inner_low, inner_up, slots, settings: KernelSettings,
               out: BatchSolution) -> np.ndarray:
    """A start strictly inside the box that satisfies the rows (which are relaxed in place, and the
    problem marked "softened", where none does): the clipped unconstrained optimum x, else du = 0,
    else the clipped optimum under the rows alone, else the relaxation LP."""
    feasibility = settings.feasibility
    feasible = rows_satisfied(rows_times(C, x), low, high, feasibility)
    zero = np.clip(np.zeros_like(x), inner_low, inner_up)
    use_zero = ~feasible & rows_satisfied(rows_times(C, zero), low, high, feasibility)
    x = np.where(use_zero[:, None], zero, x)
    rest = np.flatnonzero(~feasible & ~use_zero)
    if len(rest):
        guess, solved, _ = verified_solution(H[rest], c[rest], C[rest], low[rest], high[rest])
        guess = np.clip(guess, inner_low[rest], inner_up[rest])
        ok = solved & rows_satisfied(rows_times(C[rest], guess), low[rest], high[rest], feasibility)
        x[rest[ok]] = guess[ok]
        rest = rest[~ok]
    for p in rest:
        relax, x[p] = slots[p].least_relaxation(C[p], low[p], high[p], inner_low[p], inner_up[p])
        if relax > settings.relaxation_threshold:  # the LP's optimum is 0 up to the margin it adds
            low[p], high[p] = low[p] - relax, high[p] + relax
            out.status[p], out.relaxation[p] = "softened", relax
    return x


def _damped_update(x: np.ndarray, f0: np.ndarray, step: np.ndarray, to_up: np.ndarray, to_low: np.ndarray,
                   decrement: np.ndarray, going: np.ndarray, cost, settings: KernelSettings) -> None:
    """The Newton update of the `going` problems, in place: fraction-to-boundary step length, Armijo
    backtracking (halving), x += t step, f0 = cost(x)."""
    limit_up = np.where(step > 0, to_up / step, np.inf).min(axis=1)
    limit_low = np.where(step < 0, to_low / -step, np.inf).min(axis=1)
    t = np.minimum(1.0, settings.fraction_to_boundary * np.minimum(limit_up, limit_low))
    search = going.copy()
    while True:
        trial = cost(x + t[:, None] * step)
        search &= (trial > f0 - settings.armijo * t * decrement) & (t > 1e-12)
        if not search.any():
            break
        t[search] *= 0.5
    x[going] += t[going, None] * step[going]
    f0[going] = trial[going]
