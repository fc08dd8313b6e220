"""The least uniform relaxation of infeasible output constraints, a linear programme.

For one problem slot (rows C, m x n: the dynamic matrix G of an axis, or a
coupling rule's rows over the stacked moves):

    minimise s  over (du, s)  s.t.  C du - s <= hi,  C du + s >= lo,
                                    lower <= du <= upper,  s >= 0,

i.e. the smallest worst-case violation s* of the predicted output bounds
that some move sequence within the rate bounds achieves.  Solved by HiGHS
through `highspy` on a persistent model: the matrix [C, -1; C, +1] is passed
when C changes (never, for the thesis' per-axis rows) and otherwise each call
changes only bounds (inactive rows get infinite ones), so HiGHS restarts from
its previous basis (and, should that stall, once more from scratch before the
failure is reported).  The same solver as `scipy.optimize.linprog`, without building the problem
per call (docs/dmc.md, "Measurements behind the implementation").
"""

from __future__ import annotations

import os
import sys

import numpy as np

from mjdmc.errors import SimulationError
from mjdmc.lazy import lazy_module

highspy = lazy_module("highspy")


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
    """Persistent HiGHS model of the relaxation LP of one problem slot."""

    def __init__(self):
        self._inf = highspy.kHighsInf
        self._h = _silent_highs()
        self._C: np.ndarray | None = None

    def _pass_model(self, C: np.ndarray) -> None:
        m, n = C.shape
        inf = self._inf
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = n + 1, 2 * m
        lp.col_cost_ = np.r_[np.zeros(n), 1.0]
        lp.col_lower_ = np.r_[np.full(n, -inf), 0.0]
        lp.col_upper_ = np.full(n + 1, inf)
        lp.row_lower_ = np.full(2 * m, -inf)
        lp.row_upper_ = np.full(2 * m, inf)
        A = np.vstack([np.hstack([C, -np.ones((m, 1))]), np.hstack([C, np.ones((m, 1))])])
        lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
        lp.a_matrix_.start_ = np.arange(0, A.size + 1, n + 1, dtype=np.int32)
        lp.a_matrix_.index_ = np.tile(np.arange(n + 1, dtype=np.int32), 2 * m)
        lp.a_matrix_.value_ = A.ravel()
        self._h.passModel(lp)
        self._C = C.copy()
        self._rows = np.arange(2 * m, dtype=np.int32)
        self._cols = np.arange(n, dtype=np.int32)

    def solve(self, C: np.ndarray, low: np.ndarray, high: np.ndarray, lower: np.ndarray,
              upper: np.ndarray) -> tuple[float, np.ndarray]:
        """(s*, du) for rows low <= C du <= high (+-inf where inactive) and lower <= du <= upper (n,)."""
        if self._C is None or self._C.shape != C.shape or not np.array_equal(self._C, C):
            self._pass_model(C)
        m, n = C.shape
        inf = self._inf
        row_upper = np.r_[np.where(np.isfinite(high), high, inf), np.full(m, inf)]
        row_lower = np.r_[np.full(m, -inf), np.where(np.isfinite(low), low, -inf)]
        h = self._h
        h.changeRowsBounds(2 * m, self._rows, row_lower, row_upper)
        h.changeColsBounds(n, self._cols, np.asarray(lower, dtype=float), np.asarray(upper, dtype=float))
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
