"""The barrier kernel of `mjdmc.control.optimization.kernel` compiled with Numba (ours; route "compiled").

The same method, step for step, as the NumPy kernel's barrier mode (the
thesis' (5.6): damped Newton steps on J(du) = 1/2 du'H du + c'du -
mu sum_q [ln(ub_q - du_q) + ln(du_q - lb_q)] under the output rows; phase 1,
fraction-to-boundary rule, Armijo halving, the same stopping test, the same
softening of infeasible rows by the least uniform relaxation and the same
counters), with its two solvers replaced by compiled ones:

* the QPs (the quadratic model of each Newton step under the rows, and the
  phase-1 optimum of the quadratic cost under the rows) by the dual
  active-set method of Goldfarb and Idnani (Math. Programming 27, 1983):
  it starts at the unconstrained optimum, adds the most violated row
  (violation over the row's norm) and drops rows to keep the multipliers
  >= 0, each step from the equality-constrained KKT system of the active
  rows (range space: H^-1 by Cholesky, (N'H^-1 N) solved afresh; the
  active set never holds more rows than variables).  It returns the exact
  optimum or reports the rows infeasible; it replaces the verified guesses
  and DAQP of the NumPy route (the same optimum up to rounding).  The QPs of
  one problem's Newton steps share its rows, so each first adds those of the
  previous QP's active rows that its start violates (the method may add any
  violated row; the same optimum, in fewer scans of the rows: the
  constrained per-axis problems solve in about two thirds of the time,
  `tools/bench_kernel_versions.py`);
* the relaxation LP (min s s.t. low - s <= C du <= high + s, du in the
  shrunk box, s >= 0) by a primal active-set method on the LP's inequality
  form (projected steepest descent in the null space of the active rows,
  rows scaled to unit norm, the first blocking row entering, the most
  negative multiplier leaving; Bland's rule after `DEGENERATE_STEPS` steps
  that do not move), started at the phase-1 point with s its worst
  violation; it replaces HiGHS (the same optimum s*, tested against HiGHS
  in tests/test_compiled_kernel.py), run to its optimum as HiGHS is: its
  point starts the barrier iterations whether or not the rows are softened,
  so a point that only brings s below the softening threshold would start
  them outside the rows (by up to that s) and end elsewhere.  It reports
  the relaxation its point really attains.

Rows that every point of the rate box satisfies are left out: the barrier's
iterates stay inside the box, so they never bind (the same optimum).

Why compiled: the coupled x-y-z problems of the separating rule (6 variables, a few hundred
rows) cost mostly NumPy's small-array calls, DAQP's and HiGHS' overheads (docs/avoidance.md,
"The coupled problems' route"); so do the per-axis problems (2 variables, up to n_p rows; the crowded
ring's closed loop runs about 4x as fast on this route, BENCHMARKS.md).  Each problem is solved alone in a loop, so its answer does not
depend on the batch it is in.

Only the barrier mode with mu > 0 is compiled (`control.solver` or `control.coupled_solver =
"compiled"` requires it: `kernel.check_route`); there it is the default route of both.  Numba compiles on the first
call (cached on disk, `cache=True`) without fast-math, so results are
IEEE-deterministic on one machine.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mjdmc.control.optimization.kernel import COMPILED, KernelSettings, check_bounds, check_route
from mjdmc.control.optimization.problem import BatchSolution, MoveBatch, Rows
from mjdmc.errors import SimulationError

OPTIMAL, SOFTENED, INEXACT, LP_FAILED = 0, 1, 2, 3
_STATUS = {OPTIMAL: "optimal", SOFTENED: "softened", INEXACT: "inexact"}

QP_TOLERANCE = 1e-9  # a row counts as satisfied by a QP's solution within this [the row's unit]
LP_TOLERANCE = 1e-11  # the LP's tolerance on its unit-norm direction and on its multipliers
LP_ENTERING = 1e-9  # a row enters when the unit direction runs into it at least this fast (unit-norm rows)
LP_TIE = 1e-14  # step lengths this close count as tied; a step this short does not move
DEGENERATE_STEPS = 20  # steps in a row that do not move before the LP switches to Bland's rule
MAX_QP_STEPS = 200  # Goldfarb-Idnani steps at most (adds and drops), else reported failed
MAX_LP_STEPS = 2000


def solve_moves_compiled(batch: MoveBatch, settings: KernelSettings = KernelSettings()) -> BatchSolution:
    """The B problems of `batch` through the compiled barrier kernel (the NumPy kernel's `solve_moves`
    with the compiled QP and LP solvers)."""
    check_route(COMPILED, "control.coupled_solver", settings)
    B, n = batch.size, batch.n
    if B == 0:
        return BatchSolution.empty(0, n)
    if batch.rows is None:
        C, low, high = np.zeros((B, 0, n)), np.zeros((B, 0)), np.zeros((B, 0))
    else:
        C, low, high = batch.rows.matrix, batch.rows.low, batch.rows.high
    f = np.ascontiguousarray
    moves, status, newton, qp_calls, relaxation, failed, empty, lp_failed = _solve_batch(
        f(batch.hessian, dtype=float), f(batch.linear, dtype=float), f(batch.lower, dtype=float),
        f(batch.upper, dtype=float), f(C, dtype=float), f(low, dtype=float), f(high, dtype=float),
        float(settings.barrier_weight), float(settings.tolerance), int(settings.max_newton), float(settings.interior),
        float(settings.fraction_to_boundary), float(settings.armijo), float(settings.feasibility),
        float(settings.relaxation_threshold))
    if empty >= 0:
        check_bounds(batch)  # raises, naming the problem
    if lp_failed:
        raise SimulationError("least relaxation of the output constraints failed: the compiled LP did not converge")
    return BatchSolution(moves, [_STATUS[s] for s in status.tolist()], newton, qp_calls, relaxation, failed)


def warm_up() -> None:
    """Load (or, the first time on a machine, compile) the compiled kernel now: one tiny problem whose two
    rows conflict, so that the QP, the relaxation LP and the Newton steps all run."""
    n = 2
    H, c = np.eye(n)[None], np.zeros((1, n))
    C = np.array([[[1.0, 0.0], [1.0, 0.0]]])
    low, high = np.array([[0.5, -np.inf]]), np.array([[np.inf, 0.4]])  # infeasible together: the LP
    solve_moves_compiled(MoveBatch(H, c, -np.ones((1, n)), np.ones((1, n)), Rows(C, low, high)))


# ----------------------------------------------------------------------------------------------------
# small dense linear algebra


@njit(cache=True)
def _cholesky_inverse(H, out):
    """out = H^-1 for a symmetric positive definite H (n, n); returns False if H is not."""
    n = H.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        s = H[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            t = H[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
    Linv = np.zeros((n, n))  # L^-1 (lower triangular)
    for j in range(n):
        Linv[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, n):
            t = 0.0
            for k in range(j, i):
                t -= L[i, k] * Linv[k, j]
            Linv[i, j] = t / L[i, i]
    for i in range(n):  # H^-1 = L^-T L^-1
        for j in range(i, n):
            t = 0.0
            for k in range(j, n):
                t += Linv[k, i] * Linv[k, j]
            out[i, j] = t
            out[j, i] = t
    return True


@njit(cache=True)
def _solve_small(M, b, q, x):
    """x[:q] = M[:q, :q]^-1 b[:q] by Gaussian elimination with partial pivoting; False if singular."""
    A = np.empty((q, q + 1))
    for i in range(q):
        for j in range(q):
            A[i, j] = M[i, j]
        A[i, q] = b[i]
    for c in range(q):
        p = c
        for r in range(c + 1, q):
            if abs(A[r, c]) > abs(A[p, c]):
                p = r
        if A[p, c] == 0.0:
            return False
        if p != c:
            for j in range(q + 1):
                t = A[c, j]
                A[c, j] = A[p, j]
                A[p, j] = t
        for r in range(c + 1, q):
            m = A[r, c] / A[c, c]
            for j in range(c, q + 1):
                A[r, j] -= m * A[c, j]
    for i in range(q - 1, -1, -1):
        t = A[i, q]
        for j in range(i + 1, q):
            t -= A[i, j] * x[j]
        x[i] = t / A[i, i]
    return True


# ----------------------------------------------------------------------------------------------------
# the QP: Goldfarb-Idnani


@njit(cache=True)
def _qp(Hinv, g, A, b, norms, x):
    """Goldfarb-Idnani for min 1/2 x'Hx + g'x s.t. A x >= b (the one-sided rows of `_one_sided`); H^-1
    given.  Writes the optimum to x; returns True, or False when the rows are infeasible or the method
    stalls."""
    return _qp_warm(Hinv, g, A, b, norms, x, np.empty(g.shape[0], dtype=np.int64), np.int64(0)) >= 0


@njit(cache=True)
def _qp_warm(Hinv, g, A, b, norms, x, active, n_warm):
    """`_qp` that first adds, in order, those of the rows active[:n_warm] (a guess of the optimum's active
    set, e.g. the last QP's on the same rows) that are violated, then the most violated rows as usual:
    Goldfarb and Idnani's method may add any violated row, and reaches the same optimum.  Writes the
    optimum's active rows to active[:q] and returns q, or -1 when the rows are infeasible or the method
    stalls."""
    n = g.shape[0]
    for i in range(n):
        t = 0.0
        for j in range(n):
            t -= Hinv[i, j] * g[j]
        x[i] = t
    W = np.empty(n, dtype=np.int64)  # the active constraints
    u = np.zeros(n + 1)  # their multipliers (u[q]: the one being added)
    q = 0
    HN = np.zeros((n, n))  # H^-1 n_j of the active constraints (columns)
    N = np.zeros((n, n))  # their normals (columns)
    Hp = np.zeros(n)
    z = np.zeros(n)
    r = np.zeros(n)
    M = np.zeros((n, n))
    rhs = np.zeros(n)
    a = np.zeros(n)
    held = np.zeros(A.shape[0], dtype=np.bool_)  # whether row k is active
    guess = active.copy()
    steps = 0
    tried = 0
    while True:
        p = -1
        while tried < n_warm and p < 0:  # the guessed rows first, those that are violated
            k = guess[tried]
            tried += 1
            if not held[k] and _dot(A, k, x, n) - b[k] < -QP_TOLERANCE:
                p = k
        if p < 0:  # the most violated constraint (violation over the row's norm)
            worst = -QP_TOLERANCE
            for k in range(A.shape[0]):
                v = _dot(A, k, x, n) - b[k]
                if v < -QP_TOLERANCE and not held[k]:
                    s = v / norms[k]
                    if s < worst:
                        worst, p = s, k
        if p < 0:
            for k in range(q):
                active[k] = W[k]
            return q
        bound = b[p]
        for j in range(n):
            a[j] = A[p, j]
        u[q] = 0.0
        while True:
            steps += 1
            if steps > MAX_QP_STEPS:
                return -1
            for i in range(n):
                t = 0.0
                for j in range(n):
                    t += Hinv[i, j] * a[j]
                Hp[i] = t
            if q > 0:  # r = (N'H^-1 N)^-1 N'H^-1 a, z = H^-1 a - H^-1 N r
                for i in range(q):
                    t = 0.0
                    for j in range(n):
                        t += N[j, i] * Hp[j]
                    rhs[i] = t
                    for k in range(q):
                        t = 0.0
                        for j in range(n):
                            t += N[j, i] * HN[j, k]
                        M[i, k] = t
                if not _solve_small(M, rhs, q, r):
                    return -1
            for i in range(n):
                t = Hp[i]
                for k in range(q):
                    t -= HN[i, k] * r[k]
                z[i] = t
            t1, drop = np.inf, -1  # the partial step: the first active multiplier to reach 0
            for k in range(q):
                if r[k] > 0.0 and u[k] / r[k] < t1:
                    t1, drop = u[k] / r[k], k
            za, aHa = 0.0, 0.0
            for j in range(n):
                za += z[j] * a[j]
                aHa += Hp[j] * a[j]
            if q == n or za <= 1e-14 * aHa:  # a is (numerically) a combination of the active normals
                if drop < 0:
                    return -1  # the rows are infeasible
                for k in range(q):
                    u[k] -= t1 * r[k]
                u[q] += t1
            else:
                v = 0.0
                for j in range(n):
                    v += a[j] * x[j]
                t2 = (bound - v) / za  # the full step, onto the constraint
                t = t2 if t2 <= t1 else t1
                for j in range(n):
                    x[j] += t * z[j]
                for k in range(q):
                    u[k] -= t * r[k]
                u[q] += t
                if t2 <= t1:  # the constraint joins the active set
                    W[q] = p
                    held[p] = True
                    for j in range(n):
                        N[j, q] = a[j]
                        HN[j, q] = Hp[j]
                    q += 1
                    u[q] = 0.0
                    break
            # drop the active constraint `drop` (its multiplier is 0) and try again
            held[W[drop]] = False
            for k in range(drop, q - 1):
                W[k] = W[k + 1]
                u[k] = u[k + 1]
                for j in range(n):
                    N[j, k] = N[j, k + 1]
                    HN[j, k] = HN[j, k + 1]
            u[q - 1] = u[q]
            q -= 1


# ----------------------------------------------------------------------------------------------------
# the relaxation LP: primal active set on min s s.t. A z >= b, z = (du, s)


@njit(cache=True)
def _lp(A, b, box_low, box_up, x0, x_out):
    """min s over (du, s): A du + s >= b (the one-sided rows), box_low <= du <= box_up, s >= 0, started at
    du = x0 (inside the box).  Writes du to x_out; returns (s, converged): the relaxation du attains
    (`_attained`) at the optimum (at s = 0 at once: s >= 0 is a row).  Anti-cycling: after
    `DEGENERATE_STEPS` steps in a row that do not move, Bland's rule (the lowest index leaves, the lowest
    index among the tied ratios enters) until a step moves."""
    n = x0.shape[0]
    nz = n + 1
    total = A.shape[0] + 2 * n + 1
    Az = np.zeros((total, nz))
    bz = np.zeros(total)
    m = 0
    for k in range(A.shape[0]):  # A du + s >= b (scaled to unit norm)
        sq = 1.0
        for j in range(n):
            sq += A[k, j] * A[k, j]
        scale = 1.0 / np.sqrt(sq)
        for j in range(n):
            Az[m, j] = A[k, j] * scale
        Az[m, n] = scale
        bz[m] = b[k] * scale
        m += 1
    for j in range(n):  # the box
        Az[m, j] = 1.0
        bz[m] = box_low[j]
        m += 1
        Az[m, j] = -1.0
        bz[m] = -box_up[j]
        m += 1
    Az[m, n] = 1.0  # s >= 0
    m += 1
    z = np.zeros(nz)
    worst = 0.0
    for j in range(n):
        z[j] = min(max(x0[j], box_low[j]), box_up[j])
    for i in range(m - 2 * n - 1):
        v = bz[i]
        for j in range(n):
            v -= Az[i, j] * z[j]
        v /= Az[i, n]  # the s that makes row i tight
        if v > worst:
            worst = v
    z[n] = worst
    W = np.empty(nz, dtype=np.int64)
    q = 0
    in_w = np.zeros(m, dtype=np.bool_)
    Q = np.zeros((nz, nz))  # orthonormal basis of the active rows (columns), Gram-Schmidt
    R = np.zeros((nz, nz))
    d = np.zeros(nz)
    cq = np.zeros(nz)
    lam = np.zeros(nz)
    stalled = 0  # steps in a row that did not move z
    for step in range(MAX_LP_STEPS):
        if z[n] <= 0.0:
            return _attained(A, b, z, x_out), True
        bland = stalled >= DEGENERATE_STEPS
        # Q R = A_W' afresh, by Gram-Schmidt with one reorthogonalisation ("twice is enough"): rows with tiny
        # coefficients are nearly parallel to one another (each close to s >= 0), and one pass leaves Q far
        # from orthonormal there, so that d below could point up in s
        for k in range(q):
            for i in range(nz):
                Q[i, k] = Az[W[k], i]
            for l in range(k):
                R[l, k] = 0.0
            for _ in range(2):
                for l in range(k):
                    t = 0.0
                    for i in range(nz):
                        t += Q[i, l] * Q[i, k]
                    R[l, k] += t
                    for i in range(nz):
                        Q[i, k] -= t * Q[i, l]
            t = 0.0
            for i in range(nz):
                t += Q[i, k] * Q[i, k]
            R[k, k] = np.sqrt(t)
            for i in range(nz):
                Q[i, k] /= R[k, k]
        # d = -(I - Q Q') c, c = e_s
        for k in range(q):
            cq[k] = Q[n, k]
        dn = 0.0
        for i in range(nz):
            t = -1.0 if i == n else 0.0
            for k in range(q):
                t += Q[i, k] * cq[k]
            d[i] = t
            dn += t * t
        if q == nz or dn <= LP_TOLERANCE * LP_TOLERANCE:
            # multipliers: R lam = Q' c
            for k in range(q - 1, -1, -1):
                t = cq[k]
                for l in range(k + 1, q):
                    t -= R[k, l] * lam[l]
                lam[k] = t / R[k, k]
            leave, most = -1, -LP_TOLERANCE
            for k in range(q):
                if bland:
                    if lam[k] < -LP_TOLERANCE and (leave < 0 or W[k] < W[leave]):
                        leave = k
                elif lam[k] < most:
                    most, leave = lam[k], k
            if leave < 0:
                return _attained(A, b, z, x_out), True
            in_w[W[leave]] = False
            for k in range(leave, q - 1):
                W[k] = W[k + 1]
            q -= 1
            continue
        # ratio test along the unit direction: the first row the step meets.  The direction is projected
        # once more on the active rows' null space after it is scaled to unit norm: where the projection is
        # short (a small descent in s), its rounding, scaled up, would move z off the active rows over the
        # long steps that rows with tiny coefficients allow
        dn = np.sqrt(dn)
        for i in range(nz):
            d[i] /= dn
        for k in range(q):
            t = 0.0
            for i in range(nz):
                t += Q[i, k] * d[i]
            for i in range(nz):
                d[i] -= t * Q[i, k]
        dn = 0.0
        for i in range(nz):
            dn += d[i] * d[i]
        dn = np.sqrt(dn)
        for i in range(nz):
            d[i] /= dn
        alpha, enter = np.inf, -1
        for i in range(m):
            if in_w[i]:
                continue
            ad = 0.0
            for j in range(nz):
                ad += Az[i, j] * d[j]
            if ad < -LP_ENTERING:
                slack = -bz[i]
                for j in range(nz):
                    slack += Az[i, j] * z[j]
                ratio = max(slack, 0.0) / -ad
                # (under Bland's rule a tie keeps the lower index; no tie with the first candidate: inf - inf)
                if ratio < (alpha - LP_TIE * max(alpha, 1.0) if bland and enter >= 0 else alpha):
                    alpha, enter = ratio, i
        if enter < 0:
            return z[n], False  # unbounded: cannot happen with s >= 0 in the rows
        stalled = stalled + 1 if alpha <= LP_TIE else 0
        for j in range(nz):
            z[j] += alpha * d[j]
        W[q] = enter
        in_w[enter] = True
        q += 1
    return z[n], False


@njit(cache=True)
def _attained(A, b, z, x_out):
    """x_out = z's du; returns the relaxation it needs, max(z's s, every row's violation at du) (rows that
    the step passes too slowly to enter, < LP_ENTERING, may be violated by rounding, ~1e-7)."""
    n = x_out.shape[0]
    s = max(z[n], 0.0)
    for j in range(n):
        x_out[j] = z[j]
    for k in range(A.shape[0]):
        s = max(s, b[k] - _dot(A, k, x_out, n))
    return s


# ----------------------------------------------------------------------------------------------------
# the barrier method (kernel._solve_barrier, one problem at a time)


@njit(cache=True)
def _satisfied(A, b, x, tolerance):
    """Whether A x >= b - tolerance, every row."""
    n = x.shape[0]
    for k in range(A.shape[0]):
        if _dot(A, k, x, n) < b[k] - tolerance:
            return False
    return True


@njit(cache=True, inline="always")
def _dot(A, k, x, n):
    """A[k] . x, summed in index order (for two variables written out: the same sums)."""
    if n == 2:
        return A[k, 0] * x[0] + A[k, 1] * x[1]
    v = 0.0
    for j in range(n):
        v += A[k, j] * x[j]
    return v


@njit(cache=True)
def _one_sided(C, lo, hi, lower, upper, A, b, norms):
    """The rows that can bind, each finite side as a row of A x >= b (a lower side: C_r x >= lo_r; an
    upper side: -C_r x >= -hi_r, exactly the same test), written to A, b and norms (|C_r|); returns their
    number.  A row that every point of the box [lower, upper] satisfies is left out: the barrier's iterates
    stay inside the box, so it never binds (the same optimum)."""
    n = C.shape[1]
    m = 0
    for row in range(C.shape[0]):
        if lo[row] == -np.inf and hi[row] == np.inf:
            continue
        t, least, most = 0.0, 0.0, 0.0
        for j in range(n):
            t += C[row, j] * C[row, j]
            a, c = C[row, j] * lower[j], C[row, j] * upper[j]
            least += min(a, c)
            most += max(a, c)
        if least >= lo[row] and most <= hi[row]:
            continue
        norm = np.sqrt(t) if t > 0.0 else 1.0
        if lo[row] > -np.inf:
            for j in range(n):
                A[m, j] = C[row, j]
            b[m], norms[m] = lo[row], norm
            m += 1
        if hi[row] < np.inf:
            for j in range(n):
                A[m, j] = -C[row, j]
            b[m], norms[m] = -hi[row], norm
            m += 1
    return m


@njit(cache=True)
def _cost(H, c, lower, upper, x, mu):
    n = x.shape[0]
    quad, lin, barrier = 0.0, 0.0, 0.0
    for i in range(n):
        t = 0.0
        for j in range(n):
            t += H[i, j] * x[j]
        quad += x[i] * t
        lin += c[i] * x[i]
        barrier += np.log(upper[i] - x[i]) + np.log(x[i] - lower[i])
    return 0.5 * quad + lin - mu * barrier


@njit(cache=True)
def _solve_one(H, c, lower, upper, C, lo, hi, mu, tol, max_newton, interior, ftb, armijo, feasibility, threshold,
               x, counters):
    """One barrier problem; writes the moves to x and counters = (status, newton, qp calls, failed: 1 where a
    solve failed and the last feasible iterate was kept, softened or not); returns s*."""
    n = c.shape[0]
    relaxation = 0.0
    status = OPTIMAL
    qp_calls = 0
    A = np.empty((2 * C.shape[0], n))
    b = np.empty(2 * C.shape[0])
    norms = np.empty(2 * C.shape[0])
    m = _one_sided(C, lo, hi, lower, upper, A, b, norms)
    A, b, norms = A[:m], b[:m], norms[:m]
    active = np.empty(n, dtype=np.int64)  # the last QP's active rows, the next QP's first guess
    n_active = np.int64(0)  # typed, not a literal: one specialization of _qp_warm
    inner_low = np.empty(n)
    inner_up = np.empty(n)
    for i in range(n):
        margin = interior * (upper[i] - lower[i])
        inner_low[i] = lower[i] + margin
        inner_up[i] = upper[i] - margin
    Hinv = np.empty((n, n))
    if not _cholesky_inverse(H, Hinv):
        counters[0] = INEXACT
        counters[3] = 1
        return 0.0
    for i in range(n):  # the clipped unconstrained optimum
        t = 0.0
        for j in range(n):
            t -= Hinv[i, j] * c[j]
        x[i] = min(max(t, inner_low[i]), inner_up[i])
    if m > 0 and not _satisfied(A, b, x, feasibility):
        # phase 1: du = 0, else the clipped optimum under the rows alone, else the relaxation LP
        zero = np.empty(n)
        for i in range(n):
            zero[i] = min(max(0.0, inner_low[i]), inner_up[i])
        if _satisfied(A, b, zero, feasibility):
            for i in range(n):
                x[i] = zero[i]
        else:
            guess = np.empty(n)
            q = _qp_warm(Hinv, c, A, b, norms, guess, active, n_active)
            ok = q >= 0
            if ok:
                n_active = q
                for i in range(n):
                    guess[i] = min(max(guess[i], inner_low[i]), inner_up[i])
                ok = _satisfied(A, b, guess, feasibility)
            if ok:
                for i in range(n):
                    x[i] = guess[i]
            else:
                start = x.copy()
                s, converged = _lp(A, b, inner_low, inner_up, start, x)
                if not converged:
                    counters[0] = LP_FAILED
                    return 0.0
                relax = s * (1 + 1e-6) + 1e-4  # a little more, so that the relaxed set has an interior
                for i in range(n):
                    x[i] = min(max(x[i], inner_low[i]), inner_up[i])
                if relax > threshold:
                    for k in range(m):
                        b[k] -= relax
                    status, relaxation = SOFTENED, relax
    f0 = _cost(H, c, lower, upper, x, mu)
    hess = np.empty((n, n))
    hinv = np.empty((n, n))
    grad = np.empty(n)
    step = np.empty(n)
    trial_x = np.empty(n)
    b_s = np.empty(m)
    s_qp = np.empty(n)
    iterations = 0
    for it in range(1, max_newton + 1):
        iterations = it
        for i in range(n):
            inv_up = 1.0 / (upper[i] - x[i])
            inv_low = 1.0 / (x[i] - lower[i])
            t = c[i] + mu * (inv_up - inv_low)
            for j in range(n):
                t += H[i, j] * x[j]
                hess[i, j] = H[i, j]
            grad[i] = t
            hess[i, i] += mu * (inv_up * inv_up + inv_low * inv_low)
        if not _cholesky_inverse(hess, hinv):
            status = INEXACT if status == OPTIMAL else status
            counters[3] = 1
            break
        for i in range(n):
            t = 0.0
            for j in range(n):
                t -= hinv[i, j] * grad[j]
            step[i] = t
        if m > 0:
            for j in range(n):
                trial_x[j] = x[j] + step[j]
            if not _satisfied(A, b, trial_x, feasibility):
                # the unconstrained Newton step leaves the rows: the QP of the quadratic model decides
                qp_calls += 1
                for k in range(m):
                    b_s[k] = b[k] - _dot(A, k, x, n)
                q = _qp_warm(hinv, grad, A, b_s, norms, s_qp, active, n_active)
                if q >= 0:
                    for i in range(n):
                        step[i] = s_qp[i]
                    n_active = q
                else:  # keep the feasible iterate, flag it
                    status = INEXACT if status == OPTIMAL else status
                    counters[3] = 1
                    break
        decrement = 0.0
        for i in range(n):
            decrement -= grad[i] * step[i]
        if decrement <= 2 * tol * max(1.0, abs(f0)):
            break
        # fraction to boundary, then Armijo halving
        limit = np.inf
        for i in range(n):
            if step[i] > 0:
                limit = min(limit, (upper[i] - x[i]) / step[i])
            elif step[i] < 0:
                limit = min(limit, (x[i] - lower[i]) / -step[i])
        t = min(1.0, ftb * limit)
        while True:
            for i in range(n):
                trial_x[i] = x[i] + t * step[i]
            trial = _cost(H, c, lower, upper, trial_x, mu)
            if not ((trial > f0 - armijo * t * decrement) and t > 1e-12):
                break
            t *= 0.5
        for i in range(n):
            x[i] += t * step[i]
        f0 = trial
    counters[0] = status
    counters[1] = iterations
    counters[2] = qp_calls
    return relaxation


@njit(cache=True)
def _solve_batch(H, c, lower, upper, C, lo, hi, mu, tol, max_newton, interior, ftb, armijo, feasibility, threshold):
    """Every problem of the batch, one at a time: (moves, status, Newton iterations, QP calls, s*, failed,
    the first problem whose rate box is empty or -1 (then nothing is solved), whether a relaxation LP failed)."""
    B, n = c.shape
    moves = np.zeros((B, n))
    status = np.zeros(B, dtype=np.int64)
    newton = np.zeros(B, dtype=np.int64)
    qp_calls = np.zeros(B, dtype=np.int64)
    relaxation = np.zeros(B)
    failed = np.zeros(B, dtype=np.bool_)
    for b in range(B):
        for i in range(n):
            if not lower[b, i] < upper[b, i]:
                return moves, status, newton, qp_calls, relaxation, failed, b, False
    counters = np.zeros(4, dtype=np.int64)
    x = np.zeros(n)
    lp_failed = False
    for b in range(B):
        counters[:] = 0
        relaxation[b] = _solve_one(H[b], c[b], lower[b], upper[b], C[b], lo[b], hi[b], mu, tol, max_newton,
                                   interior, ftb, armijo, feasibility, threshold, x, counters)
        for i in range(n):
            moves[b, i] = x[i]
        status[b], newton[b], qp_calls[b], failed[b] = counters[0], counters[1], counters[2], counters[3] != 0
        lp_failed = lp_failed or counters[0] == LP_FAILED
    return moves, status, newton, qp_calls, relaxation, failed, -1, lp_failed
