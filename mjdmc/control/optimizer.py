"""Per-axis move optimisation (5.9)/(5.10): tracking + move suppression + input-rate limits.

Cost over the n_u moves du (the 1/2 factors of (5.9)):

    J(du) = 1/2 |G du - e|^2 + 1/2 du^T R du + B(du)
          = 1/2 du^T H du - (G^T e)^T du + const + B(du),

subject to output constraints  lo <= G du <= hi  ((5.4)-(5.5): with x_max,
x_min the bounds on the predicted output and f the free response,
hi = x_max - f, lo = x_min - f; +-inf where inactive).

Input-rate limits, two modes:

* ``"barrier"`` (the thesis, (5.6)): B(du) = -mu sum_q [ln(ub - du_q) +
  ln(du_q - lb)].  The barrier is not a QP term (BRIEF §7), so we minimise
  J by damped Newton steps.  Phase 1 finds a start strictly inside the
  bounds (shrunk by 0.1 %) that satisfies the output rows: the clipped
  unconstrained optimum, du = 0, or the clipped optimum of the quadratic
  cost under the rows alone (a verified active-set guess) when one of them
  does, else the LP below.  Each Newton step is the QP of
  J's quadratic model (barrier Hessian mu (1/(ub-du)^2 + 1/(du-lb)^2) on the
  diagonal) under the output constraints; when the unconstrained Newton step
  (a 2x2 solve) already satisfies them it is that QP's solution and no
  solver is called.  A fraction-to-boundary rule and Armijo backtracking
  keep du strictly inside (lb, ub).
* ``"hard"``: plain QP, lb <= du <= ub as hard bounds (one solver call).

The bounds lb, ub are the same for every move q (5.7)-(5.8), computed by the
caller so that the whole command u_f + u^- + du_1 stays within the limits.

Infeasible output constraints (they conflict with each other or with the
rate bounds) are softened deliberately, never dropped: a linear programme
(HiGHS through `highspy`, `mjdmc.control.relaxation`) finds the least uniform relaxation
s* >= 0 such that lo - s* <= G du <= hi + s* has a solution within the
bounds (the smallest worst-case violation of the predicted output bounds,
in the output's unit), then the problem is solved with the relaxed rows.
The solution reports status "softened" and its relaxation; the controller
counts it as a QP failure (BRIEF §9).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.control.active_set import verified_solution
from mjdmc.control.dynamic_matrix import AxisDmcModel
from mjdmc.control.qp_backend import check_solver, make_backend
from mjdmc.control.relaxation import RelaxationLp
from mjdmc.errors import ConfigError, SimulationError

INPUT_CONSTRAINT_MODES = ("barrier", "hard")
_INTERIOR = 1e-3  # phase-1 bounds are shrunk by this fraction of (ub - lb)
_FRACTION_TO_BOUNDARY = 0.99
_FEASIBILITY = 1e-7  # tolerance on output rows when accepting an unconstrained Newton step

__all__ = ["INPUT_CONSTRAINT_MODES", "MoveOptimizer", "MoveSolution", "check_solver"]


@dataclass(frozen=True)
class MoveSolution:
    """Result of one axis optimisation.

    Attributes:
        moves: (n_u,) optimal du; only moves[0] is applied.
        status: "optimal"; "softened" when the output constraints were
            infeasible and relaxed by `relaxation` for this step; "inexact"
            when a Newton QP failed and the last feasible iterate was kept.
        newton_iterations: Newton steps taken (0 in "hard" mode).
        qp_calls: calls to the QP solver.
        relaxation: s* (0 unless softened).
    """

    moves: np.ndarray
    status: str
    newton_iterations: int
    qp_calls: int
    relaxation: float = 0.0


class MoveOptimizer:
    """Solves one axis' move problem; the fixed matrices come from `AxisDmcModel`."""

    def __init__(self, model: AxisDmcModel, mode: str = "barrier", barrier_weight: float = 1.0,
                 solver: str = "proxqp", tolerance: float = 1e-10, max_newton: int = 50):
        if mode not in INPUT_CONSTRAINT_MODES:
            raise ConfigError(f"control.input_constraint: expected one of {INPUT_CONSTRAINT_MODES}, got {mode!r}")
        if not (np.isfinite(barrier_weight) and barrier_weight >= 0):
            raise ConfigError(f"control.barrier_weight: expected a number >= 0, got {barrier_weight}")
        self.model = model
        self.mode = mode
        self.mu = float(barrier_weight)
        self.solver = check_solver(solver)
        self.backend = make_backend(solver, model.G)
        self.tolerance = tolerance
        self.max_newton = max_newton
        self._qp_calls = 0
        self._relaxation: RelaxationLp | None = None

    # -- public -------------------------------------------------------------------------
    def solve(self, error: np.ndarray, lower: float, upper: float,
              rows_low: np.ndarray | None = None, rows_high: np.ndarray | None = None) -> MoveSolution:
        """Optimal moves for tracking error e = sp - free (n_p,), rate bounds [lower, upper],
        optional output rows rows_low <= G du <= rows_high (n_p each, +-inf where inactive)."""
        if not lower < upper:
            raise SimulationError(f"move bounds are empty: lower {lower} >= upper {upper}")
        self._qp_calls = 0
        c = -(self.model.G.T @ error)
        rows = None
        if rows_low is not None and (np.isfinite(rows_low).any() or np.isfinite(rows_high).any()):
            rows = (np.asarray(rows_low, dtype=float), np.asarray(rows_high, dtype=float))
        if self.mode == "hard":
            return self._solve_hard(c, lower, upper, rows)
        if self.mu == 0.0:
            return self._solve_no_barrier(c, rows)
        return self._solve_barrier(c, lower, upper, rows)

    # -- helpers ------------------------------------------------------------------------
    def _qp(self, H, g, rows, lb=None, ub=None) -> np.ndarray | None:
        self._qp_calls += 1
        n_p = self.model.n_p
        low, high = rows if rows is not None else (np.full(n_p, -np.inf), np.full(n_p, np.inf))
        return self.backend.solve(H, g, low, high, lb, ub)

    def _solution(self, moves, status, iterations=0, relaxation=0.0) -> MoveSolution:
        return MoveSolution(np.asarray(moves, dtype=float), status, iterations, self._qp_calls, relaxation)

    def _least_relaxation(self, rows, lower, upper) -> tuple[float, np.ndarray]:
        """Smallest s >= 0 with rows relaxed by s feasible for some du in [lower, upper]^n_u, and that du
        (`mjdmc.control.relaxation`: HiGHS, exact and robust on these tiny, badly scaled problems)."""
        if self._relaxation is None:
            self._relaxation = RelaxationLp(self.model.G)
        s, x = self._relaxation.solve(rows[0], rows[1], lower, upper)
        # a little more than the optimum (1e-4 in the output's unit), so that the relaxed set has an interior
        return s * (1 + 1e-6) + 1e-4, np.clip(x, lower, upper)

    def _rows_optimum(self, c, rows) -> np.ndarray | None:
        """The quadratic cost's minimiser under the output rows alone (no rate bounds), when a
        verified active-set guess finds it (`mjdmc.control.active_set`): a phase-1 candidate."""
        found = verified_solution(self.model.hessian, c, self.model.G, rows[0], rows[1], [])
        return None if found is None else found[0]

    @staticmethod
    def _relaxed(rows, s):
        return rows[0] - s, rows[1] + s

    # -- modes --------------------------------------------------------------------------
    def _feasible(self, rows, lower, upper, candidates) -> tuple[bool, float, np.ndarray | None]:
        """Do the rows admit a du in [lower, upper]^n_u?  (feasible, relaxation, start).

        Cheap candidates are tried first; only if none satisfies the rows does the LP decide.
        (QP solvers are never handed an infeasible problem: ProxSuite neither detects these
        reliably nor fails fast on them.)"""
        G = self.model.G
        for x in candidates:
            if callable(x):  # computed only when the cheaper candidates failed
                x = x()
                if x is None:
                    continue
            x = np.clip(x, lower, upper)
            gx = G @ x
            if np.all(gx <= rows[1] + _FEASIBILITY) and np.all(gx >= rows[0] - _FEASIBILITY):
                return True, 0.0, x
        relax, x = self._least_relaxation(rows, lower, upper)
        if relax <= 2e-4:  # the LP's optimum is 0 up to the margin it adds
            return True, 0.0, x
        return False, relax, x

    def _solve_hard(self, c, lower, upper, rows) -> MoveSolution:
        n = self.model.n_u
        lb, ub = np.full(n, lower), np.full(n, upper)
        status, relax, fallback = "optimal", 0.0, None
        if rows is not None:
            feasible, relax, fallback = self._feasible(rows, lower, upper, [np.zeros(n)])
            if not feasible:
                rows, status = self._relaxed(rows, relax), "softened"
        x = self._qp(self.model.hessian, c, rows, lb, ub)
        if x is None:
            if fallback is None:
                raise SimulationError("QP solver failed on a box-constrained move problem")
            # keep the phase-1 point (feasible, or least violation), and say so
            x, status = fallback, ("inexact" if status == "optimal" else status)
        # the clip removes the solver's residual (<= its tolerance) so the limits hold exactly
        return self._solution(np.clip(x, lower, upper), status, relaxation=relax)

    def _solve_no_barrier(self, c, rows) -> MoveSolution:
        x = np.linalg.solve(self.model.hessian, -c)
        if rows is None:
            return self._solution(x, "optimal")
        x = self._qp(self.model.hessian, c, rows)
        if x is None:
            raise SimulationError("QP solver failed on an unbounded problem with output constraints")
        return self._solution(x, "optimal")

    def _solve_barrier(self, c, lower, upper, rows) -> MoveSolution:
        H, mu, n, G = self.model.hessian, self.mu, self.model.n_u, self.model.G
        margin = _INTERIOR * (upper - lower)
        inner_low, inner_up = lower + margin, upper - margin
        status, relax = "optimal", 0.0
        x = np.clip(np.linalg.solve(H, -c), inner_low, inner_up)
        if rows is not None:
            # phase 1: a start inside the bounds that satisfies the rows (relaxed if need be)
            feasible, relax, x = self._feasible(rows, inner_low, inner_up,
                                                [x, np.zeros(n), lambda: self._rows_optimum(c, rows)])
            if not feasible:
                rows, status = self._relaxed(rows, relax), "softened"

        def cost(z):
            return 0.5 * z @ H @ z + c @ z - mu * np.sum(np.log(upper - z) + np.log(z - lower))

        iterations = 0
        f0 = cost(x)
        diagonal = np.diag_indices(n)
        for iterations in range(1, self.max_newton + 1):
            to_up, to_low = upper - x, x - lower
            grad = H @ x + c + mu * (1.0 / to_up - 1.0 / to_low)
            hess = H.copy()
            hess[diagonal] += mu * (1.0 / to_up**2 + 1.0 / to_low**2)
            step = -np.linalg.solve(hess, grad)
            if rows is not None:
                pred = G @ (x + step)
                if (pred > rows[1] + _FEASIBILITY).any() or (pred < rows[0] - _FEASIBILITY).any():
                    # the unconstrained Newton step leaves the output constraints: solve the QP
                    gx = G @ x
                    step = self._qp(hess, grad, (rows[0] - gx, rows[1] - gx))
                    if step is None:  # the solver failed: keep the feasible iterate, flag it
                        status = "inexact" if status == "optimal" else status
                        break
            decrement = -grad @ step
            if decrement <= 2 * self.tolerance * max(1.0, abs(f0)):
                break
            t = 1.0
            up, down = step > 0, step < 0
            if up.any():
                t = min(t, _FRACTION_TO_BOUNDARY * np.min(to_up[up] / step[up]))
            if down.any():
                t = min(t, _FRACTION_TO_BOUNDARY * np.min(to_low[down] / -step[down]))
            trial = cost(x + t * step)
            while trial > f0 - 0.25 * t * decrement and t > 1e-12:
                t *= 0.5
                trial = cost(x + t * step)
            x = x + t * step
            f0 = trial  # the cost of the new iterate (x + t step, computed the same way)
        return self._solution(x, status, iterations, relax)
