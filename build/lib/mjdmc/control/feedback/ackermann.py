"""Ackermann's pole-placement formula for single-input systems."""

from __future__ import annotations

import numpy as np

from mjdmc.errors import ConfigError


def ackermann(A: np.ndarray, B: np.ndarray, poles) -> np.ndarray:
    """Gain row K (n,) such that eig(A - B K) = poles.

    K = [0 ... 0 1] C^-1 p(A), with C = [B, AB, ..., A^(n-1) B] and p the
    desired characteristic polynomial.
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.asarray(B, dtype=float).reshape(-1, 1)
    n = A.shape[0]
    if A.shape != (n, n) or B.shape[0] != n:
        raise ConfigError(f"ackermann: A must be square and B match it, got A {A.shape}, B {B.shape}")
    poles = np.asarray(poles, dtype=complex)
    if poles.shape != (n,):
        raise ConfigError(f"poles: expected {n} poles for this axis, got {poles.size}")
    if not np.allclose(np.sort_complex(poles), np.sort_complex(poles.conj())):
        raise ConfigError(f"poles: complex poles must come in conjugate pairs, got {poles.tolist()}")
    ctrb = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(n)])
    if np.linalg.matrix_rank(ctrb) < n:
        raise ConfigError("ackermann: the axis model is not controllable")
    coeffs = np.real(np.poly(poles))
    p_of_a = sum(c * np.linalg.matrix_power(A, n - k) for k, c in enumerate(coeffs))
    last = np.zeros(n)
    last[-1] = 1.0
    return last @ np.linalg.solve(ctrb, p_of_a)
