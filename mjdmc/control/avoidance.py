"""Conditional output constraints for collision and obstacle avoidance (Chapter 5.1, 5.4).

Each agent turns its own prediction, its position, and what it knows of
others (its in-neighbours' messages; the static obstacles) into bounds on
its predicted x, y, z outputs over the horizon:

    lower[a, k] <= x_hat_a(t + k) = free_a(k) + (G_a du_a)(k) <= upper[a, k]

i.e. (5.4)-(5.5) with x_max = upper, x_min = lower (+-inf where inactive).

Cases (Algorithms 1-4):

1. actual distance r (5.1) to a neighbour <= r_a: z_e = r_a - r (5.11),
   z_max = z_i - z_e (5.12); z only.  (The closest neighbour sets z_e.)
2. predicted distance r_p (5.2) <= r_a anywhere on the horizon: in the
   agent's one predetermined direction, the shape rule of Table 5.1 with
   sigma_1 = the predicted output at the earliest such step and sigma_2 =
   at the end of the horizon.
3. actual distance r <= r_a: x and y held at the current position on the
   side the agent is moving to (Table 5.2, from the previous and current
   positions; no bound on an axis with no motion); z evasion
   z_min = z_i + z_e (5.13, agents with evasion +1) or z_max = z_i - z_e
   (5.14, evasion -1), with the complementary z_max = +inf resp. z_min = 0.
   Algorithm 3's "(??)" is read as (5.13)/(5.14) (BRIEF §8).
4. predicted distance to an obstacle's *surface*, |x_hat - c| - R <= r_a:
   Table 5.1 on every axis x, y, z.

Table 5.1 (h) prints x_min = +inf; it must be -inf (BRIEF §8).  Several
neighbours or obstacles combine by taking the tightest bound.  The predicted
positions are the corrected free responses (Algorithms 2 and 4, step 4: the
prediction after (4.14), before the new moves); neighbours are at their
current positions (5.2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.errors import ConfigError

CASES = (0, 1, 2, 3, 4)
DIRECTIONS = ("x", "y", "z")
RULES = ("shape", "side")


@dataclass(frozen=True)
class AvoidanceConfig:
    """Which case, and its distances.

    Attributes:
        case: 0 (none), 1, 2, 3 (collision avoidance) or 4 (obstacles).
        safety_radius: r_s [m]; the pair safety distance is 2 r_s.
        distance: avoidance distance r_a [m], > 2 r_s.
        directions: Case 2, one of "x", "y", "z" per agent.
        evasion: Case 3, +1 (up) or -1 (down) per agent.
        rule: Cases 2 and 4, how a bound's side is chosen: "shape" (the
            thesis' Table 5.1: against the predicted motion) or "side"
            (our variant: against the other body, i.e. the agent may not
            come closer along that axis but may always move away).
        evasion_floor: Cases 1 and 3, our variant: z_max of (5.12)/(5.14)
            is never set below this altitude [m] (None: the thesis, no floor).
    """

    case: int = 0
    safety_radius: float = 0.75
    distance: float = 7.0
    directions: tuple[str, ...] | None = None
    evasion: tuple[int, ...] | None = None
    rule: str = "shape"
    evasion_floor: float | None = None

    def validate(self, n_agents: int) -> None:
        if self.case not in CASES:
            raise ConfigError(f"avoidance.case: expected one of {list(CASES)}, got {self.case!r}")
        if not (np.isfinite(self.safety_radius) and self.safety_radius > 0):
            raise ConfigError(f"avoidance.safety_radius: expected a positive number, got {self.safety_radius}")
        if self.case and not (np.isfinite(self.distance) and self.distance > 2 * self.safety_radius):
            raise ConfigError(f"avoidance.distance: expected r_a > 2 r_s = {2 * self.safety_radius}, "
                              f"got {self.distance}")
        if self.evasion_floor is not None and not (np.isfinite(self.evasion_floor) and self.evasion_floor >= 0):
            raise ConfigError(f"avoidance.evasion_floor: expected a number >= 0, got {self.evasion_floor}")
        if self.rule not in RULES:
            raise ConfigError(f"avoidance.rule: expected one of {RULES}, got {self.rule!r}")
        if self.case == 2:
            if self.directions is None or len(self.directions) != n_agents:
                got = "none" if self.directions is None else len(self.directions)
                raise ConfigError(f"avoidance.directions: expected one direction per agent ({n_agents}), got {got}")
            bad = [d for d in self.directions if d not in DIRECTIONS]
            if bad:
                raise ConfigError(f"avoidance.directions: expected each of {DIRECTIONS}, got {bad[0]!r}")
        if self.case == 3:
            if self.evasion is None or len(self.evasion) != n_agents:
                got = "none" if self.evasion is None else len(self.evasion)
                raise ConfigError(f"avoidance.evasion: expected one of +1/-1 per agent ({n_agents}), got {got}")
            bad = [e for e in self.evasion if e not in (1, -1)]
            if bad:
                raise ConfigError(f"avoidance.evasion: expected +1 or -1, got {bad[0]!r}")


def shape_bounds(sigma1: float, sigma2: float, vertical: bool) -> tuple[float, float]:
    """Table 5.1: (lower, upper) from the constraint value sigma_1 and the horizon's end sigma_2.

    x and y: a rising prediction is capped at sigma_1, a falling one floored
    at sigma_1 (equal: capped).  z never gets a cap at or below the ground
    (z = 0) and keeps z_min = 0 where the table says so."""
    equal = np.isclose(sigma1, sigma2, rtol=0.0, atol=1e-9)
    if not vertical:
        if equal or sigma1 < sigma2:
            return -np.inf, sigma1  # (a), (c), (e), (g), (h) with x_min = -inf
        return sigma1, np.inf  # (b), (d), (f)
    if equal:
        return (0.0, sigma1) if sigma1 > 0 else (0.0, np.inf)  # (g), (h)
    if sigma1 < sigma2:
        return (0.0, sigma1) if sigma1 > 0 else (0.0, np.inf)  # (a); (c), (e)
    if sigma1 >= 0 and (sigma2 > 0 or sigma1 > 0):
        return sigma1, np.inf  # (b), (d)
    return 0.0, np.inf  # (f)


class AgentAvoidance:
    """Output bounds of one agent (0-based `index`)."""

    def __init__(self, config: AvoidanceConfig, index: int, n_p: int,
                 obstacle_centers: np.ndarray | None = None, obstacle_radii: np.ndarray | None = None):
        self.config = config
        self.index = index
        self.n_p = n_p
        self.centers = np.zeros((0, 3)) if obstacle_centers is None else np.asarray(obstacle_centers, float)
        self.radii = np.zeros(0) if obstacle_radii is None else np.asarray(obstacle_radii, float)
        self.previous_position: np.ndarray | None = None
        #: axes (0 x, 1 y, 2 z) constrained at the last step
        self.active = np.zeros(3, dtype=bool)

    def bounds(self, position: np.ndarray, free: np.ndarray, neighbours: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), each (3, n_p), from position (3,), free predictions (3, n_p) of x, y, z
        and neighbour positions (d, 3)."""
        lower = np.full((3, self.n_p), -np.inf)
        upper = np.full((3, self.n_p), np.inf)
        case, r_a = self.config.case, self.config.distance
        previous = position if self.previous_position is None else self.previous_position
        self.previous_position = position.copy()
        lo, hi = np.full(3, -np.inf), np.full(3, np.inf)
        if case in (1, 3) and len(neighbours):
            r = np.linalg.norm(neighbours - position, axis=1)
            if np.any(r <= r_a):
                z_e = r_a - r.min()
                floor = -np.inf if self.config.evasion_floor is None else self.config.evasion_floor
                if case == 1:
                    hi[2] = max(position[2] - z_e, floor)  # (5.11)-(5.12)
                else:
                    for a in (0, 1):  # Table 5.2
                        if previous[a] < position[a]:
                            hi[a] = position[a]
                        elif previous[a] > position[a]:
                            lo[a] = position[a]
                    if self.config.evasion[self.index] > 0:
                        lo[2] = position[2] + z_e  # (5.13)
                    else:
                        hi[2], lo[2] = max(position[2] - z_e, floor), 0.0  # (5.14)
        elif case == 2 and len(neighbours):
            a = DIRECTIONS.index(self.config.directions[self.index])
            r_p = np.linalg.norm(free.T[:, None, :] - neighbours[None, :, :], axis=2)  # (n_p, d)
            for j in range(len(neighbours)):
                self._apply_shape(r_p[:, j], free, (a,), lo, hi, neighbours[j])
        elif case == 4 and len(self.radii):
            clearance = np.linalg.norm(free.T[:, None, :] - self.centers[None], axis=2) - self.radii
            for o in range(len(self.radii)):
                self._apply_shape(clearance[:, o], free, (0, 1, 2), lo, hi, self.centers[o])
        lower[:] = lo[:, None]
        upper[:] = hi[:, None]
        self.active = np.isfinite(lo) | np.isfinite(hi)
        return lower, upper

    def _apply_shape(self, distance: np.ndarray, free: np.ndarray, axes, lo: np.ndarray, hi: np.ndarray,
                     other: np.ndarray) -> None:
        near = np.flatnonzero(distance <= self.config.distance)
        if len(near) == 0:
            return
        k1 = near[0]
        for a in axes:
            sigma1 = free[a, k1]
            if self.config.rule == "side":
                # no closer to the other body along a than the nearer of now and sigma_1
                # (the nearer, so that a prediction moving away cannot ratchet the bound outwards)
                now = free[a, 0]
                if sigma1 >= other[a]:
                    low, high = min(sigma1, now), np.inf
                else:
                    low, high = -np.inf, max(sigma1, now)
            else:
                low, high = shape_bounds(sigma1, free[a, -1], vertical=a == 2)
            lo[a] = max(lo[a], low)
            hi[a] = min(hi[a], high)


def shape_bounds_array(sigma1: np.ndarray, sigma2: np.ndarray, vertical: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`shape_bounds` for arrays of (sigma_1, sigma_2, vertical), element by element."""
    equal = np.isclose(sigma1, sigma2, rtol=0.0, atol=1e-9)
    rising = equal | (sigma1 < sigma2)
    inf = np.full(sigma1.shape, np.inf)
    low = np.where(rising, -inf, sigma1)  # horizontal rows
    high = np.where(rising, sigma1, inf)
    cap = rising & (sigma1 > 0)  # (a), (g): 0 <= z <= sigma_1; else z >= 0 ((c), (e), (f), (h))
    above = ~rising & (sigma1 >= 0) & ((sigma2 > 0) | (sigma1 > 0))  # (b), (d): z >= sigma_1
    v_low = np.where(above, sigma1, 0.0)
    v_high = np.where(cap, sigma1, inf)
    return np.where(vertical, v_low, low), np.where(vertical, v_high, high)


def team_bounds(avoidances: list[AgentAvoidance], positions: np.ndarray, free: np.ndarray,
                in_neighbours: list[list[int]]) -> tuple[np.ndarray, np.ndarray] | None:
    """`AgentAvoidance.bounds` of every agent at once for Cases 2 and 4 with the "shape" rule:
    (lower, upper), each (N, 3), constant over the horizon; positions (N, 3), free (N, 3, n_p).
    Updates each agent's `previous_position` and `active` as `bounds` does.  None for the other
    cases and rules (the caller then asks each agent)."""
    config = avoidances[0].config
    if config.case not in (2, 4) or config.rule != "shape":
        return None
    n = len(avoidances)
    lo, hi = np.full((n, 3), -np.inf), np.full((n, 3), np.inf)
    if config.case == 2:
        agent = np.repeat(np.arange(n), [len(j) for j in in_neighbours])
        if len(agent):
            other = positions[np.concatenate([np.asarray(j, dtype=int) for j in in_neighbours])]
            axis = np.array([DIRECTIONS.index(config.directions[i]) for i in agent])
            distance = np.linalg.norm(free[agent] - other[:, :, None], axis=1)  # (E, n_p), (5.2)
            _shape_into(distance, free[agent, axis], axis, agent, config.distance, lo, hi)
    elif len(avoidances[0].radii):
        centers, radii = avoidances[0].centers, avoidances[0].radii
        m = len(radii)
        clearance = np.linalg.norm(free[:, None, :, :] - centers[None, :, :, None], axis=2) - radii[None, :, None]
        agent = np.repeat(np.arange(n), m * 3)
        obstacle = np.tile(np.repeat(np.arange(m), 3), n)
        axis = np.tile(np.arange(3), n * m)
        _shape_into(clearance[agent, obstacle], free[agent, axis], axis, agent, config.distance, lo, hi)
    for i, a in enumerate(avoidances):
        a.previous_position = positions[i].copy()
        a.active = np.isfinite(lo[i]) | np.isfinite(hi[i])
    return lo, hi


def _shape_into(distance: np.ndarray, along: np.ndarray, axis: np.ndarray, agent: np.ndarray, r_a: float,
                lo: np.ndarray, hi: np.ndarray) -> None:
    """Table 5.1 for E (agent, other, axis) rows: distance (E, n_p) to the other body, the agent's
    prediction along the axis (E, n_p); the tightest bounds go into lo, hi (N, 3)."""
    near = distance <= r_a
    hit = near.any(axis=1)
    if not hit.any():
        return
    rows = np.flatnonzero(hit)
    k1 = near[rows].argmax(axis=1)
    sigma1 = along[rows, k1]
    low, high = shape_bounds_array(sigma1, along[rows, -1], axis[rows] == 2)
    np.maximum.at(lo, (agent[rows], axis[rows]), low)
    np.minimum.at(hi, (agent[rows], axis[rows]), high)
