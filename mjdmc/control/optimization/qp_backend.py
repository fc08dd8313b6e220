"""QP solvers for the move problems' subproblems, one persistent object per problem slot.

Every QP here has the shape

    minimise 1/2 x^T H x + g^T x   s.t.  l <= C x <= u,  lb <= x <= ub,

with +-inf in l, u where a row is inactive.  C is given with every call: for
the thesis' per-axis problems it is the dynamic matrix G (constant), for a
rule that couples axes it changes from step to step.

* `ProxqpBackend` (solver "proxqp", the NumPy kernel's default backend): persistent
  `proxsuite.proxqp.dense.QP` objects, updated in place (H, g, C, l, u,
  box) and warm-started from the previous solution; rebuilt cold after a
  failed solve (a failure leaves a warm start that makes the next, feasible,
  problem fail too).  Its infeasibility thresholds are tightened
  (`eps_primal_inf`, `eps_dual_inf` = 1e-12): with the defaults ProxSuite
  reports these well-posed but badly scaled problems (rows of G from 6e-4
  to 0.7) as primal infeasible after 3 iterations; the functional
  `proxqp.dense.solve` that qpsolvers calls cannot change them.
  Working set (exact, on by default): most rows are redundant (neighbouring
  rows of G are nearly parallel), and ProxSuite's cost grows with the number
  of rows (docs/dmc.md, "Measurements behind the implementation").  So the QP is first solved
  with a few rows - the previous solution's active rows and those the
  box-constrained optimum violates most - and rows still violated by the
  solution are added until none is (at most `MAX_ROUNDS` rounds, else the
  full problem).  A solution of the reduced problem that satisfies every row
  is the solution of the full one (its feasible set is a subset).  The
  reduced QPs of two variables (the per-axis problems, n_u = 2) are solved
  exactly by enumeration (`mjdmc.control.optimization.small_qp`), not by
  ProxSuite, whose iterations can stall on such tiny, badly scaled problems.  Before
  any of this, when the QP has rows only (the barrier's Newton steps), the
  previous solve's active rows are tried as a verified active-set guess
  (`mjdmc.control.optimization.active_set`).
* `DaqpBackend` (solver "daqp", the default of the coupled problems): DAQP
  called directly with exactly the arrays that `qpsolvers.solve_qp(...,
  solver="daqp")` hands it (the finite rows stacked one-sided, the box as
  DAQP's simple bounds), so its answers are bit for bit qpsolvers' without
  qpsolvers' per-call overhead (docs/dmc.md, "Measurements behind the implementation").
* `QpsolversBackend` (any other installed qpsolvers backend by name): a
  fresh `qpsolvers.solve_qp` call with the finite rows only.
"""

from __future__ import annotations

import importlib.util
from ctypes import c_int

import numpy as np

from mjdmc.control.optimization.active_set import ROW_TOLERANCE, verified_solution
from mjdmc.control.optimization.small_qp import MAX_ROWS, two_variable_qp
from mjdmc.errors import ConfigError
from mjdmc.lazy import lazy_module

qpsolvers = lazy_module("qpsolvers")

BIG = 1e20  # ProxSuite's stand-in for an infinite bound
ADD_PER_ROUND = 4  # most violated rows added to the working set per round
MAX_ROUNDS = 12


#: the backends called directly (not through qpsolvers), and the module each needs
DIRECT = {"proxqp": "proxsuite", "daqp": "daqp"}


def check_solver(name: str, key: str = "control.solver") -> str:
    """`name` if it is an installed qpsolvers backend, else a one-line ConfigError naming `key`.  The
    backends of DIRECT are checked by their module alone, without importing qpsolvers and SciPy."""
    if name in DIRECT and importlib.util.find_spec(DIRECT[name]) is not None:
        return name
    if name not in qpsolvers.available_solvers:
        raise ConfigError(f"{key}: expected one of the installed qpsolvers backends "
                          f"{sorted(qpsolvers.available_solvers)}, got {name!r}")
    return name


class QpsolversBackend:
    """Generic route: `qpsolvers.solve_qp` with the finite rows of C."""

    def __init__(self, solver: str):
        self.solver = check_solver(solver)

    def solve(self, H, g, C, l, u, lb=None, ub=None) -> np.ndarray | None:
        G, h = _one_sided(C, l, u)
        return qpsolvers.solve_qp(H, g, G, h, lb=lb, ub=ub, solver=self.solver)


def _one_sided(C: np.ndarray, l: np.ndarray, u: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The finite sides of l <= C x <= u as G x <= h (the upper sides, then the lower ones negated),
    or (None, None) when every side is infinite."""
    up, low = np.isfinite(u), np.isfinite(l)
    if not (up.any() or low.any()):
        return None, None
    return np.vstack([C[up], -C[low]]), np.concatenate([u[up], -l[low]])


DAQP_INFINITY = 1e30  # the unbounded side of DAQP's rows, as qpsolvers gives it


class DaqpBackend:
    """DAQP without qpsolvers in between: the arrays and flags of qpsolvers' DAQP interface
    (qpsolvers 4: `qpsolvers.solvers.daqp_.daqp_solve_problem`), no per-call Problem object."""

    def __init__(self):
        import daqp

        self.solver = "daqp"
        self._solve = daqp.solve

    def solve(self, H, g, C, l, u, lb=None, ub=None) -> np.ndarray | None:
        A, upper = _one_sided(C, l, u)
        if A is None:
            A, upper = np.zeros((0, len(g))), np.zeros(0)
        if lb is not None or ub is not None:  # the box first, as DAQP's simple bounds
            n = len(g)
            bupper, blower = np.empty(n + len(upper)), np.full(n + len(upper), -DAQP_INFINITY)
            bupper[:n] = ub if ub is not None else DAQP_INFINITY
            if lb is not None:
                blower[:n] = lb
            bupper[n:] = upper
        else:
            bupper, blower = upper, np.full(len(upper), -DAQP_INFINITY)
        x, _, exitflag, _ = self._solve(H, g, A, bupper, blower, np.zeros(len(bupper), dtype=c_int),
                                        primal_start=None)
        return x if exitflag > 0 else None


class ProxqpBackend:
    """Persistent, warm-started ProxSuite dense QPs for one problem slot (an agent's axis, or its
    coupled x-y-z problem): one full QP per row count and one per working-set capacity."""

    def __init__(self, eps_abs: float = 1e-7, working_set: bool = True):
        from proxsuite import proxqp

        self._proxqp = proxqp
        self.eps_abs = eps_abs
        self.working_set = working_set
        self._full: dict[tuple[int, int], object] = {}  # full QPs by (n, m)
        self._sized: dict[tuple[int, int], object] = {}  # working-set QPs by (n, row capacity)
        self._active: list[tuple[int, int]] = []  # rows at a bound at the last solve: (row, +1 upper / -1 lower)
        self.failures = 0
        self.rounds = 0
        self.verified = 0  # solves answered by a verified active-set guess

    def _new_qp(self, n: int, m: int):
        proxqp = self._proxqp
        qp = proxqp.dense.QP(n, 0, m, box_constraints=True)
        settings = qp.settings
        settings.eps_abs = self.eps_abs
        settings.eps_rel = 0.0
        settings.eps_primal_inf = 1e-12
        settings.eps_dual_inf = 1e-12
        # caps on outer and inner iterations: a failure (reported, counted) in ~0.1 s rather than
        # a stall of minutes under ProxSuite's defaults (docs/dmc.md, "Measurements behind the implementation")
        settings.max_iter = 200
        settings.max_iter_in = 200
        # must be chosen before init() (ProxSuite 0.7-0.8 crashes if changed between init and solve)
        settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        return qp

    def solve(self, H, g, C, l, u, lb=None, ub=None) -> np.ndarray | None:
        """x of the QP, or None if ProxSuite fails (counted in `failures`)."""
        C = np.ascontiguousarray(C, dtype=float)
        if self.working_set:
            if lb is None and ub is None:  # rows only: a verified active-set guess needs no solver
                x, solved, active = verified_solution(H[None], g[None], C[None], l[None], u[None], [self._active])
                if solved[0]:
                    self.verified += 1
                    self._active = active[0]
                    return x[0]
            x = self._solve_working_set(H, g, C, l, u, lb, ub)
            if x is not None:
                return x
        return self._solve_full(H, g, C, l, u, lb, ub)

    def _solve_working_set(self, H, g, C_all, l, u, lb, ub) -> np.ndarray | None:
        """The full QP's solution through reduced QPs, or None (then the full QP decides)."""
        rows = np.flatnonzero(np.isfinite(l) | np.isfinite(u))
        if len(rows) == 0:
            return None
        C, lo, hi = C_all[rows], l[rows], u[rows]
        start = np.linalg.solve(H, -g)
        if lb is not None:
            start = np.clip(start, lb, ub)
        in_work = np.zeros(len(C_all), dtype=bool)
        in_work[[row for row, _ in self._active if row < len(C_all)]] = True
        in_work = in_work[rows]
        violation = _violation(C @ start, lo, hi)
        violation[in_work] = -1.0
        in_work[np.argsort(-violation)[:ADD_PER_ROUND]] = True
        tolerance = ROW_TOLERANCE * (1 + np.minimum(np.abs(lo), np.abs(hi)))
        n = len(g)
        for _ in range(MAX_ROUNDS):
            self.rounds += 1
            solved = self._solve_rows(H, g, C[in_work], lo[in_work], hi[in_work], lb, ub)
            if solved is None:
                return None
            x, duals = solved
            violation = _violation(C @ x, lo, hi)
            bad = violation > tolerance
            if not bad.any():
                # the rows with the largest multipliers (at most n) are the next solve's first guess
                work_rows = rows[in_work]
                strongest = np.argsort(-np.abs(duals))[:n]
                self._active = [(int(work_rows[k]), 1 if duals[k] > 0 else -1) for k in strongest
                                if abs(duals[k]) > 1e-9 * (1 + np.abs(duals).max())]
                return x
            new = bad & ~in_work
            if not new.any():  # violated rows are in the working set: the solver's tolerance; full QP decides
                return None
            violation[~new] = -1.0
            in_work[np.argsort(-violation)[:min(ADD_PER_ROUND, int(new.sum()))]] = True
        return None

    def _solve_rows(self, H, g, C, l, u, lb, ub) -> tuple[np.ndarray, np.ndarray] | None:
        """min 1/2 x'Hx + g'x s.t. l <= C x <= u, box: a persistent QP per row capacity (multiples of 4,
        padded with copies of the first row whose bounds are +-BIG).  Returns (x, the rows' multipliers:
        > 0 at the upper bound, < 0 at the lower)."""
        m = len(C)
        if len(g) == 2 and lb is None and ub is None and m <= MAX_ROWS:  # exact, no iterations (small_qp)
            return two_variable_qp(H, g, C, l, u)
        cap = -(-m // 4) * 4
        pad = cap - m
        Cp = np.vstack([C, np.repeat(C[:1], pad, axis=0)]) if pad else C
        lp = np.concatenate([l, np.full(pad, -BIG)])
        up = np.concatenate([u, np.full(pad, BIG)])
        results = self._persistent(self._sized, H, g, Cp, lp, up, lb, ub)
        return None if results is None else (results.x.copy(), results.z[:m].copy())

    def _solve_full(self, H, g, C, l, u, lb=None, ub=None) -> np.ndarray | None:
        results = self._persistent(self._full, H, g, C, l, u, lb, ub)
        if results is None:
            self.failures += 1
            return None
        return results.x.copy()

    def _persistent(self, cache: dict, H, g, C, l, u, lb, ub):
        """Solve with the persistent QP of this shape in `cache` (made on first use, updated and
        warm-started after); its results, or None when ProxSuite fails (the QP is then dropped: a
        failed solve poisons the warm start, so the next call starts from a fresh problem)."""
        m, n = C.shape
        l, u = _big(l, -1), _big(u, 1)
        lb, ub = _box(lb, -1, n), _box(ub, 1, n)
        key = (n, m)
        qp = cache.get(key)
        if qp is None:
            qp = cache[key] = self._new_qp(n, m)
            qp.init(H, g, None, None, C, l, u, lb, ub)
        else:
            qp.update(H=H, g=g, C=C, l=l, u=u, l_box=lb, u_box=ub, update_preconditioner=False)
        qp.solve()
        if qp.results.info.status != self._proxqp.QPSolverOutput.PROXQP_SOLVED:
            del cache[key]
            return None
        return qp.results


def _big(bounds: np.ndarray, sign: int) -> np.ndarray:
    """Bounds with +-inf replaced by ProxSuite's +-BIG (sign: -1 lower, +1 upper)."""
    return np.where(np.isfinite(bounds), bounds, sign * BIG)


def _box(bounds: np.ndarray | None, sign: int, n: int) -> np.ndarray:
    """Box bounds for ProxSuite: none means +-BIG on every variable."""
    return np.full(n, sign * BIG) if bounds is None else _big(bounds, sign)


def _violation(r: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """How far each row value r lies outside [lo, hi] (0 inside)."""
    return np.maximum(np.maximum(r - hi, lo - r), 0.0)


def make_backend(solver: str):
    """The QP backend of one problem slot for a qpsolvers solver name."""
    check_solver(solver)
    if solver == "proxqp":
        return ProxqpBackend()
    return DaqpBackend() if solver == "daqp" else QpsolversBackend(solver)
