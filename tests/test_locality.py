"""A controller sees its own state and its in-neighbours' messages, nothing else."""

import numpy as np
import pytest

from mjdmc.control.dmc.config import DmcConfig
from mjdmc.control.multiagent.formation import FormationConfig
from mjdmc.control.multiagent.network import Broadcasts, Network
from mjdmc.control.multiagent.team import build_team
from mjdmc.plant.quad import load_quad_params
from mjdmc.plant.state import AgentStates
from mjdmc.apps.studies import RING, SPANNING_TREE, THESIS_STARTS


def _states(positions):
    p = np.asarray(positions, dtype=float)
    z = np.zeros_like(p)
    return AgentStates(position=p, velocity=z, euler=z.copy(), euler_rates=z.copy(), body_rates=z.copy())


def test_network_delivers_only_in_neighbour_messages():
    net = Network(np.array(SPANNING_TREE))
    positions = np.array([s[:3] for s in THESIS_STARTS])
    sent = Broadcasts(positions, np.zeros(4), 0.0)
    inbox = net.deliver(np.arange(4), sent)
    assert [inbox.sender[inbox.receiver == i].tolist() for i in range(4)] == [[], [0, 2], [0, 1], [2]]
    one = net.deliver(np.array([3]), sent)  # agent 4 alone: the same messages
    assert one.sender.tolist() == [2] and one.receiver.tolist() == [0]
    np.testing.assert_allclose(one.position[0], THESIS_STARTS[2][:3])


@pytest.mark.parametrize("engine", ["batched", "per_agent"])
def test_a_non_neighbour_cannot_change_an_agents_command(engine):
    quad = load_quad_params()
    starts = np.array(THESIS_STARTS)
    commands = []
    for q3_x in (5.0, 50.0):  # agent 1 hears agents 2 and 4 only
        team = build_team(starts, np.array(RING), FormationConfig(), DmcConfig(engine=engine), quad)
        positions = starts[:, :3].copy()
        positions[2, 0] = q3_x
        commands.append(team.compute(0.0, _states(positions)))
    np.testing.assert_array_equal(commands[0][0], commands[1][0])
    assert not np.array_equal(commands[0][1], commands[1][1])  # agent 2 hears agent 3
