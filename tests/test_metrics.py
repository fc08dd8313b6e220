"""Run metrics that judge a flight."""

import numpy as np

from mjdmc.sim.metrics import flipped_agents


def test_flipped_agents_are_reported():
    euler = np.zeros((3, 4, 3))
    euler[1, 2, 0] = 3.0  # agent 3 rolled over
    euler[2, 1, 1] = -1.6  # agent 2 pitched past -pi/2
    euler[0, 0, 2] = 3.0  # yaw does not count
    assert flipped_agents(euler) == [2, 3]
