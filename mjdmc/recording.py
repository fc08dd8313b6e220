"""Rerun recordings: every Rerun call of mjdmc lives in this module.

Entity paths (timeline `sim_time`, one row per control step):

- static: `world/ground`, `world/obstacles` (spheres), `world/quad_i/body`
  (arms and rotor discs in the body frame), `world/quad_i/safety` (r_s sphere);
- per step: `world/quad_i` (pose from MuJoCo), `world/trails/quad_i`,
  `world/predictions/quad_i` (the DMC's predicted positions over the horizon),
  `plots/distance/Qij` (pair distances, with `plots/distance/safety` = 2 r_s),
  `plots/input/Qi/{x,y,z,psi}` (axis commands sent to the mixer),
  `plots/angles/Qi/{roll,pitch,yaw}`.

Logging only reads the simulation; it never changes it (test).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from mjdmc.control.linear_model import AXES
from mjdmc.plant.state import AgentStates

PREDICTION_STRIDE = 10  # log every 10th predicted point (0.5 s apart)


def euler_to_quat_xyzw(euler: np.ndarray) -> np.ndarray:
    """(N, 3) Z-Y-X Euler angles -> (N, 4) quaternions (x, y, z, w)."""
    half = euler / 2
    cr, sr = np.cos(half[:, 0]), np.sin(half[:, 0])
    cp, sp = np.cos(half[:, 1]), np.sin(half[:, 1])
    cy, sy = np.cos(half[:, 2]), np.sin(half[:, 2])
    return np.stack([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy], axis=1)


def blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(rrb.Horizontal(
        rrb.Spatial3DView(origin="world", name="3-D"),
        rrb.Vertical(rrb.TimeSeriesView(origin="plots/distance", name="pair distances [m]"),
                     rrb.TimeSeriesView(origin="plots/input", name="axis commands"),
                     rrb.TimeSeriesView(origin="plots/angles", name="roll, pitch, yaw [rad]")),
        column_shares=[3, 2]))


class RerunRecorder:
    """Streams a run to an .rrd file as it is simulated."""

    def __init__(self, path: Path, scene, team, safety_radius: float):
        self.rec = rr.RecordingStream("mjdmc")
        self.rec.save(str(path))
        self.rec.send_blueprint(blueprint())
        self.team = team
        self.n = scene.n_agents
        self.safety_distance = 2 * safety_radius
        self._i, self._j = np.triu_indices(self.n, k=1)
        self._log_static(scene, safety_radius)

    def _log_static(self, scene, safety_radius: float) -> None:
        log = self.rec.log
        log("world/ground", rr.Boxes3D(centers=[[0, 0, -scene.quad.rest_height - 0.01]], half_sizes=[[60, 60, 0.01]],
                                       colors=[[90, 100, 110]], fill_mode="solid"), static=True)
        if len(scene.obstacle_radii):
            r = scene.obstacle_radii[:, None].repeat(3, axis=1)
            log("world/obstacles", rr.Ellipsoids3D(centers=scene.obstacle_centers, half_sizes=r,
                                                   colors=[[60, 180, 80]], fill_mode="solid"), static=True)
        rotors = scene.quad.rotor_positions
        arms = [[rotors[0], rotors[2]], [rotors[1], rotors[3]]]
        for i in range(self.n):
            base = f"world/quad_{i + 1}"
            log(f"{base}/body", rr.LineStrips3D(arms, colors=[[40, 90, 200]], radii=0.015), static=True)
            log(f"{base}/rotors", rr.Ellipsoids3D(centers=rotors, half_sizes=[[0.12, 0.12, 0.005]] * 4,
                                                  colors=[[220, 60, 60]]), static=True)
            log(f"{base}/safety", rr.Ellipsoids3D(centers=[[0, 0, 0]], half_sizes=[[safety_radius] * 3],
                                                  colors=[[255, 140, 0, 40]]), static=True)

    def log_step(self, time: float, states: AgentStates, inputs: np.ndarray) -> None:
        rec = self.rec
        rec.set_time("sim_time", duration=time)
        quats = euler_to_quat_xyzw(states.euler)
        pos = states.position
        for i in range(self.n):
            q = f"Q{i + 1}"
            rec.log(f"world/quad_{i + 1}", rr.Transform3D(translation=pos[i], quaternion=rr.Quaternion(xyzw=quats[i])))
            # one point per step; a visible time range on `world/trails` in the viewer draws the trail
            rec.log(f"world/trails/quad_{i + 1}", rr.Points3D([pos[i]], radii=0.03))
            agent = self.team.agents[i]
            predicted = np.column_stack([p.values[1::PREDICTION_STRIDE] for p in agent.predictions[:3]])
            rec.log(f"world/predictions/quad_{i + 1}", rr.LineStrips3D([predicted], radii=0.01,
                                                                       colors=[[200, 200, 0]]))
            for k, axis in enumerate(AXES):
                rec.log(f"plots/input/{q}/{axis}", rr.Scalars([float(inputs[i, k])]))
            for k, name in enumerate(("roll", "pitch", "yaw")):
                rec.log(f"plots/angles/{q}/{name}", rr.Scalars([float(states.euler[i, k])]))
        if len(self._i):
            d = np.linalg.norm(pos[self._i] - pos[self._j], axis=1)
            for i, j, dist in zip(self._i, self._j, d):
                rec.log(f"plots/distance/Q{i + 1}{j + 1}", rr.Scalars([float(dist)]))
            rec.log("plots/distance/safety", rr.Scalars([self.safety_distance]))

    def close(self) -> None:
        self.rec.flush()
