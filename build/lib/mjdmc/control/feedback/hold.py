"""Position hold by state feedback alone: the plant's own test controller.

u = clip(-K s + K[0] target) per axis, clipped to the control limits.  It
flies the plant tests in `tests/` (the DMC's step responses are checked against it).
"""

from __future__ import annotations

import numpy as np

from mjdmc.control.feedback.limits import ControlLimits
from mjdmc.control.feedback.state_feedback import StateFeedback
from mjdmc.errors import ConfigError
from mjdmc.plant.state import AgentStates


class PositionHold:
    """Holds each agent at a target (x, y, z, psi) [m, m, m, rad]."""

    def __init__(self, feedback: StateFeedback, targets: np.ndarray, limits: ControlLimits = ControlLimits()):
        targets = np.asarray(targets, dtype=float)
        if targets.ndim != 2 or targets.shape[1] != 4:
            raise ConfigError(f"targets: expected shape (N, 4), got {targets.shape}")
        self.feedback = feedback
        self.limits = limits
        self.targets = targets

    def compute(self, time: float, states: AgentStates) -> np.ndarray:
        v = self.feedback.hold_input(self.targets)
        return self.limits.clip(self.feedback.command(states, v))
