"""Rotor mixer: body wrench (T, tau_phi, tau_theta, tau_psi) <-> four rotor forces.

The allocation matrix is (3.10)-(3.11) built from the model's rotor sites and
actuator gears, so it follows `models/quad.xml` exactly:

    T         = f1 + f2 + f3 + f4
    tau_phi   = sum_i  y_i f_i        = l (f4 - f2)
    tau_theta = sum_i -x_i f_i        = l (f3 - f1)
    tau_psi   = sum_i  c_i f_i        = c (-f1 + f2 - f3 + f4)

Forces outside [0, f_max] are clipped and counted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.plant.quad import QuadParams


@dataclass(frozen=True)
class MixResult:
    """Rotor forces for N agents.

    Attributes:
        forces: (N, 4) forces sent to the motors, within [0, f_max] [N].
        requested: (N, 4) forces before clipping [N].
        saturated: (N, 4) True where a force was clipped.
    """

    forces: np.ndarray
    requested: np.ndarray
    saturated: np.ndarray


class Mixer:
    """Inverts the allocation matrix of one quad type."""

    def __init__(self, quad: QuadParams):
        pos = quad.rotor_positions
        self.allocation = np.vstack([np.ones(4), pos[:, 1], -pos[:, 0], quad.drag_ratio])
        self._inverse_t = np.linalg.inv(self.allocation).T
        self.max_force = quad.max_rotor_force

    def wrench(self, forces: np.ndarray) -> np.ndarray:
        """(N, 4) rotor forces -> (N, 4) body wrench [N, N m, N m, N m]."""
        return forces @ self.allocation.T

    def mix(self, wrench: np.ndarray) -> MixResult:
        """(N, 4) body wrench -> rotor forces clipped to [0, f_max]."""
        requested = wrench @ self._inverse_t
        forces = np.clip(requested, 0.0, self.max_force)
        return MixResult(forces=forces, requested=requested, saturated=forces != requested)
