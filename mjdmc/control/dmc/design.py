"""What every DMC agent of a team shares: the feedback law and the four axes' DMC models."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.control.dmc.config import DmcConfig
from mjdmc.control.dmc.dynamic_matrix import AxisDmcModel, move_suppressed_hessian
from mjdmc.control.feedback.linear_model import AXES
from mjdmc.control.feedback.state_feedback import StateFeedback
from mjdmc.control.feedback.step_response import step_response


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
        hessian: (4, n_u, n_u) the Hessian of the tracking cost in w: G_w' G_w + R, R by
            `move_suppression_form` computed on G_w.
        approach: (n_p,) 1 - alpha^k, k = 1..n_p: the setpoint trajectory (4.4).
        limits: (4,) whole-command bounds per axis (Table 6.1).
    """

    config: DmcConfig
    feedback: StateFeedback
    axes: tuple[AxisDmcModel, ...]
    step: np.ndarray
    G: np.ndarray
    scale: np.ndarray
    G_decision: np.ndarray
    hessian: np.ndarray
    approach: np.ndarray
    limits: np.ndarray

    @classmethod
    def build(cls, config: DmcConfig, feedback: StateFeedback) -> "DmcDesign":
        design = feedback.design
        axes = tuple(
            AxisDmcModel.build(step_response(design.models[a], design.gains[a], config.sample_time,
                                             config.prediction_horizon),
                               config.control_horizon, config.move_suppression[a])
            for a in AXES)
        G = np.array([m.G for m in axes])
        scale = feedback.output_gain.copy() if config.step_response == "normalised" else np.ones(len(AXES))
        G_w = scale[:, None, None] * G
        return cls(config=config, feedback=feedback, axes=axes, step=np.array([m.step for m in axes]), G=G,
                   scale=scale, G_decision=G_w,
                   hessian=np.array([move_suppressed_hessian(G_w[k], config.move_suppression[a],
                                                             config.move_suppression_form)
                                     for k, a in enumerate(AXES)]),
                   approach=1.0 - config.setpoint_filter ** np.arange(1, config.prediction_horizon + 1),
                   limits=config.limits.per_axis)

    @property
    def n_p(self) -> int:
        return self.G.shape[1]

    @property
    def n_u(self) -> int:
        return self.G.shape[2]
