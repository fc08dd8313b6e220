"""Stabilising state feedback (4.1) with an additive reference input per axis.

Per axis a, with axis state s_a (first entry: the controlled output) and an
input v_a that the DMC drives (zero for plain stabilisation):

    u_a = -K_a s_a + v_a                                     (4.1) + DMC

K_a comes from Ackermann's formula for the thesis' poles (Table 6.1), on the
model the MuJoCo plant follows (`linear_model`, convention "mujoco").  The
x and y states use the world-aligned tilt of `mjdmc.plant.tilt`.

Holding an output at a target p needs v_a = K_a[0] p (the steady state of
the closed loop is s_a = [p, 0, ...]); `hold_input` computes that.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mjdmc.control.feedback.ackermann import ackermann
from mjdmc.errors import ConfigError
from mjdmc.plant.linear_model import AXES, AxisModel, axis_models
from mjdmc.plant.state import AgentStates
from mjdmc.plant.tilt import world_tilt

#: Table 6.1: closed-loop poles [-1 -1 -1 -1] for x, y and [-1 -1] for z, psi.
THESIS_POLES: dict[str, tuple[float, ...]] = {
    "x": (-1.0, -1.0, -1.0, -1.0),
    "y": (-1.0, -1.0, -1.0, -1.0),
    "z": (-1.0, -1.0),
    "psi": (-1.0, -1.0),
}


@dataclass(frozen=True)
class FeedbackDesign:
    """Axis models and their Ackermann gains."""

    models: dict[str, AxisModel]
    gains: dict[str, np.ndarray]
    poles: dict[str, tuple[float, ...]] = field(default_factory=lambda: dict(THESIS_POLES))


def design_feedback(mass: float, gravity: float = 9.81, poles: dict[str, tuple[float, ...]] | None = None,
                    convention: str = "mujoco") -> FeedbackDesign:
    """Gains K_a for every axis by Ackermann's formula."""
    poles = dict(THESIS_POLES if poles is None else poles)
    missing = set(AXES) - set(poles)
    if missing:
        raise ConfigError(f"poles: missing axes {sorted(missing)}")
    models = axis_models(mass, gravity, convention)
    gains = {a: ackermann(models[a].A, models[a].B, poles[a]) for a in AXES}
    return FeedbackDesign(models=models, gains=gains, poles=poles)


def axis_states(states: AgentStates) -> dict[str, np.ndarray]:
    """Per axis, the (N, n) state the linear model of that axis uses."""
    theta_w, phi_w, theta_w_dot, phi_w_dot = world_tilt(states.euler, states.euler_rates)
    p, v = states.position, states.velocity
    return {
        "x": np.column_stack([p[:, 0], v[:, 0], theta_w, theta_w_dot]),
        "y": np.column_stack([p[:, 1], v[:, 1], phi_w, phi_w_dot]),
        "z": np.column_stack([p[:, 2], v[:, 2]]),
        "psi": np.column_stack([states.euler[:, 2], states.euler_rates[:, 2]]),
    }


class StateFeedback:
    """Evaluates u = -K s + v for all agents and axes at once."""

    def __init__(self, design: FeedbackDesign):
        self.design = design
        self._gains = [design.gains[a] for a in AXES]
        self.output_gain = np.array([design.gains[a][0] for a in AXES])

    def feedback(self, states: AgentStates) -> np.ndarray:
        """(N, 4) feedback part u_f = -K s in axis order (x, y, z, psi), s of `axis_states`.  (Agent by
        agent, each sum from 0 in the states' order, as `np.sum` adds so few terms: an agent's u_f does not
        depend on how many agents are computed with it.)"""
        theta_w, phi_w, theta_w_dot, phi_w_dot = world_tilt(states.euler, states.euler_rates)
        p, v, yaw, yaw_rate = states.position, states.velocity, states.euler[:, 2], states.euler_rates[:, 2]
        kx, ky, kz, kpsi = self._gains
        u = np.empty((len(p), 4))
        u[:, 0] = -(0.0 + p[:, 0] * kx[0] + v[:, 0] * kx[1] + theta_w * kx[2] + theta_w_dot * kx[3])
        u[:, 1] = -(0.0 + p[:, 1] * ky[0] + v[:, 1] * ky[1] + phi_w * ky[2] + phi_w_dot * ky[3])
        u[:, 2] = -(0.0 + p[:, 2] * kz[0] + v[:, 2] * kz[1])
        u[:, 3] = -(0.0 + yaw * kpsi[0] + yaw_rate * kpsi[1])
        return u

    def command(self, states: AgentStates, reference_input: np.ndarray | None = None) -> np.ndarray:
        """(N, 4) axis inputs u = u_f + v."""
        u = self.feedback(states)
        return u if reference_input is None else u + reference_input

    def hold_input(self, targets: np.ndarray) -> np.ndarray:
        """(N, 4) reference input v that holds outputs at (N, 4) targets (x, y, z, psi)."""
        return np.asarray(targets, dtype=float) * self.output_gain
