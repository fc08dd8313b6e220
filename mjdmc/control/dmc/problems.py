"""From a DMC step's data and an avoidance rule's rows to move problems for the kernel.

For A agents being stepped, each axis a (x, y, z, psi) has the tracking
error e (4.5), the rate box [lower, upper] (5.7)-(5.8) and the free
response f.  Output rows from the avoidance rule (`OutputRows`: lower <=
w . y_hat(t + k) <= upper, y_hat = f + G du) become:

- for a row with one nonzero weight (the thesis' Cases 1-4): bounds on that
  axis' predicted output, rows of G_a with low = x_min - f, high = x_max - f
  ((5.4)-(5.5)); the agent's axes stay separate problems of n_u moves;
- when any row of an agent couples axes: one problem over the stacked moves
  (du_x, du_y, du_z) of 3 n_u variables, block-diagonal Hessian, each row
  w_x G_x[k] du_x + w_y G_y[k] du_y + w_z G_z[k] du_z in [lower - w . f(k),
  upper - w . f(k)]; psi stays alone.

Problems of one shape form a `ProblemGroup` (one kernel call).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.control.avoidance.rules import OutputRows
from mjdmc.control.optimization.problem import MoveBatch, Rows

COUPLED = 4  # the slot index of an agent's coupled x-y-z problem (0..3 are the axes)


@dataclass(frozen=True)
class ProblemGroup:
    """Problems of one shape: the kernel batch, each problem's agent (index into the A agents) and
    slot (its axis 0..3, or `COUPLED` for the stacked x, y, z moves)."""

    batch: MoveBatch
    agent: np.ndarray
    slot: np.ndarray

    @property
    def coupled(self) -> bool:
        return bool(len(self.slot)) and self.slot[0] == COUPLED

    def first_moves(self, moves: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(agent, axis, first move) of every axis the solved moves (P, n) drive."""
        if not self.coupled:
            return self.agent, self.slot, moves[:, 0]
        n_u = moves.shape[1] // 3
        P = len(self.agent)
        return np.repeat(self.agent, 3), np.tile(np.arange(3), P), moves[:, ::n_u][:, :3].reshape(-1)


def _axis_bounds(rows: OutputRows, n_agents: int, n_p: int) -> dict[tuple[int, int], tuple[np.ndarray, np.ndarray]]:
    """Per (agent, axis) with a finite bound: (x_min (n_p,), x_max (n_p,)) from one-axis rows."""
    axis = np.abs(rows.weights).argmax(axis=1)
    scale = rows.weights[np.arange(len(rows)), axis]
    low = np.where(scale > 0, rows.lower, rows.upper) / scale
    high = np.where(scale > 0, rows.upper, rows.lower) / scale
    whole = (rows.first == 1) & (rows.last == n_p)
    lo_c, hi_c = np.full((n_agents, 3), -np.inf), np.full((n_agents, 3), np.inf)
    np.maximum.at(lo_c, (rows.agent[whole], axis[whole]), low[whole])
    np.minimum.at(hi_c, (rows.agent[whole], axis[whole]), high[whole])
    bounds = {}
    for i, a in zip(*np.nonzero(np.isfinite(lo_c) | np.isfinite(hi_c))):
        bounds[(int(i), int(a))] = (np.full(n_p, lo_c[i, a]), np.full(n_p, hi_c[i, a]))
    for r in np.flatnonzero(~whole):
        key = (int(rows.agent[r]), int(axis[r]))
        lo, hi = bounds.setdefault(key, (np.full(n_p, -np.inf), np.full(n_p, np.inf)))
        steps = slice(rows.first[r] - 1, rows.last[r])
        lo[steps] = np.maximum(lo[steps], low[r])
        hi[steps] = np.minimum(hi[steps], high[r])
    return bounds


def _coupled_group(agents: np.ndarray, rows: OutputRows, G: np.ndarray, H: np.ndarray, c: np.ndarray,
                   lower: np.ndarray, upper: np.ndarray, free: np.ndarray) -> ProblemGroup:
    """One problem over (du_x, du_y, du_z) per agent in `agents` with all of its rows."""
    n_u = G.shape[2]
    n = 3 * n_u
    per_agent = []
    for i in agents:
        mine = np.flatnonzero(rows.agent == i)
        steps = np.concatenate([np.arange(rows.first[r], rows.last[r] + 1) for r in mine]) - 1
        which = np.repeat(mine, rows.last[mine] - rows.first[mine] + 1)
        w = rows.weights[which]  # (m, 3)
        C = np.concatenate([w[:, [a]] * G[a, steps] for a in range(3)], axis=1)  # (m, 3 n_u)
        offset = np.einsum("ma,am->m", w, free[i, :3][:, steps])
        per_agent.append((C, rows.lower[which] - offset, rows.upper[which] - offset))
    m = max(len(C) for C, _, _ in per_agent)
    P = len(agents)
    matrix, low, high = np.zeros((P, m, n)), np.full((P, m), -np.inf), np.full((P, m), np.inf)
    for p, (C, lo, hi) in enumerate(per_agent):
        matrix[p, :len(C)], low[p, :len(C)], high[p, :len(C)] = C, lo, hi
    hessian = np.zeros((P, n, n))
    for a in range(3):
        hessian[:, a * n_u:(a + 1) * n_u, a * n_u:(a + 1) * n_u] = H[a]
    batch = MoveBatch(hessian, c[agents, :3].reshape(P, n), np.repeat(lower[agents, :3], n_u, axis=1),
                      np.repeat(upper[agents, :3], n_u, axis=1), Rows(matrix, low, high))
    return ProblemGroup(batch, agents, np.full(P, COUPLED))


def move_problems(G: np.ndarray, H: np.ndarray, error: np.ndarray, free: np.ndarray, lower: np.ndarray,
                  upper: np.ndarray, rows: OutputRows | None) -> list[ProblemGroup]:
    """The problem groups of A agents: G (4, n_p, n_u), H (4, n_u, n_u), error and free (A, 4, n_p),
    rate bounds lower, upper (A, 4), the rule's rows (or None)."""
    A, n_p, n_u = len(error), G.shape[1], G.shape[2]
    c = -np.einsum("akp,kpn->akn", error, G)  # (A, 4, n_u): -G' e per axis
    alone = np.ones((A, 4), dtype=bool)  # (agent, axis) problems of their own
    constrained: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
    groups = []
    if rows is not None and len(rows):
        coupling = (rows.weights != 0).sum(axis=1) > 1
        coupled = np.unique(rows.agent[coupling])
        if len(coupled):
            groups.append(_coupled_group(coupled, rows, G, H, c, lower, upper, free))
            alone[coupled, :3] = False
        aligned = ~np.isin(rows.agent, coupled)
        if aligned.any():
            part = OutputRows(*(getattr(rows, f)[aligned] for f in
                                ("agent", "weights", "first", "last", "lower", "upper")))
            constrained = _axis_bounds(part, A, n_p)
    if constrained:
        keys = list(constrained)
        i_, k_ = np.array(keys).T
        low = np.array([constrained[key][0] for key in keys]) - free[i_, k_]
        high = np.array([constrained[key][1] for key in keys]) - free[i_, k_]
        one = np.ones((len(keys), n_u))
        groups.append(ProblemGroup(MoveBatch(H[k_], c[i_, k_], lower[i_, k_, None] * one, upper[i_, k_, None] * one,
                                             Rows(G[k_], low, high)),
                                   i_, k_))
        alone[i_, k_] = False
    i_, k_ = np.nonzero(alone)
    if len(i_):
        one = np.ones((len(i_), n_u))
        groups.append(ProblemGroup(MoveBatch(H[k_], c[i_, k_], lower[i_, k_, None] * one, upper[i_, k_, None] * one),
                                   i_, k_))
    return groups
