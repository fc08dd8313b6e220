"""Rerun recordings: what they hold, and that recording does not change the run."""

from pathlib import Path

import numpy as np
from rerun.chunk import RrdReader

from mjdmc.cli import main
from mjdmc.recording import euler_to_quat_xyzw
from mjdmc.run import load_scenario, simulate

ROOT = Path(__file__).resolve().parents[1]
CASE4 = ROOT / "scenarios" / "thesis" / "case4.toml"
TIMING = {"wall_time_s", "realtime_factor", "solve_time_ms"}


def test_recording_holds_the_scene_poses_predictions_and_series(tmp_path):
    rrd = tmp_path / "case4.rrd"
    assert main(["run", str(CASE4), "--duration", "2", "--out", str(tmp_path / "out"), "--rerun", str(rrd),
                 "--quiet"]) == 0
    store = RrdReader(str(rrd)).stream().collect()
    paths = set(store.schema().entity_paths())
    for path in ["/world/ground", "/world/obstacles", "/world/quad_1", "/world/quad_1/body", "/world/quad_1/rotors",
                 "/world/quad_1/safety", "/world/trails/quad_3", "/world/predictions/quad_2", "/plots/distance/Q12",
                 "/plots/distance/Q23", "/plots/distance/safety", "/plots/input/Q1/x", "/plots/input/Q3/psi",
                 "/plots/angles/Q2/roll"]:
        assert path in paths, path
    rows = sum(c.num_rows for c in store.stream() if c.entity_path == "/world/quad_1" and not c.is_static)
    assert rows == 40  # one pose per control step: 2 s / 0.05 s
    assert not list(tmp_path.glob(".*partial"))


def test_recording_does_not_change_the_simulation(tmp_path):
    scenario = load_scenario(CASE4, ["duration=3"])
    plain = simulate(scenario)
    recorded = simulate(scenario, rerun_path=tmp_path / "r.rrd")
    for key, value in plain.trajectory.items():
        np.testing.assert_array_equal(value, recorded.trajectory[key])
    assert {k: v for k, v in plain.metrics.items() if k not in TIMING} == \
        {k: v for k, v in recorded.metrics.items() if k not in TIMING}


def test_quaternions_match_mujoco_convention():
    import mujoco
    euler = np.array([[0.1, -0.2, 0.7]])
    q = np.zeros(4)
    # MuJoCo's Z-Y-X composition: yaw, then pitch, then roll, quaternions (w, x, y, z)
    qz, qy, qx = (np.zeros(4) for _ in range(3))
    mujoco.mju_axisAngle2Quat(qz, np.array([0, 0, 1.0]), 0.7)
    mujoco.mju_axisAngle2Quat(qy, np.array([0, 1.0, 0]), -0.2)
    mujoco.mju_axisAngle2Quat(qx, np.array([1.0, 0, 0]), 0.1)
    tmp = np.zeros(4)
    mujoco.mju_mulQuat(tmp, qz, qy)
    mujoco.mju_mulQuat(q, tmp, qx)
    np.testing.assert_allclose(euler_to_quat_xyzw(euler)[0], [q[1], q[2], q[3], q[0]], atol=1e-12)
