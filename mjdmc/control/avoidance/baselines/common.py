"""What the baselines share: their parameters' checks, the settings they fly with, and neighbours' velocities.

A baseline knows of its neighbours what the DMC team's messages carry
(`Knowledge.inbox`: positions, time stamps).  The velocity methods (ORCA,
the barrier certificates) need the neighbours' velocities, which no message
carries: `ReceivedMotion` estimates them by a finite difference of each
neighbour's last two received positions over their time stamps, per
(receiver, sender) pair (docs/arena.md, "What an agent knows").
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from mjdmc.bounds import MAX_MAGNITUDE
from mjdmc.control.avoidance.rules import Knowledge, OutputRows, RuleContext
from mjdmc.control.avoidance.separating import IMPLIED
from mjdmc.errors import ConfigError

#: what every baseline sets wherever the scenario does not: the flight settings of the separating rule (the
#: attitude-first mixer, the DMC's tilt rows of 0.3 rad, every agent within the sensing range as a
#: neighbour), so that the arena compares avoidance methods on one plant, one controller and one sensing
#: (the coupled move problems, which carry the baselines' rows, go the package's default route, the
#: compiled kernel, unless a baseline names another: docs/arena.md, "The move problems' solver")
BASELINE_SETTINGS = dict(IMPLIED)

#: what every baseline needs (`register_avoidance_rule(requires=)`: implied where the scenario writes
#: nothing, refused in one line where it writes another value): its rows bound the DMC's predicted
#: positions, so they need the prediction with its free response, and the start without the thesis'
#: u_mpc(0) = 0 (docs/arena.md, "What they need", with the control runs)
BASELINE_REQUIRED = {
    "control.initial_input": ("hold", "its rows bound the predicted positions, and on the thesis' geometry "
                                      "u_mpc(0) = 0 brought pairs within 2 r_s or tilts past 0.35 rad: "
                                      "docs/arena.md"),
    "avoidance.bound": ("prediction", "its rows hold on the predicted positions, free response included: "
                                      "docs/arena.md")}


@dataclass(frozen=True)
class Param:
    """One parameter of `avoidance.params`: its default, its range [low, high] (low excluded when
    `open_low`), whether it is an integer, and its unit (for the error message)."""

    default: float
    low: float
    high: float = MAX_MAGNITUDE
    integer: bool = False
    open_low: bool = False
    unit: str = "a number"

    def accepts(self, value) -> bool:
        if isinstance(value, bool) or not isinstance(value, int if self.integer else (int, float)):
            return False
        above = value > self.low if self.open_low else value >= self.low
        return bool(np.isfinite(value) and above and value <= self.high)

    def expected(self) -> str:
        low = "(" if self.open_low else "["
        return f"{self.unit} in {low}{self.low:g}, {self.high:g}]"


def check_params(config, spec: Mapping[str, Param]) -> None:
    """One-line `ConfigError` naming `avoidance.params.<key>` for an unknown key or a value out of its range."""
    unknown = sorted(set(map(str, config.params)) - set(spec))
    if unknown:
        raise ConfigError(f"avoidance.params.{unknown[0]}: unknown key (avoidance.method = {config.method!r} "
                          f"takes {sorted(spec)})")
    for key, value in config.params.items():
        if not spec[key].accepts(value):
            raise ConfigError(f"avoidance.params.{key}: expected {spec[key].expected()}, got {value!r:.40}")


def read_params(config, spec: Mapping[str, Param]) -> dict[str, float]:
    """The parameters in effect: the scenario's, else the defaults."""
    return {key: config.params.get(key, p.default) for key, p in spec.items()}


class ReceivedMotion:
    """Each agent's estimate of its neighbours' positions now and velocities, from their messages alone.

    Per (receiver, sender) pair it keeps the last received position and time stamp.  A message with a
    newer stamp gives the velocity (p_new - p_old) / (stamp_new - stamp_old) [m/s] (the mean velocity
    over the last interval between two received messages, a control period when every message
    arrives); a message heard for the first time gives 0 (nothing to difference yet); the same
    message again (lost messages, `[communication]`) keeps the last estimate.  The position now is the
    received one carried forward at that velocity over the message's age, now - stamp.

    `own` estimates the agent's own velocity the same way, from its own positions at its control
    instants: a relative velocity of two finite differences carries no artefact of one estimate
    lagging the other (the measured velocity is instantaneous, a finite difference half a period
    old: two agents accelerating alike would see a relative velocity along their acceleration)."""

    def __init__(self, n_agents: int):
        self.position = np.zeros((n_agents, n_agents, 3))
        self.stamp = np.full((n_agents, n_agents), -np.inf)
        self.velocity = np.zeros((n_agents, n_agents, 3))
        self.own_position = np.zeros((n_agents, 3))
        self.own_time = np.full(n_agents, -np.inf)
        self.own_velocity = np.zeros((n_agents, 3))

    def own(self, knowledge: Knowledge) -> np.ndarray:
        """(A, 3) [m/s] each agent's velocity: the finite difference of its last two positions at its
        control instants (0 at its first)."""
        agents = knowledge.agents
        last = self.own_time[agents]
        newer = knowledge.time > last
        heard = newer & np.isfinite(last)
        interval = np.where(heard, knowledge.time - last, 1.0)[:, None]
        velocity = np.where(heard[:, None], (knowledge.position - self.own_position[agents]) / interval,
                            np.where(newer[:, None], 0.0, self.own_velocity[agents]))
        self.own_velocity[agents] = velocity
        self.own_position[agents[newer]] = knowledge.position[newer]
        self.own_time[agents[newer]] = knowledge.time
        return velocity

    def update(self, knowledge: Knowledge) -> tuple[np.ndarray, np.ndarray]:
        """(position now (E, 3) [m], velocity (E, 3) [m/s]) of the senders of the E messages of the inbox."""
        inbox = knowledge.inbox
        i, j = knowledge.agents[inbox.receiver], inbox.sender
        last = self.stamp[i, j]
        newer = inbox.stamp > last
        heard = newer & np.isfinite(last)
        velocity = self.velocity[i, j]
        interval = np.where(heard, inbox.stamp - last, 1.0)[:, None]
        velocity = np.where(heard[:, None], (inbox.position - self.position[i, j]) / interval,
                            np.where(newer[:, None], 0.0, velocity))
        self.velocity[i, j] = velocity
        self.position[i[newer], j[newer]] = inbox.position[newer]
        self.stamp[i[newer], j[newer]] = inbox.stamp[newer]
        return inbox.position + velocity * (knowledge.time - inbox.stamp)[:, None], velocity


class WindowRule:
    """The frame of a rule on each agent's mean motion over the next K = `avoidance.params.window` control
    periods (ORCA, the barrier certificates): its parameters in effect (`params`, from the subclass's
    `PARAMS`), r_s, the sensing range, the control period, the one 1-based step K its rows bound, and the
    neighbours' motion as the agent's messages give it."""

    wants_predictions = False
    PARAMS: Mapping[str, Param] = {}

    def __init__(self, config, context: RuleContext):
        self.params = read_params(config, self.PARAMS)
        self.r_s, self.range, self.dt = config.safety_radius, config.sensing_range, context.sample_time
        self.margin = float(self.params["margin"])
        self.steps = np.array([min(int(self.params["window"]), context.horizon)])
        self.motion = ReceivedMotion(context.n_agents)


def obstacle_pairs(knowledge: Knowledge, reach: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                                                 np.ndarray]:
    """The (agent, sphere) pairs whose surface is within `reach` [m] of the agent: (agent (F,), centre (F, 3)
    [m], velocity (F, 3) [m/s], radius (F,) [m], moving (F,) bool), static spheres first, then the moving
    ones the agent knows (`Knowledge.moving`, at their measured centres and velocities)."""
    centers, radii = knowledge.obstacle_centers, knowledge.obstacle_radii
    clearance = np.linalg.norm(knowledge.position[:, None] - centers[None], axis=2) - radii[None]  # (A, M)
    agent, sphere = np.nonzero(clearance <= reach)
    parts = [(agent, centers[sphere], np.zeros((len(agent), 3)), radii[sphere], np.zeros(len(agent), bool))]
    moving = knowledge.moving
    if moving is not None and len(moving.radii):
        agent, sphere = np.nonzero(moving.known)
        parts.append((agent, moving.centers[agent, sphere], moving.velocities[agent, sphere], moving.radii[sphere],
                      np.ones(len(agent), bool)))
    return tuple(np.concatenate([p[k] for p in parts]) for k in range(5))


def half_space_rows(agent: np.ndarray, normal: np.ndarray, lower: np.ndarray, steps: np.ndarray) -> OutputRows:
    """Rows normal[e] . y_hat_agent[e](k) >= lower[e, s] at the 1-based horizon steps k = steps[s]: E
    constraints (agent (E,) indexing the A agents, unit normals (E, 3) [-], bounds (E, K) [m]) as E K rows."""
    E, K = lower.shape
    step = np.tile(steps, E)
    return OutputRows(np.repeat(agent, K), np.repeat(normal, K, axis=0), step, step, lower.reshape(-1),
                      np.full(E * K, np.inf))
