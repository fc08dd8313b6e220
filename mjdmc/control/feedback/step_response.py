"""Step response of the sampled closed loop, the model the DMC predicts with.

The feedback is computed every sample time delta and held (zero-order hold),
exactly as the simulation applies it.  With (Ad, Bd) the ZOH discretisation
of an axis and K its gain, the closed loop from the DMC input v is

    s[k+1] = (Ad - Bd K) s[k] + Bd v[k],   y[k] = s[k][0].

`step_response` returns y[1..n] for v = 1 from rest: the coefficients
g_1..g_n of the dynamic matrix (4.2).  `state_response` does the same for
any state component c (the tilt of the x and y axes, for the DMC's tilt
rows) and adds its free response from a state s[0] under a constant v:

    s_c[k] = e_c' Acl^k s[0] + h_c(k) v,   h_c(k) = e_c' sum_{l<k} Acl^l Bd,   k = 1..n.
"""

from __future__ import annotations

import numpy as np

from mjdmc.plant.linear_model import AxisModel, discretise


def closed_loop(model: AxisModel, gain: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Discrete closed-loop matrices (Acl, Bd)."""
    Ad, Bd = discretise(model, dt)
    return Ad - Bd @ np.asarray(gain, dtype=float).reshape(1, -1), Bd


def step_response(model: AxisModel, gain: np.ndarray, dt: float, n_steps: int) -> np.ndarray:
    """Output samples y[1..n_steps] after a unit step of the reference input at k = 0."""
    Acl, Bd = closed_loop(model, gain, dt)
    s = np.zeros((model.order, 1))
    out = np.empty(n_steps)
    for k in range(n_steps):
        s = Acl @ s + Bd
        out[k] = s[0, 0]
    return out


def state_response(model: AxisModel, gain: np.ndarray, dt: float, n_steps: int,
                   component: int) -> tuple[np.ndarray, np.ndarray]:
    """(free map (n_steps, order): rows e_c' Acl^k, step (n_steps,): h_c(k)), k = 1..n_steps, of the
    state component `component` of the sampled closed loop."""
    Acl, Bd = closed_loop(model, gain, dt)
    row = np.zeros(model.order)
    row[component] = 1.0
    free = np.empty((n_steps, model.order))
    step = np.empty(n_steps)
    s = np.zeros(model.order)
    for k in range(n_steps):
        row = row @ Acl
        s = Acl @ s + Bd[:, 0]
        free[k], step[k] = row, s[component]
    return free, step
