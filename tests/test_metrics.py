"""Run metrics that judge a flight."""

import numpy as np

from mjdmc.sim.metrics import flipped_agents, last_constraint_time


def test_flipped_agents_are_reported():
    euler = np.zeros((3, 4, 3))
    euler[1, 2, 0] = 3.0  # agent 3 rolled over
    euler[2, 1, 1] = -1.6  # agent 2 pitched past -pi/2
    euler[0, 0, 2] = 3.0  # yaw does not count
    assert flipped_agents(euler) == [2, 3]


def test_last_constraint_time():
    active = np.zeros((4, 2, 3), dtype=bool)
    traj = {"time": np.array([0.0, 0.05, 0.1, 0.15]), "constraint_active": active}
    assert last_constraint_time(traj) is None
    active[2, 1, 0] = True
    assert last_constraint_time(traj) == 0.1
