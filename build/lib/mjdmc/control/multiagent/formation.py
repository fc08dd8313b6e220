"""Formation offsets (2.9)-(2.12) and preassigned altitudes.

Each agent i gets an offset o_i (its slot relative to agent 1's slot).  The
relative state from agent i to agent j used by consensus (4.3) is then
(2.12):  x_r,ij = o_j - o_i  (the desired x_j - x_i).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.errors import ConfigError


@dataclass(frozen=True)
class FormationConfig:
    """Formation slots: a ring of `radius` [m] (2.9)-(2.12) or explicit (N, 2) `offsets`
    [m] relative to agent 1; agent i flies at altitude + (i - 1) altitude_step [m]."""

    shape: str = "ring"
    radius: float = 7.5
    altitude: float = 15.0
    altitude_step: float = 0.0
    offsets: tuple[tuple[float, float], ...] | None = None

    def slot_offsets(self, n_agents: int) -> np.ndarray:
        """(N, 2) slot offsets o_i [m]."""
        if self.shape == "ring":
            return ring_offsets(n_agents, self.radius)
        if self.shape == "explicit":
            offsets = np.asarray(self.offsets, dtype=float)
            if offsets.shape != (n_agents, 2):
                raise ConfigError(f"formation.offsets: expected {n_agents} pairs [dx, dy], got shape {offsets.shape}")
            return offsets
        raise ConfigError(f"formation.shape: expected 'ring' or 'explicit', got {self.shape!r}")

    def altitudes(self, n_agents: int) -> np.ndarray:
        """(N,) preassigned altitudes z_d [m]."""
        return altitudes(n_agents, self.altitude, self.altitude_step)


def ring_offsets(n_agents: int, radius: float) -> np.ndarray:
    """(N, 2) offsets r_i1 = r_c,i - r_c,1 of a ring of `radius` [m] (2.9)-(2.11).

    gamma_i = 2 pi (i - 1) / N is the accumulated angle of agent i around the
    ring, measured from agent 1; r_c,i = radius R(gamma_i) [1 0]^T."""
    if n_agents < 1:
        raise ConfigError(f"agents: expected at least 1 agent, got {n_agents}")
    if not (np.isfinite(radius) and radius > 0):
        raise ConfigError(f"formation.radius: expected a positive number, got {radius}")
    gamma = 2 * np.pi * np.arange(n_agents) / n_agents
    centre = radius * np.column_stack([np.cos(gamma), np.sin(gamma)])
    return centre - centre[0]


def relative_offsets(offsets: np.ndarray) -> np.ndarray:
    """(N, N, k) x_r,ij = o_j - o_i (2.12)."""
    offsets = np.asarray(offsets, dtype=float)
    return offsets[None, :, :] - offsets[:, None, :]


def altitudes(n_agents: int, altitude: float, altitude_step: float = 0.0) -> np.ndarray:
    """(N,) preassigned altitude of each agent [m]: altitude + (i - 1) * altitude_step.

    The 3-D formation of §6.2.5 ("a relative altitude of 2 meters with their
    (increasing numbered) neighbour") uses altitude_step = 2."""
    if not (np.isfinite(altitude) and altitude > 0):
        raise ConfigError(f"formation.altitude: expected a positive number, got {altitude}")
    if not np.isfinite(altitude_step):
        raise ConfigError(f"formation.altitude_step: expected a number, got {altitude_step}")
    z = altitude + altitude_step * np.arange(n_agents)
    if np.any(z <= 0):
        raise ConfigError(f"formation.altitude_step: {altitude_step} puts an agent at or below the ground")
    return z
