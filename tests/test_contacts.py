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


def test_a_contact_counts_alike_whichever_of_its_geoms_mujoco_lists_first():
    """MuJoCo lists a sphere obstacle's contacts with the obstacle first (the lower geom type), the
    monitor must not depend on it: quads 1 and 2 pressed into a sphere and into each other for two physics
    steps give the same counts with every contact's two geoms swapped."""
    import mujoco

    from mjdmc.plant.scene import Obstacle, SceneConfig, build_scene
    from mjdmc.sim.contacts import ContactMonitor

    counts = []
    for swap in (False, True):
        scene = build_scene(SceneConfig(starts=((0.0, 0.0, 1.0, 0.0), (1.0, 0.0, 1.0, 0.0)),
                                        obstacles=(Obstacle((0.0, 0.0, 2.3), 0.5),)))
        scene.data.qpos[scene.qpos_adr[0] + 2] = 1.9  # both tops into the sphere, their sides into each other
        scene.data.qpos[scene.qpos_adr[1]:scene.qpos_adr[1] + 3] = (0.6, 0.0, 1.9)
        mujoco.mj_forward(scene.model, scene.data)
        geom = scene.data.contact.geom[:scene.data.ncon]
        firsts = {(int(scene.geom_agent[g1]), int(scene.geom_obstacle[g1])) for g1, _ in geom}
        if swap:
            geom[:] = geom[:, ::-1].copy()
        monitor = ContactMonitor(scene)
        monitor.update()
        monitor.update()  # a second physics step with the same contacts
        c = monitor.counts
        counts.append((c.quad_steps, c.quad_pairs, c.obstacle_steps, c.obstacle_pairs))
    assert (-1, 0) in firsts  # as MuJoCo lists them, the obstacle comes first
    assert counts[0] == counts[1] == (2, {(1, 2)}, 2, {(1, 1), (2, 1)})  # steps with contacts, pairs
