"""The coupled x-y-z problems of `mjdmc.control.dmc.problems` assembled in compiled code (ours).

The same problems as `problems._coupled_groups` followed by `problems._around`
(every row w . (f(k) + G(k) du) in [lower, upper] over the stacked moves
(du_x, du_y, du_z), the rule's rows in its order and then the tilt rows of
x and y; posed around the previous plan, z = (du - d) / D with D =
diag(H)^(-1/2)), for the compiled kernel (`control.coupled_solver =
"compiled"`, `mjdmc.control.optimization.compiled`), which solves every
problem alone: so the team's coupled problems form one group, padded with
inactive rows (0, +-inf) to the largest problem's row count, and no
`ROW_QUANTUM` shapes are needed for a problem to get the same answer alone
as in the team's batch.  Compiled because the NumPy assembly (gathers,
padding, one group per row capacity) costs about as much as the compiled
solve itself (docs/dmc.md, "Measurements behind the implementation").
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mjdmc.control.avoidance.rules import OutputRows
from mjdmc.control.dmc.problems import COUPLED, ProblemGroup, TiltRows
from mjdmc.control.optimization import compiled
from mjdmc.control.optimization.problem import MoveBatch, Rows


def warm_up() -> None:
    """Load (or, the first time on a machine, compile) the assembly and the compiled kernel now."""
    n_u = 1
    rows = OutputRows(np.array([0]), np.array([[1.0, 0.0, 0.0]]), np.array([1]), np.array([1]), np.array([0.0]),
                      np.array([np.inf]))
    G, H = np.ones((4, 1, n_u)), np.ones((4, n_u, n_u))
    tilt = TiltRows(np.ones((2, 1, n_u)), np.zeros((1, 2, 1)), 0.3)
    compiled_coupled_groups(np.array([0]), rows, G, H, np.zeros((1, 4, n_u)), -np.ones((1, 4)), np.ones((1, 4)),
                  np.zeros((1, 4, 1)), tilt, np.zeros((1, 4, n_u)))
    compiled.warm_up()


def compiled_coupled_groups(agents: np.ndarray, rows: OutputRows, G: np.ndarray, H: np.ndarray, c: np.ndarray,
                            lower: np.ndarray, upper: np.ndarray, free: np.ndarray, tilt: TiltRows | None,
                            planned: np.ndarray | None) -> list[ProblemGroup]:
    """[one group] of the coupled problems of `agents` (sorted): G (4, n_p, n_u), H (4, n_u, n_u), c (A, 4,
    n_u), rate bounds (A, 4), free (A, 4, n_p), the tilt rows or None, the planned moves (A, 4, n_u) or
    None (then the problems are not posed around a plan)."""
    n_u = G.shape[2]
    n = 3 * n_u
    problem_of = np.full(max(int(rows.agent.max()), int(agents.max())) + 1, -1, dtype=np.int64)
    problem_of[agents] = np.arange(len(agents))  # each agent's problem (-1: not coupled)
    P = len(agents)
    if tilt is None:
        n_t = 0
        tilt_G, tilt_low, tilt_high = np.zeros((2, 0, n_u)), np.zeros((P, 2, 0)), np.zeros((P, 2, 0))
    else:
        n_t = tilt.G.shape[1]
        k = tilt.stiffness
        free_tilt = tilt.free[agents]
        tilt_G, tilt_low, tilt_high = k * tilt.G, k * (-tilt.limit - free_tilt), k * (tilt.limit - free_tilt)
    around = planned is not None
    d = planned[agents, :3].reshape(P, n) if around else np.zeros((P, n))
    f = np.ascontiguousarray
    hessian, linear, low_box, up_box, C, low, high, D = _assemble(
        problem_of, f(rows.agent, dtype=np.int64), f(rows.first, dtype=np.int64), f(rows.last, dtype=np.int64),
        f(rows.weights, dtype=float), f(rows.lower, dtype=float), f(rows.upper, dtype=float), f(G[:3], dtype=float),
        f(H[:3], dtype=float), f(c[agents, :3].reshape(P, n)), f(lower[agents, :3]), f(upper[agents, :3]),
        f(free[agents, :3]), f(tilt_G, dtype=float), f(tilt_low), f(tilt_high), f(d), around)
    batch = MoveBatch(hessian, linear, low_box, up_box, Rows(C, low, high))
    return [ProblemGroup(batch, agents, np.full(P, COUPLED), d if around else None, D if around else None)]


@njit(cache=True)
def _assemble(problem_of, agent, first, last, w, row_lower, row_upper, G, H, c, lower, upper, free, tilt_G, tilt_low,
              tilt_high, d, around):
    P, n = c.shape
    n_u = G.shape[2]
    n_t = tilt_G.shape[1]
    count = np.zeros(P, dtype=np.int64)  # the rows of each problem: its rule's rows' steps, then the tilt rows
    for r in range(agent.shape[0]):
        p = problem_of[agent[r]]
        if p >= 0:
            count[p] += last[r] - first[r] + 1
    capacity = 1
    for p in range(P):
        capacity = max(capacity, count[p] + 2 * n_t)
    hessian = np.zeros((P, n, n))
    linear = np.empty((P, n))
    low_box = np.empty((P, n))
    up_box = np.empty((P, n))
    C = np.zeros((P, capacity, n))
    low = np.full((P, capacity), -np.inf)
    high = np.full((P, capacity), np.inf)
    D = np.ones((P, n))
    for p in range(P):
        for a in range(3):
            for i in range(n_u):
                for j in range(n_u):
                    hessian[p, a * n_u + i, a * n_u + j] = H[a, i, j]
        if around:
            for i in range(n):
                D[p, i] = 1.0 / np.sqrt(hessian[p, i, i])
        for i in range(n):
            Hd = 0.0
            for j in range(n):
                Hd += hessian[p, i, j] * d[p, j]
            linear[p, i] = (c[p, i] + Hd) * D[p, i]
            low_box[p, i] = (lower[p, i // n_u] - d[p, i]) / D[p, i]
            up_box[p, i] = (upper[p, i // n_u] - d[p, i]) / D[p, i]
        for i in range(n):
            for j in range(n):
                hessian[p, i, j] *= D[p, i] * D[p, j]
    fill = np.zeros(P, dtype=np.int64)
    row = np.zeros(n)
    for t in range(agent.shape[0]):  # the rule's rows, in its order within each problem, each step in turn
        p = problem_of[agent[t]]
        if p < 0:
            continue
        for step in range(first[t], last[t] + 1):
            k = step - 1
            offset = 0.0
            for a in range(3):
                offset += w[t, a] * free[p, a, k]
                for q in range(n_u):
                    row[a * n_u + q] = w[t, a] * G[a, k, q]
            _put(C, low, high, p, fill[p], row, row_lower[t] - offset, row_upper[t] - offset, d, D)
            fill[p] += 1
    for p in range(P):  # then the tilt rows of x and y (on du_x resp. du_y only)
        for a in range(2):
            for k in range(n_t):
                row[:] = 0.0
                for q in range(n_u):
                    row[a * n_u + q] = tilt_G[a, k, q]
                _put(C, low, high, p, fill[p], row, tilt_low[p, a, k], tilt_high[p, a, k], d, D)
                fill[p] += 1
    return hessian, linear, low_box, up_box, C, low, high, D


@njit(cache=True)
def _put(C, low, high, p, r, row, lo, hi, d, D):
    """Row r of problem p: `row` over du in [lo, hi], posed in z = (du - d) / D."""
    n = row.shape[0]
    Cd = 0.0
    for j in range(n):
        Cd += row[j] * d[p, j]
        C[p, r, j] = row[j] * D[p, j]
    low[p, r] = lo - Cd
    high[p, r] = hi - Cd
