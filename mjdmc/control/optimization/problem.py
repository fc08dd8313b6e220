"""The move problem: one representation for every axis, agent and avoidance rule.

A batch holds B problems of the same shape (n moves, m rows), each

    minimise  1/2 du' H du + c' du  [+ barrier on the rate box]
    s.t.      lower <= du <= upper        (the input-rate box, (5.7)-(5.8))
              low <= C du <= high         (output rows, (5.4)-(5.5); +-inf where inactive)

For one axis of the thesis, du is that axis' n_u moves, H = G'G + R, C = G
(n_p rows).  When an avoidance rule couples x, y and z, du stacks the three
axes' moves (3 n_u) and C holds the rule's rows over the stacked outputs
(`mjdmc.control.dmc.problems`).  A single problem is a batch of one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STATUSES = ("optimal", "softened", "inexact")


@dataclass(frozen=True)
class Rows:
    """Output rows of B problems: matrix (B, m, n), low and high (B, m)."""

    matrix: np.ndarray
    low: np.ndarray
    high: np.ndarray

    def take(self, index) -> "Rows":
        return Rows(self.matrix[index], self.low[index], self.high[index])


@dataclass(frozen=True)
class MoveBatch:
    """B move problems of n variables.

    Attributes:
        hessian: (B, n, n) positive definite.
        linear: (B, n) the linear term c = -G' e.
        lower, upper: (B, n) the rate box [input unit per move].
        rows: the output rows, or None (no output constraint).
    """

    hessian: np.ndarray
    linear: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    rows: Rows | None = None

    @property
    def size(self) -> int:
        return len(self.linear)

    @property
    def n(self) -> int:
        return self.linear.shape[1]

    def take(self, index) -> "MoveBatch":
        """The sub-batch of the problems `index` (an index array or a boolean mask)."""
        return MoveBatch(self.hessian[index], self.linear[index], self.lower[index], self.upper[index],
                         None if self.rows is None else self.rows.take(index))


@dataclass
class BatchSolution:
    """Per problem: moves (B, n) (only the first is applied), status ("optimal"; "softened" when the
    rows were infeasible and relaxed by `relaxation`; "inexact" when a QP failed and the last feasible
    iterate was kept), Newton iterations, QP subproblems, relaxation s* (0 unless softened), and
    `failed` (B,): a solve failed and the last feasible iterate was kept, whatever the status (a
    softened problem keeps the status "softened")."""

    moves: np.ndarray
    status: list[str]
    newton_iterations: np.ndarray
    qp_calls: np.ndarray
    relaxation: np.ndarray
    failed: np.ndarray

    @classmethod
    def empty(cls, size: int, n: int) -> "BatchSolution":
        return cls(np.zeros((size, n)), ["optimal"] * size, np.zeros(size, dtype=int), np.zeros(size, dtype=int),
                   np.zeros(size), np.zeros(size, dtype=bool))

    def count(self, status: str) -> np.ndarray:
        """(B,) 1 where a problem has `status`."""
        return np.array([s == status for s in self.status], dtype=int)
