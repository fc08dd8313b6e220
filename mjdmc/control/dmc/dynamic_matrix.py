"""The dynamic matrix G (4.2) and the fixed parts of the DMC cost.

G is the n_p x n_u lower-triangular Toeplitz matrix of the step response
coefficients g_1..g_np: G[k, q] = g_(k-q+1) for k >= q, else 0.

Move suppression (the text after (4.9)): the thesis "multiplies the
diagonals of G^T G by lambda", i.e. the Hessian of the tracking cost is
H = G^T G + R with R = (lambda - 1) diag(G^T G) (form "diagonal", the
default); (4.6) writes R = diag(lambda, ..., lambda) (form "identity"); and
R = lambda diag(G^T G) reads "multiplying" as adding lambda times the
diagonal (form "diagonal_added").  docs/readings.md compares them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.errors import ConfigError


def dynamic_matrix(step: np.ndarray, n_u: int) -> np.ndarray:
    """(n_p, n_u) matrix G of (4.2) from step coefficients g_1..g_np."""
    step = np.asarray(step, dtype=float)
    n_p = step.size
    if not 1 <= n_u <= n_p:
        raise ConfigError(f"control.control_horizon: expected 1 <= n_u <= n_p = {n_p}, got {n_u}")
    G = np.zeros((n_p, n_u))
    for q in range(n_u):
        G[q:, q] = step[: n_p - q]
    return G


MOVE_SUPPRESSION_FORMS = ("diagonal", "identity", "diagonal_added")


def move_suppressed_hessian(G: np.ndarray, move_suppression: float, form: str = "diagonal") -> np.ndarray:
    """H = G'G + R for the dynamic matrix G (n_p, n_u), R by `form` (module docstring)."""
    gtg = G.T @ G
    if form == "diagonal":
        return gtg + (move_suppression - 1.0) * np.diag(np.diag(gtg))
    if form == "identity":
        return gtg + move_suppression * np.eye(len(gtg))
    if form == "diagonal_added":
        return gtg + move_suppression * np.diag(np.diag(gtg))
    raise ConfigError(f"control.move_suppression_form: expected one of {MOVE_SUPPRESSION_FORMS}, got {form!r}")


@dataclass(frozen=True)
class AxisDmcModel:
    """Everything fixed about one axis' DMC, computed once per scenario.

    Attributes:
        step: (n_p,) step response g_1..g_np of the closed loop.
        G: (n_p, n_u) dynamic matrix.
        hessian: (n_u, n_u) H = G^T G + (lambda - 1) diag(G^T G).
        move_suppression: lambda.
    """

    step: np.ndarray
    G: np.ndarray
    hessian: np.ndarray
    move_suppression: float

    @classmethod
    def build(cls, step: np.ndarray, n_u: int, move_suppression: float) -> "AxisDmcModel":
        if not (np.isfinite(move_suppression) and move_suppression >= 1.0):
            raise ConfigError(f"control.move_suppression: expected a number >= 1 (the thesis uses 1.001), "
                              f"got {move_suppression}")
        G = dynamic_matrix(step, n_u)
        hessian = move_suppressed_hessian(G, move_suppression)
        return cls(step=np.asarray(step, dtype=float), G=G, hessian=hessian,
                   move_suppression=float(move_suppression))

    @property
    def n_p(self) -> int:
        return self.G.shape[0]

    @property
    def n_u(self) -> int:
        return self.G.shape[1]

    def unconstrained_moves(self, error: np.ndarray) -> np.ndarray:
        """(4.9): Delta u = (G^T G + R)^-1 G^T e."""
        return np.linalg.solve(self.hessian, self.G.T @ error)
