"""What the simulation loop needs from a team of controllers."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from mjdmc.plant.state import AgentStates


class TeamController(Protocol):
    """Computes every agent's axis inputs (N, 4) in axis order (x, y, z, psi)."""

    def compute(self, time: float, states: AgentStates) -> np.ndarray: ...
