"""The per-axis linear models (3.27)-(3.30) and their zero-order-hold discretisation.

Sign convention ((3.27)-(3.28); docs/plant.md).  The thesis writes x_ddot = -g theta (3.27) and
y_ddot = +g phi (3.28).  In MuJoCo's z-up right-handed world with Z-Y-X
Euler angles, a positive pitch tilts the thrust towards +x and a positive
roll towards -y, so the plant really follows

    x_ddot = +g theta,   y_ddot = -g phi.

`convention="mujoco"` (the default, used for flight) builds that model;
`convention="thesis"` reproduces (3.27)-(3.28) as printed, used to check
Table 6.1's gains.  The z model (3.29) is in newtons (input T_bar, gain 1/m);
the yaw model (3.30) is a double integrator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.errors import ConfigError
from mjdmc.lazy import lazy_module

AXES = ("x", "y", "z", "psi")
CONVENTIONS = ("mujoco", "thesis")


@dataclass(frozen=True)
class AxisModel:
    """Continuous-time single-input model x_dot = A x + B u of one axis.

    The first state is the controlled output (x, y, z or psi)."""

    name: str
    A: np.ndarray
    B: np.ndarray

    @property
    def order(self) -> int:
        return self.A.shape[0]


def axis_models(mass: float, gravity: float = 9.81, convention: str = "mujoco") -> dict[str, AxisModel]:
    """The four decoupled models: states [x, x_dot, theta, theta_dot], [y, y_dot, phi, phi_dot],
    [z, z_dot], [psi, psi_dot]."""
    if convention not in CONVENTIONS:
        raise ConfigError(f"convention: expected one of {CONVENTIONS}, got {convention!r}")
    if not mass > 0:
        raise ConfigError(f"mass: expected a positive number, got {mass}")
    sign_x = 1.0 if convention == "mujoco" else -1.0

    def tilt_axis(name: str, g_coupling: float) -> AxisModel:
        A = np.zeros((4, 4))
        A[0, 1] = A[2, 3] = 1.0
        A[1, 2] = g_coupling
        return AxisModel(name, A, np.array([[0.0], [0.0], [0.0], [1.0]]))

    double = np.array([[0.0, 1.0], [0.0, 0.0]])
    return {
        "x": tilt_axis("x", sign_x * gravity),
        "y": tilt_axis("y", -sign_x * gravity),
        "z": AxisModel("z", double.copy(), np.array([[0.0], [1.0 / mass]])),
        "psi": AxisModel("psi", double.copy(), np.array([[0.0], [1.0]])),
    }


def discretise(model: AxisModel, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation (Ad, Bd) over a sample time dt [s]."""
    if not dt > 0:
        raise ConfigError(f"sample_time: expected a positive number, got {dt}")
    n = model.order
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n], aug[:n, n:] = model.A, model.B
    phi = lazy_module("scipy.linalg").expm(aug * dt)
    return phi[:n, :n], phi[:n, n:]
