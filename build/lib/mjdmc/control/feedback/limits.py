"""Control limits of Table 6.1, on the axis inputs (x, y, z, psi)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.errors import ConfigError


@dataclass(frozen=True)
class ControlLimits:
    """Symmetric bounds on the whole command (feedback + MPC).

    Attributes:
        torque: |tau_bar_theta|, |tau_bar_phi|, |tau_bar_psi| <= torque [rad/s^2].
        thrust: |T_bar| = |T - mg| <= thrust [N].
    """

    torque: float = 12.0
    thrust: float = 20.0

    def __post_init__(self) -> None:
        for name in ("torque", "thrust"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"control.{name}_limit: expected a positive number, got {value}")

    @property
    def per_axis(self) -> np.ndarray:
        """(4,) bound per axis in axis order (x, y, z, psi)."""
        return np.array([self.torque, self.torque, self.thrust, self.torque])

    def clip(self, axis_inputs: np.ndarray) -> np.ndarray:
        bound = self.per_axis
        return np.clip(axis_inputs, -bound, bound)
