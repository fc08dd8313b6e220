"""How the messages agents send (`mjdmc.control.messages`) reach their receivers: the only window a
controller has on the team.

The `Network` delivers to each agent the messages of its in-neighbours (a_ij = 1: agent i receives
from agent j) as an `Inbox`; the DMC team sends its previous plan shifted to this step as its
prediction (`mjdmc.control.multiagent.team`).  A controller never holds the team's state arrays, so
it cannot read another agent's state by accident.

Range-based delivery (`Network.deliver_within`, for avoidance with
`avoidance.neighbours = "range"`): every agent whose broadcast position lies
within a sensing range of the receiver's, whatever the graph.  The
distance test is an elementwise sum of squares per (receiver, sender) pair,
so a receiver's inbox is the same whether it is computed alone or with the
team.  With a `[communication]` channel the range-sensed messages go through
a channel of their own over every pair (`DmcTeam.range_channel`, the same
delay, loss and range), and `Inbox.within` keeps those whose last received
position is within the sensing range.
"""

from __future__ import annotations

import numpy as np

from mjdmc.control.messages import Broadcasts, Inbox


class Network:
    """Delivers broadcasts along the edges of an adjacency matrix."""

    def __init__(self, adjacency: np.ndarray):
        self.adjacency = np.asarray(adjacency)
        self.in_neighbours = [np.flatnonzero(row).tolist() for row in self.adjacency]
        self.degree = np.array([len(j) for j in self.in_neighbours])
        receiver, sender = np.nonzero(self.adjacency)  # row-major: by receiver, then sender
        self._receiver, self._sender = receiver, sender
        self._first = np.concatenate([[0], np.cumsum(self.degree)])

    def edges(self, receivers: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(index into `receivers` (E,), sender (E,)) of the edges into the agents `receivers`."""
        if len(receivers) == len(self.degree) and np.array_equal(receivers, np.arange(len(self.degree))):
            return self._receiver, self._sender
        parts = [np.arange(self._first[i], self._first[i + 1]) for i in receivers]
        edge = np.concatenate(parts) if parts else np.zeros(0, dtype=int)
        local = np.repeat(np.arange(len(receivers)), self.degree[receivers])
        return local, self._sender[edge]

    def deliver(self, receivers: np.ndarray, sent: Broadcasts) -> Inbox:
        """The inbox of the agents `receivers` (team indices): their in-neighbours' messages."""
        local, sender = self.edges(np.asarray(receivers))
        return _inbox(local, sender, sent)

    @staticmethod
    def deliver_within(receivers: np.ndarray, sent: Broadcasts, sensing_range: float) -> Inbox:
        """The inbox of the agents `receivers` (team indices): the messages of every other agent whose
        broadcast position is within `sensing_range` [m] of the receiver's (the graph plays no part)."""
        receivers = np.asarray(receivers)
        local, sender = within_range(sent.position, receivers, sensing_range)
        return _inbox(local, sender, sent)


#: up to this many (receiver, agent) pairs `within_range` tests them all at once; beyond, a k-d tree proposes
#: the candidates (O(N log N) instead of O(A N); docs/dmc.md, "Measurements behind the implementation")
DENSE_PAIRS = 1024


def within_range(position: np.ndarray, receivers: np.ndarray, sensing_range: float) -> tuple[np.ndarray, np.ndarray]:
    """(index into `receivers` (E,), sender (E,)), by receiver then sender: every agent other than the
    receiver whose `position` (N, 3) [m] lies within `sensing_range` [m] of the receiver's, by the
    elementwise sum of squares of (sender - receiver) against the range squared, whichever way the
    candidates are found (the same pairs, tests/test_locality.py)."""
    n = len(position)
    if n * len(receivers) <= DENSE_PAIRS:
        local, sender = np.nonzero(np.ones((len(receivers), n), dtype=bool))
    else:  # candidates from a k-d tree, a little beyond the range; the test below decides
        from scipy.spatial import cKDTree  # loaded with the first team this large

        tree = cKDTree(position)
        reach = sensing_range * (1 + 1e-9) + 1e-12
        if len(receivers) == n and np.array_equal(receivers, np.arange(n)):
            pairs = tree.query_pairs(reach, output_type="ndarray")
            local, sender = np.concatenate([pairs[:, 0], pairs[:, 1]]), np.concatenate([pairs[:, 1], pairs[:, 0]])
        else:
            found = tree.query_ball_point(position[receivers], reach)
            local = np.repeat(np.arange(len(receivers)), [len(f) for f in found])
            sender = np.concatenate([np.asarray(f, dtype=int) for f in found]) if len(found) else local
    gap = position[sender] - position[receivers[local]]
    squared = gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1] + gap[:, 2] * gap[:, 2]
    keep = (squared <= sensing_range * sensing_range) & (sender != receivers[local])
    local, sender = local[keep], sender[keep]
    order = np.lexsort((sender, local))
    return local[order], sender[order]


def _inbox(local: np.ndarray, sender: np.ndarray, sent: Broadcasts) -> Inbox:
    """The messages of `sender` (E,) (team indices) to the receivers `local` (E,)."""
    return Inbox(receiver=local, sender=sender, position=sent.position[sender], yaw=sent.yaw[sender],
                 stamp=np.full(len(sender), sent.stamp),
                 information=None if sent.information is None else sent.information[sender],
                 prediction=sent.prediction, plan_of=None if sent.prediction is None else sender)
