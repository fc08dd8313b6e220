"""Safety among the agents still flying: the verdict that leaves out agents whose rotor failed.

An agent with a `motor_out` fault stops flying at its fault's time: it falls, and whatever it
meets on the way down or on the ground is not a failure of the avoidance (the falls and the
landings are counted all the same: `ground_contacts`, `fallen_agents`, and the verdict of all
agents is still reported).  Among the others the verdict is the campaign's (`safe`,
`mjdmc.apps.campaign`): no pair closer than 2 r_s and no agent closer than r_s to an
obstacle's surface at any physics step, and no MuJoCo contact between two of them or with an
obstacle.  The distances are a second `DistanceMonitor` fed the same physics-rate positions,
in which every agent that has stopped flying is moved far away (FAR, each to its own place).
"""

from __future__ import annotations

import numpy as np

from mjdmc.faults import TIME_TOLERANCE
from mjdmc.plant.scene import Scene
from mjdmc.sim.contacts import ContactCounts
from mjdmc.sim.distances import DistanceMonitor

FAR = 1e9  # [m] where a stopped agent is moved for the flying agents' distances


class FlyingDistances:
    """Distances among the agents still flying; `stopped` (N,) [s] when each stops (inf: never)."""

    def __init__(self, scene: Scene, safety_distance: float, stopped: np.ndarray):
        self.monitor = DistanceMonitor(scene, safety_distance)
        self.stopped = np.asarray(stopped, dtype=float)
        self._far = FAR * np.column_stack([np.arange(1, scene.n_agents + 1), np.ones(scene.n_agents),
                                           np.ones(scene.n_agents)])

    def update_batch(self, times: np.ndarray, positions: np.ndarray) -> None:
        gone = self.stopped[None, :] <= times[:, None] + TIME_TOLERANCE  # (S, N)
        if gone.any():
            positions = np.where(gone[:, :, None], self._far[None], positions)
        self.monitor.update_batch(times, positions)


def flying_contacts(counts: ContactCounts, stopped: np.ndarray) -> tuple[int, int]:
    """(quad pairs, agent-obstacle pairs) that first touched while every agent in them still flew."""
    def flying(agent: int, time: float) -> bool:
        return time < stopped[agent - 1] - TIME_TOLERANCE

    quad = sum(1 for (i, j), t in counts.quad_first.items() if flying(i, t) and flying(j, t))
    obstacle = sum(1 for (i, _), t in counts.obstacle_first.items() if flying(i, t))
    return quad, obstacle
