"""What agents tell each other: the only window a controller has on the team.

A controller receives its own state and the `Message`s of its in-neighbours
(a_ij = 1: agent i receives from agent j).  It never holds the team's state
arrays, so it cannot read another agent's state by accident.  Range-based
broadcast and communication faults belong here too (later issues).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.plant.state import AgentStates


@dataclass(frozen=True)
class Message:
    """Broadcast by agent `sender` (0-based): its position [m], yaw [rad] and, when the
    information-state reading of (4.3) is flown, its information state (x, y, psi)."""

    sender: int
    position: np.ndarray
    yaw: float
    information: np.ndarray | None = None


class Network:
    """Delivers messages along the edges of an adjacency matrix."""

    def __init__(self, adjacency: np.ndarray):
        self.adjacency = np.asarray(adjacency)
        self.in_neighbours = [np.flatnonzero(row).tolist() for row in self.adjacency]

    def deliver(self, states: AgentStates, information: list | None = None) -> list[list[Message]]:
        """Per agent, the messages of its in-neighbours, in increasing sender order."""
        pos, yaw = states.position, states.euler[:, 2]
        info = information if information is not None else [None] * states.n_agents
        sent = [Message(j, pos[j].copy(), float(yaw[j]), info[j]) for j in range(states.n_agents)]
        return [[sent[j] for j in senders] for senders in self.in_neighbours]
