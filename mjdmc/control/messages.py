"""What agents tell each other: the messages a controller sends (`Broadcasts`) and receives (`Inbox`).

Every control step each agent broadcasts a message (`Broadcasts`, one row per agent): its position
[m], yaw [rad], time stamp [s] and, when the controller needs them, its information state (the
"information_state" reading of (4.3)) and its predicted x, y, z trajectory over the horizon.  What an
agent receives is an `Inbox`: the messages of its in-neighbours (`mjdmc.control.multiagent.network`),
of the agents within a sensing range, or what a channel let through (`mjdmc.control.multiagent.channel`).
Avoidance rules read an `Inbox` only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Broadcasts:
    """What the N agents send at one step: position (N, 3), yaw (N,), time stamp [s];
    information (N, k) and prediction (N, 3, n_p) when sent."""

    position: np.ndarray
    yaw: np.ndarray
    stamp: float
    information: np.ndarray | None = None
    prediction: np.ndarray | None = None


@dataclass(frozen=True)
class Inbox:
    """The E messages received by A agents, as arrays, in increasing (receiver, sender) order.

    receiver (E,): which of the A receiving agents (0..A-1) got the message; sender (E,): the
    sending agent's team index; position (E, 3), yaw (E,), stamp (E,); information (E, k) or None;
    prediction: the plans, (E, 3, n_p), or with `plan_of` (E,) (P, 3, n_p) and message e's plan
    prediction[plan_of[e]] (the broadcast plans, not copied per message), or None.  `plan_index(index)`
    gives the rows of `prediction` that hold the messages' plans either way."""

    receiver: np.ndarray
    sender: np.ndarray
    position: np.ndarray
    yaw: np.ndarray
    stamp: np.ndarray
    information: np.ndarray | None = None
    prediction: np.ndarray | None = None
    plan_of: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.sender)

    def plan_index(self, index: np.ndarray) -> np.ndarray:
        """The rows of `prediction` that hold the plans of the messages `index`."""
        return index if self.plan_of is None else self.plan_of[index]

    def within(self, receiver_position: np.ndarray, sensing_range: float) -> "Inbox":
        """The messages whose sent position is within `sensing_range` [m] of their receiver's position
        `receiver_position` (A, 3) (an elementwise sum of squares, as `Network.deliver_within`)."""
        gap = self.position - receiver_position[self.receiver]
        keep = gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1] + gap[:, 2] * gap[:, 2] <= sensing_range * sensing_range
        return Inbox(receiver=self.receiver[keep], sender=self.sender[keep], position=self.position[keep],
                     yaw=self.yaw[keep], stamp=self.stamp[keep],
                     information=None if self.information is None else self.information[keep],
                     prediction=self.prediction if self.plan_of is not None or self.prediction is None
                     else self.prediction[keep], plan_of=None if self.plan_of is None else self.plan_of[keep])
