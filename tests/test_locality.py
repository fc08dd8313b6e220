"""A controller sees its own state and its in-neighbours' messages, nothing else."""

import numpy as np

from mjdmc.control.dmc_config import DmcConfig
from mjdmc.control.network import Network
from mjdmc.control.team import FormationConfig, build_team
from mjdmc.plant.quad import load_quad_params
from mjdmc.plant.state import AgentStates
from mjdmc.studies import RING, SPANNING_TREE, THESIS_STARTS


def _states(positions):
    p = np.asarray(positions, dtype=float)
    z = np.zeros_like(p)
    return AgentStates(position=p, velocity=z, euler=z.copy(), euler_rates=z.copy(), body_rates=z.copy())


def test_network_delivers_only_in_neighbour_messages():
    net = Network(np.array(SPANNING_TREE))
    inbox = net.deliver(_states([s[:3] for s in THESIS_STARTS]))
    assert [[m.sender for m in box] for box in inbox] == [[], [0, 2], [0, 1], [2]]
    np.testing.assert_allclose(inbox[3][0].position, THESIS_STARTS[2][:3])


def test_a_non_neighbour_cannot_change_an_agents_command():
    quad = load_quad_params()
    starts = np.array(THESIS_STARTS)
    commands = []
    for q3_x in (5.0, 50.0):  # agent 1 hears agents 2 and 4 only
        team = build_team(starts, np.array(RING), FormationConfig(), DmcConfig(), quad)
        positions = starts[:, :3].copy()
        positions[2, 0] = q3_x
        commands.append(team.compute(0.0, _states(positions)))
    np.testing.assert_array_equal(commands[0][0], commands[1][0])
    assert not np.array_equal(commands[0][1], commands[1][1])  # agent 2 hears agent 3
