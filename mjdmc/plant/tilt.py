"""World-aligned tilt coordinates: how yaw is decoupled from the x and y loops.

The linear model (3.27)-(3.28) is taken about psi = 0.  With psi != 0 the
Z-Y-X roll and pitch act about the heading-rotated axes, and MuJoCo's
thrust direction is, for small tilt,

    R e3 ~ Rz(psi) [theta, -phi, 1]^T.

We therefore give the x and y loops the tilt expressed in the world frame,

    theta_w =  cos(psi) theta + sin(psi) phi      (x_ddot = +g theta_w)
    phi_w   = -sin(psi) theta + cos(psi) phi      (y_ddot = -g phi_w)

and rotate their commanded angular accelerations back through psi before
they reach the mixer (yaw handling: docs/plant.md, "Yaw").  At psi = 0 both frames coincide.
"""

from __future__ import annotations

import numpy as np


def world_tilt(euler: np.ndarray, euler_rates: np.ndarray) -> tuple[np.ndarray, ...]:
    """(N, 3) Euler angles and rates -> theta_w, phi_w, theta_w_dot, phi_w_dot, each (N,)."""
    phi, theta, psi = euler.T
    phi_dot, theta_dot, psi_dot = euler_rates.T
    c, s = np.cos(psi), np.sin(psi)
    theta_w = c * theta + s * phi
    phi_w = -s * theta + c * phi
    theta_w_dot = c * theta_dot + s * phi_dot + psi_dot * phi_w
    phi_w_dot = -s * theta_dot + c * phi_dot - psi_dot * theta_w
    return theta_w, phi_w, theta_w_dot, phi_w_dot


def heading_accelerations(theta_w_ddot: np.ndarray, phi_w_ddot: np.ndarray,
                          psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-aligned angular accelerations -> Euler (phi_ddot, theta_ddot) [rad/s^2].

    Terms in psi_dot times tilt rates are neglected (second order in small
    quantities)."""
    c, s = np.cos(psi), np.sin(psi)
    theta_ddot = c * theta_w_ddot - s * phi_w_ddot
    phi_ddot = s * theta_w_ddot + c * phi_w_ddot
    return phi_ddot, theta_ddot


def body_tilt(theta_w: np.ndarray, phi_w: np.ndarray, theta_w_dot: np.ndarray, phi_w_dot: np.ndarray,
              psi: np.ndarray, psi_dot: np.ndarray) -> tuple[np.ndarray, ...]:
    """The inverse of `world_tilt`: world-aligned tilt [rad] and its rates [rad/s], with the yaw
    psi [rad] and its rate [rad/s], -> Euler phi, theta, phi_dot, theta_dot, each (N,).

    theta = cos(psi) theta_w - sin(psi) phi_w, phi = sin(psi) theta_w + cos(psi) phi_w, and their
    exact time derivatives (psi_dot terms included), so that `world_tilt` of the result gives the
    world-aligned tilt and its rates back to rounding."""
    c, s = np.cos(psi), np.sin(psi)
    theta = c * theta_w - s * phi_w
    phi = s * theta_w + c * phi_w
    theta_dot = c * theta_w_dot - s * phi_w_dot - psi_dot * phi
    phi_dot = s * theta_w_dot + c * phi_w_dot + psi_dot * theta
    return phi, theta, phi_dot, theta_dot
