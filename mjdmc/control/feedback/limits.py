"""Control limits of Table 6.1, on the axis inputs (x, y, z, psi)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.settings import NUMBER, check_fields, setting


@dataclass(frozen=True)
class ControlLimits:
    """Symmetric bounds on the whole command (feedback + MPC).

    Attributes:
        torque: |tau_bar_theta|, |tau_bar_phi|, |tau_bar_psi| <= torque [rad/s^2].
        thrust: |T_bar| = |T - mg| <= thrust [N].
    """

    torque: float = setting(12.0, NUMBER, "bound on the torque inputs u_x, u_y, u_psi of the whole command",
                            unit="rad/s^2", range="(0, inf)", key="torque_limit")
    thrust: float = setting(20.0, NUMBER, "bound on the thrust input u_z = T - mg of the whole command", unit="N",
                            range="(0, inf)", key="thrust_limit")

    def __post_init__(self) -> None:
        check_fields(self, "control")

    @property
    def per_axis(self) -> np.ndarray:
        """(4,) bound per axis in axis order (x, y, z, psi)."""
        return np.array([self.torque, self.torque, self.thrust, self.torque])

    def clip(self, axis_inputs: np.ndarray) -> np.ndarray:
        bound = self.per_axis
        return np.clip(axis_inputs, -bound, bound)
