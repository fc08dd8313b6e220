"""Physics-level collision detection on MuJoCo's own contact list.

After every physics step, the monitor classifies `data.contact` by the geom
owners recorded in the scene: quad-quad (two different agents), quad-obstacle
and quad-ground.  It counts the physics steps that had at least one contact of
each kind and remembers which pairs touched, and when first.  A quad standing
on the ground before it has flown is not a ground contact: one counts only
once the quad's centre of mass has been above AIRBORNE_HEIGHT (a landing, or a
fall).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mjdmc.plant.scene import Scene
from mjdmc.lazy import lazy_module

mujoco = lazy_module("mujoco")

AIRBORNE_HEIGHT = 0.5  # [m] centre-of-mass height (0: standing on the ground) from which a quad has flown


@dataclass
class ContactCounts:
    """Counts of physics steps with contacts, the pairs involved (1-based) and when they first
    touched [s]; `ground_steps` counts the steps in which a quad that had flown touched the
    ground, `ground_agents` those quads (1-based) and `ground_first` when each first did."""

    quad_steps: int = 0
    obstacle_steps: int = 0
    quad_pairs: set[tuple[int, int]] = field(default_factory=set)
    obstacle_pairs: set[tuple[int, int]] = field(default_factory=set)
    quad_first: dict[tuple[int, int], float] = field(default_factory=dict)
    obstacle_first: dict[tuple[int, int], float] = field(default_factory=dict)
    ground_steps: int = 0
    ground_agents: set[int] = field(default_factory=set)
    ground_first: dict[int, float] = field(default_factory=dict)


class ContactMonitor:
    """Call `update()` after each `mj_step`."""

    def __init__(self, scene: Scene):
        self._data = scene.data
        self._agent = scene.geom_agent
        self._obstacle = scene.geom_obstacle
        self._ground = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_GEOM, "ground")
        self._z = scene.qpos_adr + 2
        self._flown = np.zeros(scene.n_agents, dtype=bool)
        self._all_flown = False  # every quad has flown: `_flown` stays as it is
        self.counts = ContactCounts()

    def update(self) -> None:
        if not self._all_flown:
            self._flown |= self._data.qpos[self._z] > AIRBORNE_HEIGHT
            self._all_flown = bool(self._flown.all())
        ncon = self._data.ncon
        if ncon == 0:
            return
        geoms = self._data.contact.geom[:ncon]
        a, b = self._agent[geoms[:, 0]], self._agent[geoms[:, 1]]
        quad_quad = (a >= 0) & (b >= 0) & (a != b)
        oa, ob = self._obstacle[geoms[:, 0]], self._obstacle[geoms[:, 1]]
        quad_obstacle = ((a >= 0) & (ob >= 0)) | ((b >= 0) & (oa >= 0))
        now = float(self._data.time)
        counts = self.counts
        if quad_quad.any():
            counts.quad_steps += 1
            for i, j in zip(a[quad_quad], b[quad_quad]):
                pair = (int(min(i, j)) + 1, int(max(i, j)) + 1)
                counts.quad_pairs.add(pair)
                counts.quad_first.setdefault(pair, now)
        if quad_obstacle.any():
            counts.obstacle_steps += 1
            for i, j, oi, oj in zip(a[quad_obstacle], b[quad_obstacle], oa[quad_obstacle], ob[quad_obstacle]):
                agent, obstacle = (i, oj) if i >= 0 else (j, oi)
                pair = (int(agent) + 1, int(obstacle) + 1)
                counts.obstacle_pairs.add(pair)
                counts.obstacle_first.setdefault(pair, now)
        if self._flown.any():
            on_ground = np.concatenate([a[geoms[:, 1] == self._ground], b[geoms[:, 0] == self._ground]])
            landed = [int(i) for i in on_ground if i >= 0 and self._flown[i]]
            if landed:
                counts.ground_steps += 1
                for i in landed:
                    counts.ground_agents.add(i + 1)
                    counts.ground_first.setdefault(i + 1, now)
