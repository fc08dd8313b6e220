"""Safety barrier certificates (control barrier functions) as a baseline (`[avoidance] method = "cbf"`).

After Wang, Ames and Egerstedt, "Safety barrier certificates for
collisions-free multirobot systems", IEEE Transactions on Robotics 33(3),
2017, pp. 661-674.  Not the thesis' method, nor ours: the field's baseline,
flown in this testbed (docs/arena.md).

Each agent is read as the double integrator of its position, p_ddot = a,
with |a| <= alpha (`max_acceleration`) per axis.  For agent i and each
neighbour j it hears (dp = p_i - p_j, dv = v_i - v_j, d = |dp|, D = 2 r_s +
`margin`) the barrier

    h = sqrt(2 (alpha_i + alpha_j) (d - D)) + dp . dv / d

is >= 0 where the pair can still stop before coming closer than D, braking
with both agents' accelerations.  The certificate h_dot >= -gamma h^3
(`gamma`) is linear in the relative acceleration da = a_i - a_j:

    -dp . da <= b = gamma h^3 d - (dp . dv)^2 / d^2 + |dv|^2
                    + (alpha_i + alpha_j) (dp . dv) / sqrt(2 (alpha_i + alpha_j) (d - D)),

and agent i takes its share alpha_i / (alpha_i + alpha_j) = 1/2 of it (the
paper's decentralised certificates): -dp . a_i <= b / 2.  A sphere obstacle
(centre c, radius R; a moving one at its measured centre and velocity) is a
neighbour that does not brake: dp = p_i - c, dv = v_i - v_c, D = R + r_s +
margin, alpha_i alone in h and b, and agent i takes all of b.  Where d <= D
(the pair already inside) d - D is read as 1 mm, which asks for the
strongest separating acceleration the rows can get.

In the testbed the accelerations are not commanded: the DMC's moves shape
its predicted positions, and the constant acceleration a from now to K =
`window` control periods ahead (10: 0.5 s), y_hat(t + K delta) = p + v K
delta + a (K delta)^2 / 2, turns each certificate into one row on the
predicted position there:

    n . y_hat_i(t + K delta) >= n . (p_i + v_i K delta) - (share b / d) (K delta)^2 / 2,   n = dp / d.

The paper's filter, min |a - a_nominal|^2 under the certificates, is the
DMC's own move problem under these rows: its tracking cost (the nominal
controller's objective) in place of the distance to a nominal acceleration.
The problem goes the package's default route for coupled problems, the
compiled barrier kernel (its QPs by Goldfarb and Idnani's method), or through
qpsolvers' DAQP with `control.coupled_solver = "daqp"` (docs/arena.md, "The
move problems' solver", says why the default).  v_i and v_j are finite
differences of the agent's own positions and of j's received positions over
the control periods (`ReceivedMotion`: no message carries a velocity).
"""

from __future__ import annotations

import numpy as np

from mjdmc.control.avoidance.baselines.common import (BASELINE_REQUIRED, BASELINE_SETTINGS, Param, WindowRule,
                                                      check_params, half_space_rows, obstacle_pairs)
from mjdmc.control.avoidance.rules import Knowledge, OutputRows, RuleContext, register_avoidance_rule

#: the parameters (`[avoidance.params]`) and their defaults (docs/arena.md)
PARAMS = {
    "max_acceleration": Param(2.0, 0.0, open_low=True, unit="m/s^2"),
    "gamma": Param(1.0, 0.0, open_low=True, unit="a number [s/m^2]"),
    "margin": Param(0.2, 0.0, unit="metres"),
    "window": Param(10, 1, integer=True, unit="an integer number of control periods"),
}

#: [m] d - D where a pair is already closer than D
INSIDE = 1e-3


def check_cbf(config, n_agents: int) -> None:
    """One-line `ConfigError` naming `avoidance.params.<key>` for a parameter the certificates cannot use."""
    check_params(config, PARAMS)


def barrier_certificates(relative_position: np.ndarray, relative_velocity: np.ndarray, distance: np.ndarray,
                         braking: np.ndarray, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """(h (E,) [m/s], b (E,) [m^2/s^2]): for E pairs (dp = p_i - p_j [m], dv = v_i - v_j [m/s], safety
    distance D (E,) [m], the pair's braking alpha_i + alpha_j (E,) [m/s^2]) the barrier h and the bound
    of the certificate -dp . (a_i - a_j) <= b (h_dot >= -gamma h^3)."""
    dp, dv = np.asarray(relative_position, float), np.asarray(relative_velocity, float)
    d = np.maximum(np.linalg.norm(dp, axis=1), 1e-12)
    approach = np.sum(dp * dv, axis=1)  # dp . dv
    root = np.sqrt(2 * braking * np.maximum(d - distance, INSIDE))
    h = root + approach / d
    b = gamma * h ** 3 * d - approach ** 2 / d ** 2 + np.sum(dv * dv, axis=1) + braking * approach / root
    return h, b


class Cbf(WindowRule):
    """Baseline (Wang, Ames, Egerstedt 2017): barrier certificates as rows on the DMC's prediction K steps ahead."""

    PARAMS = PARAMS

    def __init__(self, config, context: RuleContext):
        super().__init__(config, context)
        self.alpha, self.gamma = float(self.params["max_acceleration"]), float(self.params["gamma"])

    def rows(self, knowledge: Knowledge) -> OutputRows:
        position, velocity = knowledge.position, self.motion.own(knowledge)
        theirs, their_velocity = self.motion.update(knowledge)
        a = knowledge.inbox.receiver
        b, center, sphere_velocity, radius, _ = obstacle_pairs(knowledge, self.range)
        agent = np.concatenate([a, b])
        dp = np.concatenate([position[a] - theirs, position[b] - center])
        dv = np.concatenate([velocity[a] - their_velocity, velocity[b] - sphere_velocity])
        distance = np.concatenate([np.full(len(a), 2 * self.r_s + self.margin), radius + self.r_s + self.margin])
        braking = np.concatenate([np.full(len(a), 2 * self.alpha), np.full(len(b), self.alpha)])
        share = np.concatenate([np.full(len(a), 0.5), np.ones(len(b))])
        _, bound = barrier_certificates(dp, dv, distance, braking, self.gamma)
        d = np.maximum(np.linalg.norm(dp, axis=1), 1e-12)
        normal = dp / d[:, None]
        ahead = self.steps * self.dt  # [s]
        lower = (np.sum(normal * position[agent], axis=1)[:, None]
                 + np.sum(normal * velocity[agent], axis=1)[:, None] * ahead[None, :]
                 - (share * bound / d)[:, None] * (0.5 * ahead * ahead)[None, :])
        return half_space_rows(agent, normal, lower, self.steps)


register_avoidance_rule("cbf", Cbf, validate=check_cbf, defaults=BASELINE_SETTINGS,
                        requires=BASELINE_REQUIRED)
