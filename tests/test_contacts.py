"""The physics-level collision detectors that later collision tests rely on."""

import numpy as np

from mjdmc.control.feedback.hold import PositionHold
from mjdmc.sim.loop import fly


def test_two_quads_flown_into_each_other_touch_in_mujoco(make_sim, feedback):
    sim = make_sim([(0.0, 0.0, 2.0, 0.0), (2.0, 0.0, 2.0, 0.0)])
    swap = np.array([[2.0, 0.0, 2.0, 0.0], [0.0, 0.0, 2.0, 0.0]])
    fly(sim, PositionHold(feedback, swap), 8.0)
    assert sim.contacts.counts.quad_steps > 0
    assert sim.contacts.counts.quad_pairs == {(1, 2)}
    assert sim.contacts.counts.obstacle_steps == 0


def test_quad_flown_into_a_sphere_touches_the_obstacle(make_sim, feedback):
    sim = make_sim([(0.0, 0.0, 2.0, 0.0), (-5.0, 0.0, 0.0, 0.0)], obstacles=[((3.0, 0.0, 2.0), 1.0)])
    targets = np.array([[3.0, 0.0, 2.0, 0.0], [-5.0, 0.0, 0.0, 0.0]])
    fly(sim, PositionHold(feedback, targets), 8.0)
    assert sim.contacts.counts.obstacle_steps > 0
    assert sim.contacts.counts.obstacle_pairs == {(1, 1)}
    assert sim.contacts.counts.quad_steps == 0


def test_hovering_apart_and_standing_on_the_ground_are_not_collisions(make_sim, feedback):
    sim = make_sim([(0.0, 0.0, 0.0, 0.0), (3.0, 0.0, 0.0, 0.0)], obstacles=[((0.0, 5.0, 3.0), 1.0)])
    targets = np.array([[0.0, 0.0, 2.0, 0.0], [3.0, 0.0, 0.0, 0.0]])
    fly(sim, PositionHold(feedback, targets), 5.0)
    assert sim.contacts.counts.quad_steps == 0 and sim.contacts.counts.obstacle_steps == 0
