"""The thesis' conditional output constraints, Cases 1-4 (Chapter 5.1, 5.4), as avoidance rules.

Each agent turns its own prediction, its position, and what it knows of
others (its in-neighbours' messages; the static obstacles) into bounds on
its predicted x, y, z outputs over the whole horizon,

    lower[a] <= x_hat_a(t + k) = free_a(k) + (G_a du_a)(k) <= upper[a],

i.e. (5.4)-(5.5) with x_max = upper, x_min = lower (+-inf where inactive).
Rules registered here (`[avoidance] method`, or the alias `case = 1..4`):

- "case1" (Algorithm 1): actual distance r (5.1) to a neighbour <= r_a:
  z_e = r_a - r (5.11), z_max = z_i - z_e (5.12); z only.  (The closest
  neighbour sets z_e.)  Ours, with `avoidance.evasion` set: the agents with
  +1 evade up instead, z_min = z_i + z_e as Case 3's (5.13), so that two
  neighbours at one altitude do not take the same cap.
- "case2" (Algorithm 2): predicted distance r_p (5.2) <= r_a anywhere on the
  horizon: in the agent's one predetermined direction, the shape rule of
  Table 5.1 with sigma_1 = the predicted output at the earliest such step
  and sigma_2 = at the end of the horizon.
- "case3" (Algorithm 3): actual distance r <= r_a: x and y held at the
  current position on the side the agent is moving to (Table 5.2, from the
  previous and current positions; no bound on an axis with no motion); z
  evasion z_min = z_i + z_e (5.13, agents with evasion +1) or z_max = z_i -
  z_e (5.14, evasion -1), with the complementary z_max = +inf resp. z_min =
  0.  Algorithm 3's "(??)" is read as (5.13)/(5.14).
- "case4" (Algorithm 4): predicted distance to an obstacle's *surface*,
  |x_hat - c| - R <= r_a: Table 5.1 on every axis x, y, z (a sphere that
  moves: in its own frame, `Case4`).

Several neighbours or obstacles combine by taking the tightest bound.  The
predicted positions are the corrected free responses (Algorithms 2 and 4,
step 4: the prediction after (4.14), before the new moves); neighbours are
at the positions their messages carry (5.2).  Every rule works on arrays of
(agent, neighbour) or (agent, obstacle) pairs, for one agent or a team.
"""

from __future__ import annotations

import numpy as np

from mjdmc.control.avoidance.rules import (Knowledge, OutputRows, RuleContext, check_no_params,
                                           register_avoidance_rule)
from mjdmc.control.avoidance.table_5_1 import shape_bounds_array
from mjdmc.errors import ConfigError

DIRECTIONS = ("x", "y", "z")


def _check_per_agent(values, n_agents: int, key: str, one: str, allowed, each: str) -> None:
    """`avoidance.<key>` holds one of `allowed` per agent, else a one-line ConfigError."""
    if values is None or len(values) != n_agents:
        got = "none" if values is None else len(values)
        raise ConfigError(f"avoidance.{key}: expected {one} per agent ({n_agents}), got {got}")
    bad = [v for v in values if v not in allowed]
    if bad:
        raise ConfigError(f"avoidance.{key}: expected {each}, got {bad[0]!r}")


def _check_case2(config, n_agents: int) -> None:
    check_no_params(config)
    _check_per_agent(config.directions, n_agents, "directions", "one direction", DIRECTIONS, f"each of {DIRECTIONS}")


def _check_case1(config, n_agents: int) -> None:
    check_no_params(config)
    if config.evasion is not None:
        _check_per_agent(config.evasion, n_agents, "evasion", "one of +1/-1", (1, -1), "+1 or -1")


def _check_case3(config, n_agents: int) -> None:
    check_no_params(config)
    _check_per_agent(config.evasion, n_agents, "evasion", "one of +1/-1", (1, -1), "+1 or -1")


def _open_bounds(size: int) -> tuple[np.ndarray, np.ndarray]:
    return np.full((size, 3), -np.inf), np.full((size, 3), np.inf)


def _nearest_within(knowledge: Knowledge, r_a: float) -> np.ndarray:
    """(A,) the actual distance (5.1) to the closest neighbour within r_a (inf: none)."""
    inbox = knowledge.inbox
    r = np.linalg.norm(inbox.position - knowledge.position[inbox.receiver], axis=1)
    closest = np.full(knowledge.size, np.inf)
    np.minimum.at(closest, inbox.receiver, np.where(r <= r_a, r, np.inf))
    return closest


def _first_conflict_bounds(distance: np.ndarray, along: np.ndarray, other: np.ndarray, axis: np.ndarray,
                           r_a: float, side_rule: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Table 5.1 (or the "side" variant) for E (agent, other body, axis) rows: distance (E, n_p) to the
    other body over the horizon, the agent's prediction along the axis (E, n_p), the other body's
    coordinate on it (E,).  Returns (rows in conflict (E,) indices, lower, upper, the 0-based earliest
    conflict step k1) for those rows."""
    near = distance <= r_a
    hit = near.any(axis=1)
    rows = np.flatnonzero(hit)
    if not len(rows):
        return rows, np.empty(0), np.empty(0), np.empty(0, dtype=int)
    k1 = near[rows].argmax(axis=1)  # the earliest step of the conflict
    sigma1 = along[rows, k1]
    if side_rule:
        # no closer to the other body along the axis than the nearer of now and sigma_1
        # (the nearer, so that a prediction moving away cannot ratchet the bound outwards)
        now = along[rows, 0]
        beyond = sigma1 >= other[rows]
        low = np.where(beyond, np.minimum(sigma1, now), -np.inf)
        high = np.where(beyond, np.inf, np.maximum(sigma1, now))
    else:
        low, high = shape_bounds_array(sigma1, along[rows, -1], axis[rows] == 2)
    return rows, low, high, k1


def _conflict_rows(size: int, agent: np.ndarray, axis: np.ndarray, low: np.ndarray, high: np.ndarray,
                   k1: np.ndarray, steps: str, horizon: int) -> OutputRows:
    """The conflicts' bounds (E,) on (agent, axis) as rows over the horizon steps `steps` selects
    (`AvoidanceConfig.rows`): all of them, merged per agent and axis into the tightest bound;
    the conflict step k1 (0-based) only; or k1 .. n_p."""
    if steps == "horizon":
        lower, upper = _open_bounds(size)
        np.maximum.at(lower, (agent, axis), low)
        np.minimum.at(upper, (agent, axis), high)
        return OutputRows.axis_bounds(lower, upper, horizon)
    weights = np.zeros((len(agent), 3))
    weights[np.arange(len(agent)), axis] = 1.0
    first = k1 + 1
    last = first if steps == "conflict" else np.full(len(agent), horizon)
    return OutputRows(agent, weights, first, last, low, high)


def _evade_in_z(lower: np.ndarray, upper: np.ndarray, z: np.ndarray, z_e: np.ndarray, up: np.ndarray,
                down: np.ndarray, floor: float, ground_row: bool) -> None:
    """Write the z evasion bounds in place: agents `up` (A,) take z_min = z + z_e (5.13), agents `down`
    z_max = z - z_e (5.12)/(5.14), never below `floor` [m], with the complementary z_min = 0 if `ground_row`."""
    lower[up, 2] = z[up] + z_e[up]
    upper[down, 2] = np.maximum(z[down] - z_e[down], floor)
    if ground_row:
        lower[down, 2] = 0.0


class Case1:
    """(5.11)-(5.12): a neighbour within r_a caps z at z_i - z_e (with `evasion`, ours: the agents
    with +1 are lifted to z_i + z_e instead, (5.13))."""

    wants_predictions = False
    couples_axes = False

    def __init__(self, config, context: RuleContext):
        self.r_a, self.horizon = config.distance, context.horizon
        self.floor = -np.inf if config.evasion_floor is None else config.evasion_floor
        self.ground_row = config.ground_row
        self.evasion = np.full(context.n_agents, -1) if config.evasion is None else np.asarray(config.evasion)

    def rows(self, knowledge: Knowledge) -> OutputRows:
        lower, upper = _open_bounds(knowledge.size)
        closest = _nearest_within(knowledge, self.r_a)
        near = np.isfinite(closest)
        z, z_e = knowledge.position[:, 2], self.r_a - closest
        up = near & (self.evasion[knowledge.agents] > 0)
        down = near & ~up
        _evade_in_z(lower, upper, z, z_e, up, down, self.floor, self.ground_row)
        return OutputRows.axis_bounds(lower, upper, self.horizon)


class Case3:
    """Table 5.2 on x and y, (5.13)/(5.14) on z, when a neighbour is within r_a."""

    wants_predictions = False
    couples_axes = False

    def __init__(self, config, context: RuleContext):
        self.r_a, self.horizon = config.distance, context.horizon
        self.evasion = np.asarray(config.evasion)
        self.floor = -np.inf if config.evasion_floor is None else config.evasion_floor
        self.previous = np.full((context.n_agents, 3), np.nan)  # each agent's position at its last step

    def rows(self, knowledge: Knowledge) -> OutputRows:
        agents, position = knowledge.agents, knowledge.position
        previous = np.where(np.isnan(self.previous[agents]), position, self.previous[agents])
        self.previous[agents] = position
        lower, upper = _open_bounds(knowledge.size)
        closest = _nearest_within(knowledge, self.r_a)
        near = np.isfinite(closest)
        z_e = self.r_a - closest
        moving_up, moving_down = previous[:, :2] < position[:, :2], previous[:, :2] > position[:, :2]
        upper[:, :2] = np.where(near[:, None] & moving_up, position[:, :2], np.inf)  # Table 5.2
        lower[:, :2] = np.where(near[:, None] & moving_down, position[:, :2], -np.inf)
        up = near & (self.evasion[agents] > 0)
        down = near & ~up
        _evade_in_z(lower, upper, position[:, 2], z_e, up, down, self.floor, ground_row=True)
        return OutputRows.axis_bounds(lower, upper, self.horizon)


class Case2:
    """Table 5.1 in each agent's predetermined direction, for every neighbour predicted within r_a."""

    wants_predictions = False
    couples_axes = False

    def __init__(self, config, context: RuleContext):
        self.r_a, self.horizon, self.side = config.distance, context.horizon, config.rule == "side"
        self.direction = np.array([DIRECTIONS.index(d) for d in config.directions])
        self.steps = config.rows

    def rows(self, knowledge: Knowledge) -> OutputRows:
        inbox = knowledge.inbox
        if not len(inbox):
            return OutputRows.none()
        agent = inbox.receiver
        axis = self.direction[knowledge.agents[agent]]
        free = knowledge.prediction[agent]  # (E, 3, n_p)
        distance = np.linalg.norm(free - inbox.position[:, :, None], axis=1)  # (5.2)
        along = free[np.arange(len(agent)), axis]
        other = inbox.position[np.arange(len(agent)), axis]
        rows, low, high, k1 = _first_conflict_bounds(distance, along, other, axis, self.r_a, self.side)
        return _conflict_rows(knowledge.size, agent[rows], axis[rows], low, high, k1, self.steps, self.horizon)


class Case4:
    """Table 5.1 on x, y and z for every obstacle whose surface is predicted within r_a.

    A sphere that moves (`Knowledge.moving`, known within the sensing range) is avoided in its own
    frame: Table 5.1 on the relative prediction r(k) = x_hat(k) - c(k), c(k) = c + v k delta its
    predicted centre, gives bounds lower <= r_a(k) <= upper per axis a, i.e. the per-step bounds
    lower + c_a(k) <= x_hat_a(k) <= upper + c_a(k).  Every axis takes the table's horizontal rows
    there (the relative z has no ground)."""

    wants_predictions = False
    couples_axes = False

    def __init__(self, config, context: RuleContext):
        self.r_a, self.horizon, self.side = config.distance, context.horizon, config.rule == "side"
        self.steps = config.rows
        self.dt = context.sample_time

    def rows(self, knowledge: Knowledge) -> OutputRows:
        static = self._static_rows(knowledge)
        moving = knowledge.moving
        if moving is None or not moving.known.any():
            return static
        return OutputRows.concatenate([static, self._moving_rows(knowledge)])

    def _moving_rows(self, knowledge: Knowledge) -> OutputRows:
        """Per-step bounds from Table 5.1 in the frame of each known moving sphere (class docstring)."""
        moving, n_p = knowledge.moving, self.horizon
        agent, sphere = np.nonzero(moving.known)
        center = moving.predicted(agent, sphere, np.arange(1, n_p + 1) * self.dt)  # (F, 3, n_p)
        relative = knowledge.prediction[agent] - center
        clearance = np.linalg.norm(relative, axis=1) - moving.radii[sphere][:, None]  # (F, n_p)
        F = len(agent)
        pair, axis = np.repeat(np.arange(F), 3), np.tile(np.arange(3), F)
        horizontal = np.zeros(3 * F)  # the sphere at the origin of the frame; axis 0 for all: the horizontal rows
        rows, low, high, _ = _first_conflict_bounds(clearance[pair], relative[pair, axis], horizontal, horizontal,
                                                    self.r_a, self.side)  # every step (`avoidance.rows`: the static rows)
        if not len(rows):
            return OutputRows.none()
        path = center[pair[rows], axis[rows]]  # (E, n_p) the sphere's coordinate along each row's axis
        E = len(rows)
        weights = np.zeros((E * n_p, 3))
        weights[np.arange(E * n_p), np.repeat(axis[rows], n_p)] = 1.0
        step = np.tile(np.arange(1, n_p + 1), E)
        return OutputRows(np.repeat(agent[pair[rows]], n_p), weights, step, step,
                          (low[:, None] + path).reshape(-1), (high[:, None] + path).reshape(-1))

    def _static_rows(self, knowledge: Knowledge) -> OutputRows:
        lower, upper = _open_bounds(knowledge.size)
        centers, radii = knowledge.obstacle_centers, knowledge.obstacle_radii
        A, M = knowledge.size, len(radii)
        free = knowledge.prediction  # (A, 3, n_p)
        clearance = np.linalg.norm(free[:, None] - centers[None, :, :, None], axis=2) - radii[None, :, None]
        agent = np.repeat(np.arange(A), M * 3)
        obstacle = np.tile(np.repeat(np.arange(M), 3), A)
        axis = np.tile(np.arange(3), A * M)
        rows, low, high, k1 = _first_conflict_bounds(clearance[agent, obstacle], free[agent, axis],
                                                     centers[obstacle, axis], axis, self.r_a, self.side)
        return _conflict_rows(A, agent[rows], axis[rows], low, high, k1, self.steps, self.horizon)


register_avoidance_rule("case1", Case1, validate=_check_case1)
register_avoidance_rule("case2", Case2, validate=_check_case2)
register_avoidance_rule("case3", Case3, validate=_check_case3)
register_avoidance_rule("case4", Case4)
