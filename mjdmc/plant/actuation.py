"""From the controller's per-axis inputs to motor commands.

The controllers output, per agent, the thesis' inputs in axis order
(x, y, z, psi) (4.6):

    u_x   = tau_bar_theta  normalised pitch input, world-aligned [rad/s^2]
    u_y   = tau_bar_phi    normalised roll input, world-aligned [rad/s^2]
    u_z   = T_bar = T - mg thrust deviation [N]
    u_psi = tau_bar_psi    normalised yaw input [rad/s^2]

Here they become a body wrench and rotor forces:
1. rotate (u_x, u_y) from the world-aligned tilt frame to Euler accelerations
   (`mjdmc.plant.tilt`);
2. physical torque from the normalised inputs (3.17).  With eta_ddot the
   commanded Euler accelerations, nu = W eta_dot and J = W^T I W,
   tau_body = I (W eta_ddot) [+ I W_dot eta_dot + nu x I nu], the bracket
   being the Coriolis term C(eta, eta_dot) eta_dot mapped to the body frame
   (optional, on by default);
3. T = mg + T_bar;
4. the mixer (`mjdmc.plant.mixer`: each force clipped to [0, f_max], or attitude first).
"""

from __future__ import annotations

import numpy as np

from mjdmc.plant.mixer import Mixer, MixResult
from mjdmc.plant.quad import QuadParams
from mjdmc.plant.state import AgentStates
from mjdmc.plant.tilt import heading_accelerations


def euler_to_body(euler: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """W(eta) vec (3.8), vectorised: Euler-angle rates -> body rates."""
    phi, theta = euler[:, 0], euler[:, 1]
    sp, cp, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    a, b, c = vec.T
    return np.stack([a - st * c, cp * b + ct * sp * c, -sp * b + ct * cp * c], axis=1)


def euler_to_body_dot(euler: np.ndarray, euler_rates: np.ndarray) -> np.ndarray:
    """W_dot(eta, eta_dot) eta_dot, vectorised."""
    phi, theta = euler[:, 0], euler[:, 1]
    dphi, dtheta, dpsi = euler_rates.T
    sp, cp, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    row0 = -ct * dtheta * dpsi
    row1 = -sp * dphi * dtheta + (-st * dtheta * sp + ct * cp * dphi) * dpsi
    row2 = -cp * dphi * dtheta + (-st * dtheta * cp - ct * sp * dphi) * dpsi
    return np.stack([row0, row1, row2], axis=1)


class Actuation:
    """Maps (N, 4) axis inputs to (N, 4) rotor forces for one quad type."""

    def __init__(self, quad: QuadParams, coriolis: bool = True, mixer: str = "clip"):
        self.quad = quad
        self.mixer = Mixer(quad, mixer)
        self.coriolis = coriolis

    def body_wrench(self, axis_inputs: np.ndarray, states: AgentStates) -> np.ndarray:
        """(N, 4) axis inputs -> (N, 4) body wrench (T, tau_x, tau_y, tau_z) [N, N m]."""
        u = np.asarray(axis_inputs, dtype=float)
        phi_ddot, theta_ddot = heading_accelerations(u[:, 0], u[:, 1], states.euler[:, 2])
        eta_ddot = np.stack([phi_ddot, theta_ddot, u[:, 3]], axis=1)
        inertia = self.quad.inertia
        nu_dot = euler_to_body(states.euler, eta_ddot)
        if self.coriolis:
            nu = states.body_rates
            nu_dot = nu_dot + euler_to_body_dot(states.euler, states.euler_rates)
            torque = nu_dot @ inertia.T + _cross(nu, nu @ inertia.T)
        else:
            torque = nu_dot @ inertia.T
        thrust = self.quad.hover_thrust + u[:, 2]
        return np.column_stack([thrust, torque])

    def rotor_forces(self, axis_inputs: np.ndarray, states: AgentStates) -> MixResult:
        return self.mixer.mix(self.body_wrench(axis_inputs, states))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a x b of (N, 3) arrays (np.cross, without its axis handling overhead)."""
    return np.column_stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]])
