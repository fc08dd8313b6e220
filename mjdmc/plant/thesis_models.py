"""The thesis' own quadcopter models for N agents at once, and their integrators.

State (3.24), one row per agent:

    s = [x, x_dot, y, y_dot, z, z_dot, psi, psi_dot, theta, theta_dot, phi, phi_dot]
        [m, m/s, m, m/s, m, m/s, rad, rad/s, rad, rad/s, rad, rad/s]

Inputs in the controller's axis order (4.6), u = [u_x, u_y, u_z, u_psi] =
[tau_bar_theta, tau_bar_phi, T_bar, tau_bar_psi] [rad/s^2, rad/s^2, N, rad/s^2]
((3.25) orders the same inputs T_bar, tau_psi, tau_theta, tau_phi).

Our sign convention (docs/plant.md): x_ddot = +g theta and
y_ddot = -g phi, the signs of (3.27)-(3.28) flipped, and the same flip in
(3.26).  theta and phi are the **world-aligned** tilt angles the controller
commands (`mjdmc.plant.tilt`: rotations about the world y and x axes, whatever
the heading): (3.26) has no psi in its translational equations (it is written
about psi = 0), and reading it in world-aligned angles makes it exact for the
thesis' own use, where the x and y loops see and command those angles.

- **Linear** (3.27)-(3.30): x_ddot = g theta, y_ddot = -g phi,
  z_ddot = T_bar / m, theta_ddot = u_x, phi_ddot = u_y, psi_ddot = u_psi,
  integrated exactly over a step h with the input held (zero-order hold,
  `mjdmc.plant.linear_model.discretise` per axis).
- **Nonlinear** (3.26): with T = m g + T_bar,
  x_ddot = (T/m) sin theta, y_ddot = -(T/m) cos theta sin phi,
  z_ddot = (T/m) cos theta cos phi - g, and the same angular double
  integrators (the thesis' (3.17) input makes J eta_ddot = J tau_bar);
  classical fourth-order Runge-Kutta over a step h with the input held.
  Linearised about the hover it is the linear model above.

Neither model has a ground, rotors or contacts (the thesis' have none).
"""

from __future__ import annotations

import numpy as np

from mjdmc.errors import ConfigError
from mjdmc.plant.actuation import euler_to_body
from mjdmc.plant.linear_model import AXES, axis_models, discretise
from mjdmc.plant.state import AgentStates
from mjdmc.plant.tilt import body_tilt

STATE = ("x", "x_dot", "y", "y_dot", "z", "z_dot", "psi", "psi_dot", "theta", "theta_dot", "phi", "phi_dot")
#: where each axis' linear-model state ([output, rate, tilt, tilt rate] or [output, rate]) lies in s
AXIS_STATES = {"x": (0, 1, 8, 9), "y": (2, 3, 10, 11), "z": (4, 5), "psi": (6, 7)}
MODELS = ("linear", "nonlinear")


def initial_state(starts: np.ndarray) -> np.ndarray:
    """(N, 12) state at rest, level, at the (N, 4) start poses (x, y, z, psi) [m, m, m, rad]."""
    starts = np.asarray(starts, dtype=float)
    s = np.zeros((len(starts), len(STATE)))
    s[:, [0, 2, 4, 6]] = starts[:, :4]
    return s


def agent_states(s: np.ndarray) -> AgentStates:
    """What the controller and the metrics see of an (N, 12) model state.

    Positions and velocities as they are; the Euler angles are the world-aligned
    tilt rotated through psi (`mjdmc.plant.tilt.body_tilt`, the exact inverse of
    what the controller applies), so the controller's axis states are the
    model's own states and `AgentStates` means what it means on MuJoCo (to first
    order in the tilt); body rates nu = W(eta) eta_dot (3.8)."""
    phi, theta, phi_dot, theta_dot = body_tilt(s[:, 8], s[:, 10], s[:, 9], s[:, 11], s[:, 6], s[:, 7])
    euler = np.column_stack([phi, theta, s[:, 6]])
    euler_rates = np.column_stack([phi_dot, theta_dot, s[:, 7]])
    return AgentStates(position=s[:, [0, 2, 4]], velocity=s[:, [1, 3, 5]], euler=euler, euler_rates=euler_rates,
                       body_rates=euler_to_body(euler, euler_rates))


class LinearModel:
    """(3.27)-(3.30), exact over a step of h [s] with the input held."""

    kind = "linear"

    def __init__(self, mass: float, gravity: float, h: float):
        self.Ad = np.zeros((len(STATE), len(STATE)))
        self.Bd = np.zeros((len(STATE), len(AXES)))
        for k, (axis, model) in enumerate(axis_models(mass, gravity).items()):
            Ad, Bd = discretise(model, h)
            rows = np.array(AXIS_STATES[axis])
            self.Ad[np.ix_(rows, rows)] = Ad
            self.Bd[rows, k] = Bd[:, 0]
        self._AdT, self._BdT = self.Ad.T.copy(), self.Bd.T.copy()

    def step(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """State after one step h from (N, 12) s with (N, 4) u held."""
        return s @ self._AdT + u @ self._BdT


def nonlinear_derivative(s: np.ndarray, u: np.ndarray, mass: float, gravity: float) -> np.ndarray:
    """ds/dt of (3.26) in our sign convention, (N, 12) from (N, 12) s and (N, 4) u."""
    theta, phi = s[:, 8], s[:, 10]
    accel = (gravity + u[:, 2] / mass)  # T / m
    ct = np.cos(theta)
    ds = np.empty_like(s)
    ds[:, 0:11:2] = s[:, 1:12:2]  # positions and angles: their rates
    ds[:, 1] = accel * np.sin(theta)
    ds[:, 3] = -accel * ct * np.sin(phi)
    ds[:, 5] = accel * ct * np.cos(phi) - gravity
    ds[:, 7] = u[:, 3]
    ds[:, 9] = u[:, 0]
    ds[:, 11] = u[:, 1]
    return ds


class NonlinearModel:
    """(3.26), classical RK4 over a step of h [s] with the input held."""

    kind = "nonlinear"

    def __init__(self, mass: float, gravity: float, h: float):
        if not h > 0:
            raise ConfigError(f"physics.timestep: expected a positive number, got {h}")
        self.mass, self.gravity, self.h = float(mass), float(gravity), float(h)

    def step(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """State after one step h from (N, 12) s with (N, 4) u held."""
        f, m, g, h = nonlinear_derivative, self.mass, self.gravity, self.h
        k1 = f(s, u, m, g)
        k2 = f(s + 0.5 * h * k1, u, m, g)
        k3 = f(s + 0.5 * h * k2, u, m, g)
        k4 = f(s + h * k3, u, m, g)
        return s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def thesis_model(kind: str, mass: float, gravity: float, h: float) -> LinearModel | NonlinearModel:
    """The model `kind` ("linear" or "nonlinear") of a quad of `mass` [kg] under `gravity` [m/s^2],
    stepping h [s]."""
    if kind == "linear":
        return LinearModel(mass, gravity, h)
    if kind == "nonlinear":
        return NonlinearModel(mass, gravity, h)
    raise ConfigError(f"plant: expected one of {MODELS}, got {kind!r}")
