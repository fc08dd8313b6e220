"""Table 5.1: the output bound a conflict sets along one axis, from the predicted motion.

sigma_1 is the predicted output at the first horizon step of the conflict,
sigma_2 at the end of the horizon.  x and y: a rising prediction is capped
at sigma_1, a falling one floored at sigma_1 (equal: capped).  z never gets
a cap at or below the ground (z = 0) and keeps z_min = 0 where the table
says so.  Row (h) prints x_min = +inf; it must be -inf.
"""

from __future__ import annotations

import numpy as np


def shape_bounds_array(sigma1: np.ndarray, sigma2: np.ndarray, vertical: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of Table 5.1 for arrays of (sigma_1, sigma_2, vertical), element by element."""
    sigma1, sigma2 = np.asarray(sigma1, dtype=float), np.asarray(sigma2, dtype=float)
    equal = np.isclose(sigma1, sigma2, rtol=0.0, atol=1e-9)
    rising = equal | (sigma1 < sigma2)
    inf = np.full(sigma1.shape, np.inf)
    low = np.where(rising, -inf, sigma1)  # horizontal rows: (a), (c), (e), (g), (h) capped; (b), (d), (f) floored
    high = np.where(rising, sigma1, inf)
    cap = rising & (sigma1 > 0)  # (a), (g): 0 <= z <= sigma_1; else z >= 0 ((c), (e), (f), (h))
    above = ~rising & (sigma1 >= 0) & ((sigma2 > 0) | (sigma1 > 0))  # (b), (d): z >= sigma_1
    v_low = np.where(above, sigma1, 0.0)
    v_high = np.where(cap, sigma1, inf)
    return np.where(vertical, v_low, low), np.where(vertical, v_high, high)


def shape_bounds(sigma1: float, sigma2: float, vertical: bool) -> tuple[float, float]:
    """Table 5.1 for one (sigma_1, sigma_2): (lower, upper)."""
    low, high = shape_bounds_array(np.array([sigma1]), np.array([sigma2]), np.array([vertical]))
    return float(low[0]), float(high[0])
