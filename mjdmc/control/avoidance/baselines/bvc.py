"""Buffered Voronoi cells as a baseline (`[avoidance] method = "bvc"`).

After Zhou, Wang, Bandyopadhyay and Schwager, "Fast, on-line collision
avoidance for dynamic vehicles using buffered Voronoi cells", IEEE Robotics
and Automation Letters 2(2), 2017, pp. 1047-1054.  Not the thesis' method,
nor ours: the field's baseline, flown in this testbed (docs/arena.md).

Agent i's buffered Voronoi cell, from its position p_i and the positions
p_j of the neighbours it hears, is the intersection of the half-spaces

    n_ij . y <= n_ij . (p_i + p_j) / 2 - r_s,   n_ij = (p_j - p_i) / |p_j - p_i|

(the Voronoi cell shrunk by the safety radius r_s, plus `margin`: 0.1 m by
default, ours, the separating rule's reserve, the room for the DMC landing
off its prediction in physics; the paper's cell is margin 0); its DMC
keeps its predicted positions y_hat_i(t + k delta) in the cell over the
horizon (the paper's MPC reading: every step of the horizon in the cell of
now), at every step (`steps` = 0) or the first K, sampled at growing
spacing (`step_growth`).  If j keeps to its own cell, the two stay at least
2 r_s apart.  A sphere obstacle (centre c, radius R; a moving one at its
measured centre) takes no share: the cell's face is the tangent plane of
the sphere nearest the agent, shifted by r_s + margin,
n . y <= n . c - R - r_s - margin with n = (c - p_i) / |c - p_i|; for a
sphere that moves (velocity v, measured), each horizon step k's face is
the tangent plane nearest the agent of the sphere at its predicted centre
c + v k delta (ours: the paper's obstacles stand still).
Positions only: the rule needs neither velocities nor plans.

A position that arrives late (a delayed message, or the last one kept while
newer ones are lost) meets the agent's own position sent at the same stamp
(`sync_periods`, 20 control periods kept; ours), not its position now: the
paper's cell is the bisector of two positions of one time, and two agents
that hold each other's messages of one stamp then share one face.
"""

from __future__ import annotations

import numpy as np

from mjdmc.control.avoidance.baselines.common import (BASELINE_REQUIRED, BASELINE_SETTINGS, Param, check_params,
                                                      half_space_rows, obstacle_pairs, read_params)
from mjdmc.control.avoidance.rules import Knowledge, OutputRows, RuleContext, register_avoidance_rule, sampled_steps
from mjdmc.control.avoidance.stamped import StampedHistory

#: the parameters (`[avoidance.params]`) and their defaults (docs/arena.md)
PARAMS = {
    "margin": Param(0.1, 0.0, unit="metres"),
    "steps": Param(0, 0, integer=True, unit="an integer (0: the whole horizon)"),
    "step_growth": Param(0.2, 0.0, unit="a number"),
    "sync_periods": Param(20, 0, integer=True, unit="an integer (0: the position now)"),
}


def check_bvc(config, n_agents: int) -> None:
    """One-line `ConfigError` naming `avoidance.params.<key>` for a parameter the cells cannot use."""
    check_params(config, PARAMS)


def cell_faces(position: np.ndarray, other: np.ndarray, buffer: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n (E, 3), lower (E,)): the faces of E agents' buffered cells against E others (positions (E, 3) [m]),
    as n . y >= lower with n = (p_i - p_j) / |p_i - p_j| pointing into i's cell and lower = n . (p_i + p_j) / 2
    + buffer [m]."""
    gap = position - other
    normal = gap / np.maximum(np.linalg.norm(gap, axis=1), 1e-12)[:, None]  # (coinciding agents: no face)
    return normal, np.sum(normal * (position + other), axis=1) / 2 + buffer


class Bvc:
    """Baseline (Zhou et al. 2017): the buffered Voronoi cell of the positions now, as rows on the DMC's prediction."""

    wants_predictions = False

    def __init__(self, config, context: RuleContext):
        p = read_params(config, PARAMS)
        self.r_s, self.range, self.margin = config.safety_radius, config.sensing_range, float(p["margin"])
        window = int(p["steps"]) or context.horizon
        self.steps = sampled_steps(min(window, context.horizon), float(p["step_growth"]))
        self.own = StampedHistory(context.n_agents, int(p["sync_periods"]), context.sample_time, (3,))
        self.ahead = self.steps * context.sample_time  # [s] how far ahead each constrained step lies

    def _own_at_stamps(self, knowledge: Knowledge) -> np.ndarray:
        """(E, 3) [m] each message's receiver's own position at the message's stamp where it still holds it,
        else its position now; records this step's positions first."""
        period = self.own.period_of(knowledge.time)
        self.own.record(period, knowledge.agents, knowledge.position)
        inbox = knowledge.inbox
        mine = knowledge.position[inbox.receiver]
        if not self.own.periods:
            return mine
        late, slot, _ = self.own.held(knowledge.agents[inbox.receiver], inbox.stamp, knowledge.time, period)
        mine[late] = self.own.values[slot, knowledge.agents[inbox.receiver[late]]]  # (mine: a copy already)
        return mine

    def rows(self, knowledge: Knowledge) -> OutputRows:
        inbox, position = knowledge.inbox, knowledge.position
        a = inbox.receiver
        normal, lower = cell_faces(self._own_at_stamps(knowledge), inbox.position, self.r_s + self.margin)
        cells = half_space_rows(a, normal, np.repeat(lower[:, None], len(self.steps), axis=1), self.steps)
        b, center, velocity, radius, _ = obstacle_pairs(knowledge, self.range)
        # each step k's face: the tangent plane nearest the agent of the sphere at its predicted centre
        # c + v t_k (a static sphere: v = 0, one face over the horizon)
        K = len(self.steps)
        predicted = center[:, None, :] + velocity[:, None, :] * self.ahead[None, :, None]  # (F, K, 3)
        gap = position[b][:, None, :] - predicted
        facing = gap / np.maximum(np.linalg.norm(gap, axis=2), 1e-12)[:, :, None]
        bound = np.sum(facing * predicted, axis=2) + (radius + self.r_s + self.margin)[:, None]  # (F, K)
        step = np.tile(self.steps, len(b))
        spheres = OutputRows(np.repeat(b, K), facing.reshape(-1, 3), step, step, bound.reshape(-1),
                             np.full(len(b) * K, np.inf))
        return OutputRows.concatenate([cells, spheres])


register_avoidance_rule("bvc", Bvc, validate=check_bvc, defaults=BASELINE_SETTINGS,
                        requires=BASELINE_REQUIRED)
