"""A controller sees its own state and its in-neighbours' messages, nothing else."""

import numpy as np
import pytest

from mjdmc.control.dmc.config import DmcConfig
from mjdmc.control.messages import Broadcasts, Inbox
from mjdmc.control.multiagent.formation import FormationConfig
from mjdmc.control.multiagent.network import Network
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
    some = net.deliver(np.array([2, 0]), sent)  # agents 3 and 1, in that order: agent 3's messages only
    assert some.receiver.tolist() == [0, 0] and some.sender.tolist() == [0, 1]
    none = net.deliver(np.array([], dtype=int), sent)  # no receivers (every other agent flown otherwise)
    assert len(none) == 0 and none.position.shape == (0, 3)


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


def test_range_delivery_finds_the_same_messages_through_the_tree_as_testing_every_pair():
    """`within_range` beyond DENSE_PAIRS (a k-d tree proposes the candidates) gives exactly the pairs of the
    test of every pair, in the same order, for the whole team and for a few receivers, with agents at the
    range's edge to the last bit (the sum of squares decides, as it does for the dense test)."""
    from mjdmc.control.multiagent import network

    rng = np.random.default_rng(9)
    n, reach = 300, 5.0
    position = rng.uniform(-10, 10, (n, 3))
    position[:6] = [[1, 2, 3], [1 + reach, 2, 3],  # exactly at the range
                    [-1, -2, -3], [np.nextafter(reach, np.inf) - 1, -2, -3],  # just beyond it (exact sums)
                    [2, -5, 1], [5, -1, 1]]  # at the range by the sum of squares (9 + 16 = 25)
    for receivers in (np.arange(n), np.array([0, 2, 4, 17, 250])):
        gap = position[None, :, :] - position[receivers][:, None, :]
        squared = gap[:, :, 0] * gap[:, :, 0] + gap[:, :, 1] * gap[:, :, 1] + gap[:, :, 2] * gap[:, :, 2]
        near = squared <= reach * reach
        near[np.arange(len(receivers)), receivers] = False
        expected = np.nonzero(near)
        assert n * len(receivers) > network.DENSE_PAIRS or len(receivers) < 10
        local, sender = network.within_range(position, receivers, reach)
        np.testing.assert_array_equal(local, expected[0])
        np.testing.assert_array_equal(sender, expected[1])
        assert len(local) > 3 * len(receivers)  # a crowd: many pairs in range
    local, sender = network.within_range(position, np.arange(n), reach)
    assert 1 in sender[local == 0] and 3 not in sender[local == 2] and 5 in sender[local == 4]


@pytest.mark.parametrize("shared", [True, False], ids=["broadcast plans (plan_of)", "a plan per message"])
def test_the_messages_within_range_keep_their_own_plans(shared):
    """`Inbox.within` keeps each kept message's plan, whether the plans are the broadcast rows (`plan_of`) or
    one per message; the others' plans are not read."""
    plans = np.arange(3 * 3 * 4, dtype=float).reshape(3, 3, 4)  # the three senders' broadcast plans
    sender = np.array([1, 2, 0, 2])
    position = np.array([[0.5, 0, 0], [9.0, 0, 0], [0, 0.8, 0], [0, 0, 0.2]])
    inbox = Inbox(receiver=np.array([0, 0, 1, 1]), sender=sender, position=position, yaw=np.zeros(4),
                  stamp=np.zeros(4), prediction=plans if shared else plans[sender],
                  plan_of=sender if shared else None)
    near = inbox.within(np.zeros((2, 3)), sensing_range=1.0)
    assert near.sender.tolist() == [1, 0, 2]
    kept = near.prediction[near.plan_index(np.arange(len(near)))]
    np.testing.assert_array_equal(kept, plans[[1, 0, 2]])


def test_the_messages_within_range_are_those_within_the_3d_distance_with_every_field_kept():
    """`Inbox.within` against a loop over the messages: kept where the Euclidean distance in 3-D from the
    message's sent position to its receiver is at most the range (a message inside the range in x-y but
    above it is dropped), each kept message with its own sender, position, yaw, stamp and information."""
    rng = np.random.default_rng(5)
    receivers = np.array([[0.0, 0, 10], [20.0, 0, 10]])
    position = np.array([[0.6, 0.6, 10.2], [0.3, 0, 11.5], [0, 0, 9.2], [20.9, 0, 10], [20, 0.5, 8.8], [3, 0, 10]])
    receiver = np.array([0, 0, 0, 1, 1, 1])
    inbox = Inbox(receiver=receiver, sender=np.array([1, 2, 3, 0, 2, 3]), position=position,
                  yaw=rng.normal(size=6), stamp=rng.normal(size=6), information=rng.normal(size=(6, 3)))
    near = inbox.within(receivers, sensing_range=1.0)
    kept = [e for e in range(6) if np.sqrt(((position[e] - receivers[receiver[e]]) ** 2).sum()) <= 1.0]
    assert kept == [0, 2, 3]  # message 1 is 0.3 m aside but 1.5 m above; message 4 is 1.3 m away
    for field in ("receiver", "sender", "position", "yaw", "stamp", "information"):
        np.testing.assert_array_equal(getattr(near, field), getattr(inbox, field)[kept], err_msg=field)


def test_stepping_every_agent_alone_without_their_messages_is_the_teams_step():
    """`step_agents` of every agent with `sent` left out broadcasts what `compute` does (the stamp included:
    the separating rule reads each message's age from it): the same commands over a second of Case 2."""
    from mjdmc.run import load_scenario
    from tests.package_readings import PACKAGE_READINGS

    scenario = load_scenario("thesis/case2", ["avoidance.method=separating", *PACKAGE_READINGS])
    teams = [build_team(np.array(scenario.starts), np.array(scenario.adjacency), scenario.formation,
                        scenario.control, load_quad_params(), scenario.avoidance) for _ in range(2)]
    rng = np.random.default_rng(4)
    position = np.array([s[:3] for s in scenario.starts]) + [0.0, 0.0, 3.0]
    for k in range(20):
        position = position + rng.normal(scale=0.05, size=position.shape)
        z = np.zeros_like(position)
        states = AgentStates(position=position, velocity=z, euler=z.copy(), euler_rates=z.copy(), body_rates=z.copy())
        t = 0.05 * k
        np.testing.assert_array_equal(teams[1].step_agents(t, states, np.arange(4)), teams[0].compute(t, states))
