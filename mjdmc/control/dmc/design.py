"""What every DMC agent of a team shares: the feedback law, the four axes' DMC models, and the tilt model.

The tilt model (`TiltModel`, for `control.tilt_limit`): the x and y axes'
closed loops (4.1) with state s = (p, p_dot, tilt, tilt_dot) and DMC input
v = u_mpc predict their world-aligned tilt theta_w (x) and phi_w (y)
(`mjdmc.plant.tilt`) over the horizon as

    tilt_hat(k) = F(k) s + h(k) u_mpc + (H du)(k),   k = 1..n_p,

F(k) = e_3' Acl^k, h the tilt's step response to v and H its dynamic matrix
(4.2) (`mjdmc.control.feedback.step_response.state_response`): the same
model whose position step response is the DMC's G.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.control.dmc.config import DmcConfig
from mjdmc.control.dmc.dynamic_matrix import AxisDmcModel, dynamic_matrix, move_suppressed_hessian
from mjdmc.control.feedback.state_feedback import StateFeedback
from mjdmc.control.feedback.step_response import state_response, step_response
from mjdmc.plant.linear_model import AXES

TILT_AXES = ("x", "y")
TILT_COMPONENT = 2  # the tilt's index in the x and y axis states (p, p_dot, tilt, tilt_dot)


@dataclass(frozen=True)
class TiltModel:
    """The predicted world-aligned tilt of the x and y axes: free (2, n_p, 4) the maps F(k) from the
    axis state, step (2, n_p) the step responses h(k) to v [rad per unit of v], G (2, n_p, n_u) their
    dynamic matrices."""

    free: np.ndarray
    step: np.ndarray
    G: np.ndarray

    def at(self, steps: np.ndarray) -> "TiltModel":
        """The model at the 1-based horizon steps `steps` only (rows of F, h and G)."""
        return TiltModel(self.free[:, steps - 1], self.step[:, steps - 1], self.G[:, steps - 1])

    def free_response(self, states: tuple[np.ndarray, np.ndarray], u_mpc: np.ndarray) -> np.ndarray:
        """(A, 2, steps) predicted tilt [rad] without new moves, from the x and y axis states (A, 4) each
        and the DMC inputs u_mpc (A, 2) of x and y.  (A sum over the four state components, not a BLAS
        product, so that an agent's prediction does not depend on how many are computed with it.)"""
        out = np.empty((len(u_mpc), 2, self.step.shape[1]))
        for a, s in enumerate(states):
            total = u_mpc[:, a, None] * self.step[a]
            for c in range(s.shape[1]):
                total = total + s[:, c, None] * self.free[a, :, c]
            out[:, a] = total
        return out


@dataclass(frozen=True)
class DmcDesign:
    """The fixed parts of every agent's DMC, per axis in the order x, y, z, psi.

    Attributes:
        config: the DMC parameters.
        feedback: u_f = -K s (4.1) with the Ackermann gains of Table 6.1's poles.
        axes: the four `AxisDmcModel`s (step response, G, Hessian).
        step: (4, n_p) step responses to the reference input v; G: (4, n_p, n_u).
        scale: (4,) the input move per unit of the decision variable, du = scale w: 1 for
            `step_response = "input"`, K[0] for "normalised" (w a position-reference move [m]).
        G_decision: (4, n_p, n_u) the dynamic matrix of w, scale G (Fig. 6.1's normalised
            step response for "normalised").
        to_moves: (n_u, n_u) the moves w = to_moves v of the problems' variables v: the identity,
            or for `rate_bounds = "cumulative"` the differences w(q) = v(q) - v(q - 1) of the
            cumulative changes v(q) = w(1) + .. + w(q), on which the rate box and the barrier act.
        G_problem: (4, n_p, n_u) the dynamic matrix of v, G_decision to_moves.
        hessian: (4, n_u, n_u) the Hessian of the tracking cost in v: to_moves' (G_w' G_w + R)
            to_moves, R by `move_suppression_form` computed on G_w (on the moves w).
        approach: (n_p,) 1 - alpha^k, k = 1..n_p: the setpoint trajectory (4.4).
        limits: (4,) whole-command bounds per axis (Table 6.1).
        tilt: the tilt model of the x and y axes (for `DmcConfig.tilt_limit`).
    """

    config: DmcConfig
    feedback: StateFeedback
    axes: tuple[AxisDmcModel, ...]
    step: np.ndarray
    G: np.ndarray
    scale: np.ndarray
    G_decision: np.ndarray
    to_moves: np.ndarray
    G_problem: np.ndarray
    hessian: np.ndarray
    approach: np.ndarray
    limits: np.ndarray
    tilt: TiltModel

    @classmethod
    def build(cls, config: DmcConfig, feedback: StateFeedback) -> "DmcDesign":
        design = feedback.design
        n_p, n_u, dt = config.prediction_horizon, config.control_horizon, config.sample_time
        axes = tuple(
            AxisDmcModel.build(step_response(design.models[a], design.gains[a], dt, n_p), n_u,
                               config.move_suppression[a])
            for a in AXES)
        G = np.array([m.G for m in axes])
        scale = feedback.output_gain.copy() if config.step_response == "normalised" else np.ones(len(AXES))
        G_w = scale[:, None, None] * G
        tilt = [state_response(design.models[a], design.gains[a], dt, n_p, TILT_COMPONENT) for a in TILT_AXES]
        tilt_scale = scale[[AXES.index(a) for a in TILT_AXES]]
        tilt_model = TiltModel(free=np.array([f for f, _ in tilt]), step=np.array([h for _, h in tilt]),
                               G=tilt_scale[:, None, None] * np.array([dynamic_matrix(h, n_u) for _, h in tilt]))
        hessian = np.array([move_suppressed_hessian(G_w[k], config.move_suppression[a], config.move_suppression_form)
                            for k, a in enumerate(AXES)])
        to_moves, G_problem = np.eye(n_u), G_w
        if config.rate_bounds == "cumulative":
            to_moves = to_moves - np.eye(n_u, k=-1)
            G_problem = G_w @ to_moves
            hessian = to_moves.T @ hessian @ to_moves
        return cls(config=config, feedback=feedback, axes=axes, step=np.array([m.step for m in axes]), G=G,
                   scale=scale, G_decision=G_w, to_moves=to_moves, G_problem=G_problem, hessian=hessian,
                   approach=1.0 - config.setpoint_filter ** np.arange(1, config.prediction_horizon + 1),
                   limits=config.limits.per_axis, tilt=tilt_model)

    @property
    def n_p(self) -> int:
        return self.G.shape[1]

    @property
    def n_u(self) -> int:
        return self.G.shape[2]
