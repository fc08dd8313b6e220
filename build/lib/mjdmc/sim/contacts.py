"""Physics-level collision detection on MuJoCo's own contact list.

After every physics step, the monitor classifies `data.contact` by the geom
owners recorded in the scene: quad-quad (two different agents) and
quad-obstacle.  It counts the physics steps that had at least one contact of
each kind and remembers which pairs touched.
"""

from __future__ import annotations

from dataclasses import dataclass, field


from mjdmc.plant.scene import Scene


@dataclass
class ContactCounts:
    """Counts of physics steps with contacts, and the pairs involved (1-based)."""

    quad_steps: int = 0
    obstacle_steps: int = 0
    quad_pairs: set[tuple[int, int]] = field(default_factory=set)
    obstacle_pairs: set[tuple[int, int]] = field(default_factory=set)


class ContactMonitor:
    """Call `update()` after each `mj_step`."""

    def __init__(self, scene: Scene):
        self._data = scene.data
        self._agent = scene.geom_agent
        self._obstacle = scene.geom_obstacle
        self.counts = ContactCounts()

    def update(self) -> None:
        ncon = self._data.ncon
        if ncon == 0:
            return
        geoms = self._data.contact.geom[:ncon]
        a, b = self._agent[geoms[:, 0]], self._agent[geoms[:, 1]]
        quad_quad = (a >= 0) & (b >= 0) & (a != b)
        oa, ob = self._obstacle[geoms[:, 0]], self._obstacle[geoms[:, 1]]
        quad_obstacle = ((a >= 0) & (ob >= 0)) | ((b >= 0) & (oa >= 0))
        if quad_quad.any():
            self.counts.quad_steps += 1
            for i, j in zip(a[quad_quad], b[quad_quad]):
                self.counts.quad_pairs.add((int(min(i, j)) + 1, int(max(i, j)) + 1))
        if quad_obstacle.any():
            self.counts.obstacle_steps += 1
            for i, j, oi, oj in zip(a[quad_obstacle], b[quad_obstacle], oa[quad_obstacle], ob[quad_obstacle]):
                agent, obstacle = (i, oj) if i >= 0 else (j, oi)
                self.counts.obstacle_pairs.add((int(agent) + 1, int(obstacle) + 1))
