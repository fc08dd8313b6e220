"""The least uniform relaxation of infeasible output constraints, a linear programme.

For one agent and axis (G fixed, n_p x n_u):

    minimise s  over (du, s)  s.t.  G du - s <= hi,  G du + s >= lo,
                                    lower <= du <= upper,  s >= 0,

i.e. the smallest worst-case violation s* of the predicted output bounds
that some move sequence within the rate bounds achieves.  Solved by HiGHS
through `highspy` on a persistent model: the matrix [G, -1; G, +1] is passed
once and each call changes only bounds (inactive rows get infinite ones),
so HiGHS restarts from its previous basis (and, should that stall, once
more from scratch before the failure is reported).  About 20x faster than building
the problem with `scipy.optimize.linprog` per call (same solver; BENCHMARKS.md).
"""

from __future__ import annotations

import os
import sys

import highspy
import numpy as np

from mjdmc.errors import SimulationError


def _silent_highs() -> highspy.Highs:
    """A Highs object with its output off; HiGHS prints a banner to file descriptor 1 when the
    first one is constructed, before any option can be set, so that one write is discarded."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            h = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    h.setOptionValue("output_flag", False)
    return h


class RelaxationLp:
    """Persistent HiGHS model of the relaxation LP for one dynamic matrix G."""

    def __init__(self, G: np.ndarray):
        n_p, n_u = G.shape
        self.n_p, self.n_u = n_p, n_u
        self._inf = highspy.kHighsInf
        h = _silent_highs()
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = n_u + 1, 2 * n_p
        lp.col_cost_ = np.r_[np.zeros(n_u), 1.0]
        lp.col_lower_ = np.r_[np.full(n_u, -self._inf), 0.0]
        lp.col_upper_ = np.full(n_u + 1, self._inf)
        lp.row_lower_ = np.full(2 * n_p, -self._inf)
        lp.row_upper_ = np.full(2 * n_p, self._inf)
        A = np.vstack([np.hstack([G, -np.ones((n_p, 1))]), np.hstack([G, np.ones((n_p, 1))])])
        lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
        lp.a_matrix_.start_ = np.arange(0, A.size + 1, n_u + 1, dtype=np.int32)
        lp.a_matrix_.index_ = np.tile(np.arange(n_u + 1, dtype=np.int32), 2 * n_p)
        lp.a_matrix_.value_ = A.ravel()
        h.passModel(lp)
        self._h = h
        self._rows = np.arange(2 * n_p, dtype=np.int32)
        self._cols = np.arange(n_u, dtype=np.int32)

    def solve(self, low: np.ndarray, high: np.ndarray, lower: float, upper: float) -> tuple[float, np.ndarray]:
        """(s*, du) for rows low <= G du <= high (+-inf where inactive) and lower <= du <= upper."""
        inf = self._inf
        row_upper = np.r_[np.where(np.isfinite(high), high, inf), np.full(self.n_p, inf)]
        row_lower = np.r_[np.full(self.n_p, -inf), np.where(np.isfinite(low), low, -inf)]
        h = self._h
        h.changeRowsBounds(2 * self.n_p, self._rows, row_lower, row_upper)
        h.changeColsBounds(self.n_u, self._cols, np.full(self.n_u, lower), np.full(self.n_u, upper))
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            # a warm start from a badly conditioned previous basis can stall: solve once more from scratch
            h.clearSolver()
            h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            status = h.modelStatusToString(h.getModelStatus())
            h.clearSolver()  # the next call starts afresh
            raise SimulationError(f"least relaxation of the output constraints failed: HiGHS status {status}")
        x = np.asarray(h.getSolution().col_value)
        return float(x[-1]), x[:-1]
