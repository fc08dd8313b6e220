"""Physics-rate distance monitoring on MuJoCo's body positions.

After every physics step: the distance between every pair of quad centres,
and every quad centre's clearance to every sphere obstacle's surface
(|p - c| - r, the thesis' "relative distance between a quadcopter and an
obstacle").  Keeps the minima, where and when they happened, and the time
spent with some pair closer than the safety distance 2 r_s.
"""

from __future__ import annotations

import numpy as np

from mjdmc.plant.scene import Scene


class DistanceMonitor:
    """Call `update(time)` after each `mj_step`."""

    def __init__(self, scene: Scene, safety_distance: float = 1.5):
        self._qpos = scene.data.qpos
        self._pos = scene.qpos_adr[:, None] + np.arange(3)
        self._dt = float(scene.model.opt.timestep)
        n = scene.n_agents
        self._i, self._j = np.triu_indices(n, k=1)
        self._centers = scene.obstacle_centers
        self._radii = scene.obstacle_radii
        self.safety_distance = safety_distance
        self.pair_minimum = np.full(len(self._i), np.inf)  # per pair (i < j), physics rate
        self.min_pair_distance = np.inf
        self.min_pair: tuple[int, int] | None = None
        self.min_pair_time: float | None = None
        self.safety_violation_time = 0.0
        self.min_obstacle_clearance = np.inf if len(self._radii) else None
        self.min_obstacle_pair: tuple[int, int] | None = None
        self.min_obstacle_time: float | None = None

    def pair_minima(self) -> dict[str, float]:
        """{"Q12": minimum distance [m], ...} with the thesis' pair labels."""
        return {f"Q{i + 1}{j + 1}": float(d) for i, j, d in zip(self._i, self._j, self.pair_minimum)}

    def update(self, time: float) -> None:
        pos = self._qpos[self._pos]
        if len(self._i):
            d = np.linalg.norm(pos[self._i] - pos[self._j], axis=1)
            np.minimum(self.pair_minimum, d, out=self.pair_minimum)
            k = int(np.argmin(d))
            if d[k] < self.min_pair_distance:
                self.min_pair_distance = float(d[k])
                self.min_pair = (int(self._i[k]) + 1, int(self._j[k]) + 1)
                self.min_pair_time = time
            if d[k] < self.safety_distance:
                self.safety_violation_time += self._dt
        if len(self._radii):
            clearance = np.linalg.norm(pos[:, None, :] - self._centers[None], axis=2) - self._radii
            a, o = np.unravel_index(int(np.argmin(clearance)), clearance.shape)
            if clearance[a, o] < self.min_obstacle_clearance:
                self.min_obstacle_clearance = float(clearance[a, o])
                self.min_obstacle_pair = (int(a) + 1, int(o) + 1)
                self.min_obstacle_time = time
