"""Formation offsets (2.9)-(2.12) and preassigned altitudes, or absolute goals.

Each agent i gets an offset o_i (its slot relative to agent 1's slot).  The
relative state from agent i to agent j used by consensus (4.3) is then
(2.12):  x_r,ij = o_j - o_i  (the desired x_j - x_i).

Our extension for swaps and goal assignments (`shape = "goals"`): each agent
has an absolute goal g (x, y, z) [m] and flies to it with no consensus (the
graph is then used only by avoidance with `neighbours = "graph"`).  Its
desired position is a point at most `lead` [m] ahead of it on the straight
line to its goal, x_d = x + (g - x) min(1, lead / |g - x|), and psi_d = 0, so
that the thesis' DMC (alpha = 0.6) cruises instead of flying on the tilt limit (docs/dmc.md,
"Measurements behind the implementation").  Its slot offsets are
the goals' x, y and its altitudes their z, so the formation error of the
metrics (slots relative to the team's centre) is zero exactly when every
agent is at its goal up to a common shift, which absolute goal tracking
does not leave.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.errors import ConfigError
from mjdmc.settings import NUMBER, PAIRS, POINTS, STRING, check_fields, setting

#: the formation's kinds (`FormationConfig.shape`)
SHAPES = ("ring", "explicit", "goals")


@dataclass(frozen=True)
class FormationConfig:
    """Formation slots: a ring of `radius` [m] (2.9)-(2.12) or explicit (N, 2) `offsets`
    [m] relative to agent 1, agent i flying at altitude + (i - 1) altitude_step [m]; or ("goals")
    absolute (N, 3) `goals` [m], no consensus, each approached with a desired position at most `lead`
    [m] ahead."""

    shape: str = setting("ring", STRING, "a ring, explicit offsets, or absolute goals (ours)", choices=SHAPES)
    radius: float = setting(7.5, NUMBER, "the ring's radius (2.9)-(2.11)", unit="m", range="(0, inf)", magnitude=True)
    altitude: float = setting(15.0, NUMBER, "agent 1's preassigned altitude", unit="m", range="(0, inf)",
                              magnitude=True)
    altitude_step: float = setting(0.0, NUMBER, "agent i flies at altitude + (i - 1) altitude_step", unit="m",
                                   magnitude=True, rule="every agent above the ground")
    offsets: tuple[tuple[float, float], ...] | None = setting(None, PAIRS, "shape \"explicit\": each agent's slot "
                                                              "relative to agent 1's", unit="m", magnitude=True,
                                                              rule="one pair per agent")
    goals: tuple[tuple[float, float, float], ...] | None = setting(None, POINTS, "shape \"goals\": each agent's "
                                                                   "absolute goal (no consensus, psi_d = 0)",
                                                                   unit="m", magnitude=True,
                                                                   rule="one point per agent, z > 0")
    lead: float = setting(3.0, NUMBER, "shape \"goals\": the desired position is at most this far ahead on the "
                          "line to the goal", unit="m", range="(0, inf)", magnitude=True)

    def __post_init__(self) -> None:
        check_fields(self, "formation")

    @property
    def absolute(self) -> bool:
        """Whether the agents fly to absolute goals (no consensus)."""
        return self.shape == "goals"

    def slot_offsets(self, n_agents: int) -> np.ndarray:
        """(N, 2) slot offsets o_i [m] (with goals: the goals' x, y)."""
        if self.shape == "ring":
            return ring_offsets(n_agents, self.radius)
        if self.shape == "explicit":
            offsets = np.asarray(self.offsets, dtype=float)
            if offsets.shape != (n_agents, 2):
                raise ConfigError(f"formation.offsets: expected {n_agents} pairs [dx, dy], got shape {offsets.shape}")
            return offsets
        if self.shape == "goals":
            return self.goal_positions(n_agents)[:, :2]
        raise ConfigError(f"formation.shape: expected one of {list(SHAPES)}, got {self.shape!r}")

    def altitudes(self, n_agents: int) -> np.ndarray:
        """(N,) preassigned altitudes z_d [m] (with goals: the goals' z)."""
        if self.shape == "goals":
            return self.goal_positions(n_agents)[:, 2]
        return altitudes(n_agents, self.altitude, self.altitude_step)

    def goal_positions(self, n_agents: int) -> np.ndarray:
        """(N, 3) absolute goals [m] of shape "goals" (each above the ground)."""
        goals = np.asarray(self.goals if self.goals is not None else (), dtype=float)
        if goals.shape != (n_agents, 3):
            raise ConfigError(f"formation.goals: expected {n_agents} points [x, y, z], got shape {goals.shape}")
        if not np.all(goals[:, 2] > 0):
            raise ConfigError(f"formation.goals: expected every goal above the ground (z > 0), got z = "
                              f"{goals[:, 2].min()}")
        return goals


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
