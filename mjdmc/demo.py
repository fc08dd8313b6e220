"""The demo flight: the thesis' four agents climb from the ground to 15 m.

Until the DMC controller exists, the agents fly state feedback alone
(`PositionHold`): each climbs above its start (x, y) to the thesis' altitude
and turns to psi = 0.  Outputs: `metrics.json` and `trajectory.npz`.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from mjdmc.control.hold import PositionHold
from mjdmc.control.limits import ControlLimits
from mjdmc.control.state_feedback import StateFeedback, design_feedback
from mjdmc.output import atomic_output_dir, write_json
from mjdmc.plant.scene import SceneConfig, build_scene
from mjdmc.sim.loop import fly
from mjdmc.sim.stepping import Simulation

#: Chapter 6: (x, y, z, psi) of Q1..Q4, standing on the ground.
THESIS_STARTS = ((2.0, 1.0, 0.0, 0.0), (-3.0, -7.0, 0.0, 0.1), (5.0, 5.0, 0.0, 0.4), (8.0, 0.0, 0.0, 0.5))
THESIS_ALTITUDE = 15.0  # [m]


def run_demo(out: Path, duration: float = 30.0) -> dict:
    """Fly the demo and write its outputs to `out`; returns the metrics."""
    scene = build_scene(SceneConfig(starts=THESIS_STARTS))
    quad = scene.quad
    feedback = StateFeedback(design_feedback(quad.mass, quad.gravity))
    targets = scene.starts.copy()
    targets[:, 2], targets[:, 3] = THESIS_ALTITUDE, 0.0
    sim = Simulation(scene)
    wall = time.perf_counter()
    traj = fly(sim, PositionHold(feedback, targets, ControlLimits()), duration).arrays()
    wall = time.perf_counter() - wall
    pos = traj["position"]
    gaps = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1)
    gaps[:, np.arange(len(targets)), np.arange(len(targets))] = np.inf
    metrics = {
        "scenario": "demo_state_feedback_climb",
        "n_agents": scene.n_agents,
        "duration_s": duration,
        "final_position_m": pos[-1].round(4).tolist(),
        "final_altitude_error_m": float(np.max(np.abs(pos[-1, :, 2] - THESIS_ALTITUDE))),
        "min_pair_distance_m": float(gaps.min()),
        "max_abs_roll_rad": float(np.max(np.abs(traj["euler"][:, :, 0]))),
        "max_abs_pitch_rad": float(np.max(np.abs(traj["euler"][:, :, 1]))),
        "quad_contacts": sim.contacts.counts.quad_steps,
        "obstacle_contacts": sim.contacts.counts.obstacle_steps,
        "saturated_rotor_commands": sim.saturated_rotor_commands,
        "wall_time_s": wall,
        "realtime_factor": duration / wall,
    }
    with atomic_output_dir(out) as tmp:
        write_json(tmp / "metrics.json", metrics)
        np.savez_compressed(tmp / "trajectory.npz", **traj)
    return metrics
