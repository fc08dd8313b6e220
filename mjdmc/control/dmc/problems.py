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


def _axis_bounds(rows: OutputRows, n_agents: int, n_p: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """From one-axis rows: (agent (K,), axis (K,), x_min (K, n_p), x_max (K, n_p)) for every (agent,
    axis) with a finite bound; the tightest bound wherever several rows meet."""
    axis = np.abs(rows.weights).argmax(axis=1)
    scale = rows.weights[np.arange(len(rows)), axis]
    low = np.where(scale > 0, rows.lower, rows.upper) / scale
    high = np.where(scale > 0, rows.upper, rows.lower) / scale
    lo, hi = np.full((n_agents, 3, n_p), -np.inf), np.full((n_agents, 3, n_p), np.inf)
    whole = (rows.first == 1) & (rows.last == n_p)
    lo_c, hi_c = np.full((n_agents, 3), -np.inf), np.full((n_agents, 3), np.inf)
    np.maximum.at(lo_c, (rows.agent[whole], axis[whole]), low[whole])
    np.minimum.at(hi_c, (rows.agent[whole], axis[whole]), high[whole])
    lo[:], hi[:] = lo_c[:, :, None], hi_c[:, :, None]
    for r in np.flatnonzero(~whole):
        steps = slice(rows.first[r] - 1, rows.last[r])
        i, a = rows.agent[r], axis[r]
        lo[i, a, steps] = np.maximum(lo[i, a, steps], low[r])
        hi[i, a, steps] = np.minimum(hi[i, a, steps], high[r])
    agent, which = np.nonzero(np.isfinite(lo).any(axis=2) | np.isfinite(hi).any(axis=2))
    return agent, which, lo[agent, which], hi[agent, which]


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
    # (A, 4, n_u): -G' e per axis, one small product per agent and axis (the same for any A)
    c = -np.matmul(error[:, :, None, :], G[None])[:, :, 0, :]
    alone = np.ones((A, 4), dtype=bool)  # (agent, axis) problems of their own
    constrained = None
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
    if constrained is not None and len(constrained[0]):
        i_, k_, x_min, x_max = constrained
        low, high = x_min - free[i_, k_], x_max - free[i_, k_]  # (5.4)-(5.5)
        one = np.ones((len(i_), n_u))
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
