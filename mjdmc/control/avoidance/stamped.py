"""Each agent's own values of its last control periods, by period: the pairing of late messages.

A message that arrives late (delayed, or the last one kept while newer ones are lost) carries the
sender's value at its stamp; an agent that meets it with its own value *of the same stamp*, not its
value now, poses the same pair geometry as the sender does from the mirror message (the separating
rule's plans, `mjdmc.control.avoidance.separating`; the buffered Voronoi cells' positions,
`mjdmc.control.avoidance.baselines.bvc`).
"""

from __future__ import annotations

import numpy as np


class StampedHistory:
    """A ring of `periods` control periods (`sample_time` [s] each) holding each of `n_agents` agents' value
    of shape `shape` per period; `periods` = 0 keeps nothing (every message meets the value now)."""

    def __init__(self, n_agents: int, periods: int, sample_time: float, shape: tuple[int, ...]):
        self.periods, self.dt = periods, sample_time
        self.values = np.zeros((periods, n_agents, *shape)) if periods else None
        self.period = np.full((periods, n_agents), -1, dtype=np.int64) if periods else None

    def period_of(self, time: float) -> int:
        """The control period of `time` [s] (time / sample time, rounded)."""
        return int(np.rint(time / self.dt))

    def record(self, period: int, agents: np.ndarray, values: np.ndarray) -> None:
        """Keep the `agents`' values (A, *shape) as those of `period`."""
        if self.periods:
            slot = period % self.periods
            self.values[slot, agents] = values
            self.period[slot, agents] = period

    def held(self, agent: np.ndarray, stamps: np.ndarray, now: float, period: int
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For E messages to the team agents `agent` (E,) with time stamps `stamps` (E,) [s], read at `now` [s]
        (control period `period`): (late (L,) the messages 1 to `periods` - 1 periods old whose stamp the
        agent still holds, their ring slots (L,), their ages (L,) [periods])."""
        if not self.periods:
            none = np.zeros(0, dtype=np.int64)
            return none, none, none
        age = np.maximum(np.rint((now - stamps) / self.dt).astype(np.int64), 0)
        late = np.flatnonzero((age > 0) & (age < self.periods))
        sent = period - age[late]
        slot = sent % self.periods
        kept = self.period[slot, agent[late]] == sent
        return late[kept], slot[kept], age[late][kept]
