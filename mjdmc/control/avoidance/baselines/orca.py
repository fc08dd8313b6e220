"""ORCA, optimal reciprocal collision avoidance in 3-D, as a baseline (`[avoidance] method = "orca"`).

After van den Berg, Guy, Lin and Manocha, "Reciprocal n-body collision
avoidance", Robotics Research (ISRR 2009), Springer Tracts in Advanced
Robotics 70, 2011, pp. 3-19.  Not the thesis' method, nor ours: the
field's baseline, flown in this testbed (docs/arena.md).

For agent i and each neighbour j it hears (relative position p = p_j - p_i,
relative velocity v = v_i - v_j, combined radius R = 2 r_s + `margin`), the
velocity obstacle VO = {v : t v in B(p, R) for some t in [0, tau]} (tau =
`time_horizon`) is the cone from the origin around p truncated by the
sphere B(p / tau, R / tau).  u is the vector from v to the closest point
of VO's boundary and n the boundary's outward unit normal there; agent i
takes half of the change (reciprocity):

    ORCA_i|j = {v' : n . (v' - (v_i + u / 2)) >= 0}.

Where v lies on p's axis (a head-on pair), every point of a circle of the
boundary is closest: the rule takes the one in the horizontal plane, on the
side z x p (agent j, with -p, takes the mirror one), so that head-on pairs
pass side by side rather than above one another (`ON_AXIS`).  Already
closer than R, the cut-off sphere is that of one control period
delta, B(p / delta, R / delta) (as in the authors' RVO2 library).  A sphere obstacle
(centre c, radius R_o; a moving one at its measured centre and velocity) is
a neighbour that does not reciprocate: R = R_o + r_s + margin and agent i
takes all of u.

In the testbed the agent's velocity is not commanded: its DMC tracks the
formation, and every half-space becomes one row on the DMC's predicted
position K = `window` control periods ahead (5: 0.25 s):

    n . (y_hat_i(t + K delta) - p_i(t)) >= K delta n . (v_i + u / 2),

i.e. the mean velocity from now to t + K delta lies in ORCA_i|j, so the
DMC's move problem (its tracking cost in place of ORCA's linear program
towards the preferred velocity) chooses a velocity in the ORCA set.  One
step, not every step up to K: the x and y positions of the first steps
hardly respond to a move (the tilt comes first), so rows there are met by
z alone, and rows over longer windows hold the agent's mean velocity for
longer than ORCA's next period (measured: docs/arena.md).
v_i and v_j are finite differences of the agent's own positions and of j's
received positions over the control periods (`ReceivedMotion`: no message
carries a velocity).
"""

from __future__ import annotations

import numpy as np

from mjdmc.control.avoidance.baselines.common import (BASELINE_REQUIRED, BASELINE_SETTINGS, Param, WindowRule,
                                                      check_params, half_space_rows, obstacle_pairs)
from mjdmc.control.avoidance.rules import Knowledge, OutputRows, RuleContext, register_avoidance_rule

#: the parameters (`[avoidance.params]`) and their defaults (docs/arena.md)
PARAMS = {
    "time_horizon": Param(3.0, 0.0, open_low=True, unit="seconds"),
    "margin": Param(0.2, 0.0, unit="metres"),
    "window": Param(5, 1, integer=True, unit="an integer number of control periods"),
}


#: v within this ratio |v_perp| / |v . axis| of the cone's axis (3 degrees) takes the boundary point in the
#: horizontal plane (`_across`): on the axis the closest point is a whole circle, and near it the side is
#: decided by noise (every generator's tangent plane excludes the whole cone, so any choice is safe)
ON_AXIS = 0.05


def check_orca(config, n_agents: int) -> None:
    """One-line `ConfigError` naming `avoidance.params.<key>` for a parameter ORCA cannot use."""
    check_params(config, PARAMS)


def _unit(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(w / |w| (E, 3), |w| (E,)); a zero vector gives a zero direction."""
    length = np.linalg.norm(w, axis=1)
    return w / np.where(length > 0, length, 1.0)[:, None], length


def _across(axis: np.ndarray) -> np.ndarray:
    """(E, 3) a unit vector perpendicular to each unit `axis` (E, 3), odd in the axis (the vector of -axis is
    minus that of axis, so two agents' choices mirror each other): z x axis, or x x axis along z."""
    side = np.cross(np.array([0.0, 0.0, 1.0]), axis)
    vertical = np.linalg.norm(side, axis=1) < 1e-9
    side[vertical] = np.cross(np.array([1.0, 0.0, 0.0]), axis[vertical])
    return _unit(side)[0]


def orca_half_spaces(relative_position: np.ndarray, relative_velocity: np.ndarray, radius: np.ndarray,
                     time_horizon: float, time_step: float) -> tuple[np.ndarray, np.ndarray]:
    """(n (E, 3), u (E, 3)): for E pairs (p = p_j - p_i [m], v = v_i - v_j [m/s], combined radius R (E,)
    [m]), the outward unit normal n of the truncated velocity obstacle's boundary at the point closest
    to v, and u [m/s] from v to that point (ORCA_i|j = {v' : n . (v' - (v_i + u / 2)) >= 0})."""
    p, v, R = np.asarray(relative_position, float), np.asarray(relative_velocity, float), np.asarray(radius, float)
    distance = np.linalg.norm(p, axis=1)
    axis = p / np.where(distance > 0, distance, 1.0)[:, None]
    # the cone's boundary: the generator in the plane of p and v, n = -sin(beta) axis + cos(beta) e
    sin = np.minimum(R / np.where(distance > 0, distance, 1.0), 1.0)
    cos = np.sqrt(1.0 - sin * sin)
    along = np.sum(v * axis, axis=1)
    e, across = _unit(v - along[:, None] * axis)
    e = np.where((across > ON_AXIS * np.abs(along))[:, None], e, _across(axis))
    normal = -sin[:, None] * axis + cos[:, None] * e
    u = -np.sum(v * normal, axis=1)[:, None] * normal
    # the cut-off sphere B(p / tau, R / tau) where v projects onto it (its angular region seen from p / tau)
    w = v - p / time_horizon
    unit_w, length_w = _unit(w)
    dot = np.sum(w * p, axis=1)
    cap = (dot < 0) & (dot * dot > R * R * length_w * length_w)
    normal[cap] = unit_w[cap]
    u[cap] = ((R[cap] / time_horizon - length_w[cap])[:, None] * unit_w[cap])
    # already within R: the cut-off sphere of one time step
    inside = distance <= R
    w = v[inside] - p[inside] / time_step
    unit_w, length_w = _unit(w)
    unit_w[length_w == 0] = -axis[inside][length_w == 0]
    normal[inside] = unit_w
    u[inside] = (R[inside] / time_step - length_w)[:, None] * unit_w
    return normal, u


class Orca(WindowRule):
    """Baseline (van den Berg et al. 2011): ORCA's half-spaces as rows on the DMC's mean velocity over K steps."""

    PARAMS = PARAMS

    def __init__(self, config, context: RuleContext):
        super().__init__(config, context)
        self.tau = float(self.params["time_horizon"])

    def rows(self, knowledge: Knowledge) -> OutputRows:
        inbox = knowledge.inbox
        position, velocity = knowledge.position, self.motion.own(knowledge)
        theirs, their_velocity = self.motion.update(knowledge)
        a = inbox.receiver
        agent_parts = [a]
        normal, u = orca_half_spaces(theirs - position[a], velocity[a] - their_velocity,
                                     np.full(len(a), 2 * self.r_s + self.margin), self.tau, self.dt)
        points, normals = [velocity[a] + 0.5 * u], [normal]
        b, center, sphere_velocity, radius, _ = obstacle_pairs(knowledge, self.range)
        normal, u = orca_half_spaces(center - position[b], velocity[b] - sphere_velocity,
                                     radius + self.r_s + self.margin, self.tau, self.dt)
        agent_parts.append(b)
        points.append(velocity[b] + u)
        normals.append(normal)
        agent, normal, point = np.concatenate(agent_parts), np.concatenate(normals), np.concatenate(points)
        ahead = self.steps * self.dt  # [s]
        lower = (np.sum(normal * position[agent], axis=1)[:, None]
                 + np.sum(normal * point, axis=1)[:, None] * ahead[None, :])
        return half_space_rows(agent, normal, lower, self.steps)


#: ORCA's move problems go through qpsolvers' DAQP: on the compiled route the 4-agent swap of
#: tests/test_baselines.py brought an agent down to the ground (docs/arena.md, "The move problems' solver")
ORCA_SETTINGS = {**BASELINE_SETTINGS, "control.coupled_solver": "daqp"}

register_avoidance_rule("orca", Orca, validate=check_orca, defaults=ORCA_SETTINGS,
                        requires=BASELINE_REQUIRED)
