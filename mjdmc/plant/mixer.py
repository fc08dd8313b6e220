"""Rotor mixer: body wrench (T, tau_phi, tau_theta, tau_psi) <-> four rotor forces.

The allocation matrix is (3.10)-(3.11) built from the model's rotor sites and
actuator gears, so it follows `models/quad.xml` exactly:

    T         = f1 + f2 + f3 + f4
    tau_phi   = sum_i  y_i f_i        = l (f4 - f2)
    tau_theta = sum_i -x_i f_i        = l (f3 - f1)
    tau_psi   = sum_i  c_i f_i        = c (-f1 + f2 - f3 + f4)

Rotor forces must lie in [0, f_max]; a wrench whose forces do not is met in one of two
ways (`Mixer(quad, mode)`, scenario key `physics.mixer`):

* ``"clip"`` (default): each force is clipped to [0, f_max] on its own.  At a low
  thrust command this loses the torques (no rotor can push below 0), so the
  attitude runs free while the thrust is low.
* ``"attitude"`` (ours, the "attitude first" allocation of flight stacks such as
  PX4's mixer): the torques are kept exactly and the collective thrust is moved
  to the nearest value at which all four forces fit; only when the torques'
  spread of forces exceeds f_max are the torques scaled down (keeping their
  direction) and the collective centred.  Thrust, not attitude, gives way.

Either way forces that differ from the requested ones are counted as saturated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.errors import ConfigError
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


MIXERS = ("clip", "attitude")


def check_mixer(mode) -> str:
    """`mode` if it is one of MIXERS, else a one-line ConfigError naming `physics.mixer`."""
    if mode not in MIXERS:
        raise ConfigError(f"physics.mixer: expected one of {list(MIXERS)}, got {mode!r}")
    return mode


class Mixer:
    """Inverts the allocation matrix of one quad type; `mode` is one of MIXERS."""

    def __init__(self, quad: QuadParams, mode: str = "clip"):
        self.mode = check_mixer(mode)
        pos = quad.rotor_positions
        self.allocation = np.vstack([np.ones(4), pos[:, 1], -pos[:, 0], quad.drag_ratio])
        self._inverse_t = np.linalg.inv(self.allocation).T
        self.max_force = quad.max_rotor_force

    def wrench(self, forces: np.ndarray) -> np.ndarray:
        """(N, 4) rotor forces -> (N, 4) body wrench [N, N m, N m, N m]."""
        return forces @ self.allocation.T

    def mix(self, wrench: np.ndarray) -> MixResult:
        """(N, 4) body wrench -> rotor forces in [0, f_max] (clipped, or attitude first)."""
        requested = wrench @ self._inverse_t
        if self.mode == "clip":
            forces = np.clip(requested, 0.0, self.max_force)
        else:
            forces = self._attitude_first(requested)
        return MixResult(forces=forces, requested=requested, saturated=forces != requested)

    def _attitude_first(self, requested: np.ndarray) -> np.ndarray:
        """Forces with the torques of `requested` (N, 4) kept (scaled down only when their spread
        exceeds f_max) and the collective share moved to the nearest that fits [0, f_max]; a quad
        whose forces fit keeps them exactly (whatever the others do)."""
        forces = requested.copy()
        out = np.flatnonzero(((requested < 0.0) | (requested > self.max_force)).any(axis=1))
        if not len(out):
            return forces
        wanted = requested[out]
        collective = wanted.mean(axis=1, keepdims=True)  # the thrust's share per rotor (allocation row 1)
        torque = wanted - collective  # each rotor's part of the torques (sums to 0)
        spread = torque.max(axis=1, keepdims=True) - torque.min(axis=1, keepdims=True)
        torque = torque * np.minimum(1.0, self.max_force / np.maximum(spread, np.finfo(float).tiny))
        low, high = -torque.min(axis=1, keepdims=True), self.max_force - torque.max(axis=1, keepdims=True)
        # the clip only removes rounding (low <= high by construction)
        forces[out] = np.clip(torque + np.clip(collective, low, high), 0.0, self.max_force)
        return forces
