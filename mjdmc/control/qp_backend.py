"""QP solvers for the per-axis move problems.

Every QP here has the same shape, fixed for one agent and axis:

    minimise 1/2 x^T H x + g^T x   s.t.  l <= C x <= u,  lb <= x <= ub,

with C = G (the n_p x n_u dynamic matrix, constant) and +-inf in l, u where
a row is inactive.

* `ProxqpBackend` (solver "proxqp", the default): one persistent
  `proxsuite.proxqp.dense.QP` per agent and axis, built with C = G and box
  constraints, then updated in place (H, g, l, u, box) and warm-started
  from its previous solution; rebuilt cold after a failed solve (a failure
  leaves a warm start that makes the next, feasible, problem fail too).  Its infeasibility thresholds are tightened
  (`eps_primal_inf`, `eps_dual_inf` = 1e-12): with the defaults ProxSuite
  reports these well-posed but badly scaled problems (rows of G from 6e-4
  to 0.7) as primal infeasible after 3 iterations; the functional
  `proxqp.dense.solve` that qpsolvers calls cannot change them.
* `QpsolversBackend` (any other installed qpsolvers backend by name): a
  fresh `qpsolvers.solve_qp` call with the finite rows only.
"""

from __future__ import annotations

import numpy as np
import qpsolvers

from mjdmc.errors import ConfigError

BIG = 1e20  # ProxSuite's stand-in for an infinite bound


def check_solver(name: str) -> str:
    if name not in qpsolvers.available_solvers:
        raise ConfigError(f"control.solver: expected one of the installed qpsolvers backends "
                          f"{sorted(qpsolvers.available_solvers)}, got {name!r}")
    return name


class QpsolversBackend:
    """Generic route: `qpsolvers.solve_qp` with the finite rows of C."""

    def __init__(self, solver: str, C: np.ndarray):
        self.solver = check_solver(solver)
        self.C = C

    def solve(self, H, g, l, u, lb=None, ub=None) -> np.ndarray | None:
        up, low = np.isfinite(u), np.isfinite(l)
        G = np.vstack([self.C[up], -self.C[low]]) if (up.any() or low.any()) else None
        h = np.concatenate([u[up], -l[low]]) if G is not None else None
        return qpsolvers.solve_qp(H, g, G, h, lb=lb, ub=ub, solver=self.solver)


class ProxqpBackend:
    """Persistent, warm-started ProxSuite dense QP with C fixed at construction."""

    def __init__(self, C: np.ndarray, eps_abs: float = 1e-7):
        from proxsuite import proxqp

        self._proxqp = proxqp
        self.C = np.ascontiguousarray(C, dtype=float)
        self._n, self._m = C.shape[1], C.shape[0]
        self.eps_abs = eps_abs
        self._qp = None
        self.failures = 0

    def _new_qp(self):
        proxqp = self._proxqp
        qp = proxqp.dense.QP(self._n, 0, self._m, box_constraints=True)
        settings = qp.settings
        settings.eps_abs = self.eps_abs
        settings.eps_rel = 0.0
        settings.eps_primal_inf = 1e-12
        settings.eps_dual_inf = 1e-12
        # caps on outer and inner iterations: a failure (reported, counted) in ~0.1 s rather than
        # a stall (with the defaults one such problem took 460 s)
        settings.max_iter = 200
        settings.max_iter_in = 200
        # must be chosen before init() (ProxSuite 0.7-0.8 crashes if changed between init and solve)
        settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        return qp

    def solve(self, H, g, l, u, lb=None, ub=None) -> np.ndarray | None:
        l = np.where(np.isfinite(l), l, -BIG)
        u = np.where(np.isfinite(u), u, BIG)
        lb = np.full(self._n, -BIG) if lb is None else np.where(np.isfinite(lb), lb, -BIG)
        ub = np.full(self._n, BIG) if ub is None else np.where(np.isfinite(ub), ub, BIG)
        if self._qp is None:
            self._qp = self._new_qp()
            self._qp.init(H, g, None, None, self.C, l, u, lb, ub)
        else:
            self._qp.update(H=H, g=g, l=l, u=u, l_box=lb, u_box=ub, update_preconditioner=False)
        self._qp.solve()
        if self._qp.results.info.status != self._proxqp.QPSolverOutput.PROXQP_SOLVED:
            # a failed solve poisons the warm start: the next call starts from a fresh problem
            self._qp = None
            self.failures += 1
            return None
        return self._qp.results.x.copy()


def make_backend(solver: str, C: np.ndarray):
    """The backend for a qpsolvers solver name."""
    check_solver(solver)
    return ProxqpBackend(C) if solver == "proxqp" else QpsolversBackend(solver, C)
