"""Per-axis move optimisation (5.9)/(5.10): tracking + move suppression + input-rate limits.

Cost over the n_u moves Delta u (the 1/2 factors of (5.9)):

    J(du) = 1/2 |G du - e|^2 + 1/2 du^T R du + B(du)
          = 1/2 du^T H du - (G^T e)^T du + const + B(du),

subject to linear output constraints A du <= b (rows of +-G, (5.4)-(5.5)).

Input-rate limits, two modes:

* ``"barrier"`` (the thesis, (5.6)): B(du) = -mu sum_q [ln(ub - du_q) +
  ln(du_q - lb)].  The barrier is not a QP term (BRIEF §7), so we minimise
  J by damped Newton steps: each step solves the QP of the quadratic model
  of J (barrier Hessian mu (1/(ub-du)^2 + 1/(du-lb)^2) on the diagonal)
  under the output constraints, through qpsolvers; a fraction-to-boundary
  rule and Armijo backtracking keep du strictly inside (lb, ub).  A phase-1
  QP with bounds shrunk by 0.1 % finds a strictly interior, output-feasible
  start.  Without output constraints the Newton QP is unconstrained and is
  solved exactly by a 2x2 linear solve (the same step, no solver call).
* ``"hard"``: plain QP, lb <= du <= ub as hard bounds (one solver call).

The bounds lb, ub are the same for every move q (5.7)-(5.8), computed by the
caller so that the whole command u_f + u^- + du_1 stays within the limits.

Infeasible output constraints (they conflict with each other or with the
bounds) are softened by dropping them for this step; the solution reports
status "softened" and the controller counts it (BRIEF §9).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import qpsolvers

from mjdmc.control.dynamic_matrix import AxisDmcModel
from mjdmc.errors import ConfigError, SimulationError

INPUT_CONSTRAINT_MODES = ("barrier", "hard")
_INTERIOR = 1e-3  # phase-1 bounds are shrunk by this fraction of (ub - lb)
_FRACTION_TO_BOUNDARY = 0.99
#: Solver settings tighter than the defaults, so that hard bounds and output rows hold to ~1e-9.
_ACCURATE = {"proxqp": {"eps_abs": 1e-9, "eps_rel": 0.0}}


@dataclass(frozen=True)
class MoveSolution:
    """Result of one axis optimisation.

    Attributes:
        moves: (n_u,) optimal Delta u; only moves[0] is applied.
        status: "optimal", or "softened" when the output constraints were
            infeasible and dropped for this step.
        newton_iterations: Newton steps taken (0 in "hard" mode).
        qp_calls: calls to the QP solver.
    """

    moves: np.ndarray
    status: str
    newton_iterations: int
    qp_calls: int


def check_solver(name: str) -> str:
    if name not in qpsolvers.available_solvers:
        raise ConfigError(f"control.solver: expected one of the installed qpsolvers backends "
                          f"{sorted(qpsolvers.available_solvers)}, got {name!r}")
    return name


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
        self.tolerance = tolerance
        self.max_newton = max_newton
        self._qp_calls = 0

    # -- public -------------------------------------------------------------------------
    def solve(self, error: np.ndarray, lower: float, upper: float,
              A: np.ndarray | None = None, b: np.ndarray | None = None) -> MoveSolution:
        """Optimal moves for tracking error e = sp - free (n_p,), rate bounds [lower, upper]."""
        if not lower < upper:
            raise SimulationError(f"move bounds are empty: lower {lower} >= upper {upper}")
        self._qp_calls = 0
        c = -(self.model.G.T @ error)
        if A is not None and len(b) == 0:
            A = b = None
        if self.mode == "hard":
            return self._solve_hard(c, lower, upper, A, b)
        if self.mu == 0.0:
            return self._solve_no_barrier(c, A, b)
        return self._solve_barrier(c, lower, upper, A, b)

    # -- modes --------------------------------------------------------------------------
    def _qp(self, P, q, G=None, h=None, lb=None, ub=None) -> np.ndarray | None:
        self._qp_calls += 1
        return qpsolvers.solve_qp(P, q, G, h, lb=lb, ub=ub, solver=self.solver, **_ACCURATE.get(self.solver, {}))

    def _solution(self, moves, status, iterations=0) -> MoveSolution:
        return MoveSolution(np.asarray(moves, dtype=float), status, iterations, self._qp_calls)

    def _solve_hard(self, c, lower, upper, A, b) -> MoveSolution:
        n = self.model.n_u
        lb, ub = np.full(n, lower), np.full(n, upper)
        # the clip removes the solver's residual (<= its tolerance) so the limits hold exactly
        if A is not None:
            x = self._qp(self.model.hessian, c, A, b, lb, ub)
            if x is not None:
                return self._solution(np.clip(x, lower, upper), "optimal")
        x = self._qp(self.model.hessian, c, lb=lb, ub=ub)
        if x is None:
            raise SimulationError("QP solver failed on a box-constrained problem")
        return self._solution(np.clip(x, lower, upper), "optimal" if A is None else "softened")

    def _solve_no_barrier(self, c, A, b) -> MoveSolution:
        if A is None:
            return self._solution(np.linalg.solve(self.model.hessian, -c), "optimal")
        x = self._qp(self.model.hessian, c, A, b)
        if x is not None:
            return self._solution(x, "optimal")
        return self._solution(np.linalg.solve(self.model.hessian, -c), "softened")

    def _solve_barrier(self, c, lower, upper, A, b) -> MoveSolution:
        H, mu, n = self.model.hessian, self.mu, self.model.n_u
        margin = _INTERIOR * (upper - lower)
        status = "optimal"
        if A is None:
            x = np.clip(np.linalg.solve(H, -c), lower + margin, upper - margin)
        else:
            x = self._qp(H, c, A, b, np.full(n, lower + margin), np.full(n, upper - margin))
            if x is None:
                A = b = None
                status = "softened"
                x = np.clip(np.linalg.solve(H, -c), lower + margin, upper - margin)
            else:
                x = np.clip(x, lower + margin, upper - margin)

        def cost(z):
            return 0.5 * z @ H @ z + c @ z - mu * np.sum(np.log(upper - z) + np.log(z - lower))

        iterations = 0
        for iterations in range(1, self.max_newton + 1):
            to_up, to_low = upper - x, x - lower
            grad = H @ x + c + mu * (1.0 / to_up - 1.0 / to_low)
            hess = H + np.diag(mu * (1.0 / to_up**2 + 1.0 / to_low**2))
            if A is None:
                step = -np.linalg.solve(hess, grad)
            else:
                step = self._qp(hess, grad, A, b - A @ x)
                if step is None:  # numerically lost the interior: keep the feasible iterate
                    break
            decrement = -grad @ step
            if decrement <= 2 * self.tolerance * max(1.0, abs(cost(x))):
                break
            t = 1.0
            up, down = step > 0, step < 0
            if up.any():
                t = min(t, _FRACTION_TO_BOUNDARY * np.min(to_up[up] / step[up]))
            if down.any():
                t = min(t, _FRACTION_TO_BOUNDARY * np.min(to_low[down] / -step[down]))
            f0 = cost(x)
            while cost(x + t * step) > f0 - 0.25 * t * decrement and t > 1e-12:
                t *= 0.5
            x = x + t * step
        return self._solution(x, status, iterations)
