"""The separating rule's plane geometry, piece by piece: the deadlock turn, the fallback normal of
plans that meet, and parameter bounds (mjdmc.control.avoidance.separating).  Written against what
mutation testing found unguarded (docs/testing.md)."""

import numpy as np
import pytest

from test_separating import knowledge, make_rule  # the rule and what agents know, as its own tests build them

from mjdmc.control.avoidance import AvoidanceConfig
from mjdmc.control.avoidance.separating import Separating, _fallback_direction, _turn_towards_right
from mjdmc.errors import ConfigError


def _unit(v):
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def test_a_horizontal_normal_turns_about_z():
    """For a horizontal normal the turn is the rotation about the world's z axis (the matrix written out)."""
    rng = np.random.default_rng(7)
    flat = rng.normal(size=(5, 3, 4))
    flat[:, 2] = 0.0
    normal = _unit(flat)
    angle = rng.uniform(0.0, 0.8, size=(5, 4))
    turned = _turn_towards_right(normal, np.cos(angle), np.sin(angle))
    for e in range(5):
        for k in range(4):
            c, s = np.cos(angle[e, k]), np.sin(angle[e, k])
            expected = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ normal[e, :, k]
            np.testing.assert_allclose(turned[e, :, k], expected, atol=1e-12)


def test_any_normal_turns_by_the_whole_angle_towards_the_tipped_axis_cross_the_normal():
    """A tilted or vertical normal turns by the whole angle (a turn about z would move a vertical one not
    at all), in the plane of n and a x n (a = z + 0.1 n_z^2 x, np.cross here), and -n turns to minus the
    same: both agents keep one plane."""
    rng = np.random.default_rng(11)
    normal = _unit(rng.normal(size=(6, 3, 3)))
    normal[0, :, 0] = [0.0, 0.0, 1.0]  # one above the other
    normal[1, :, 0] = [0.0, 0.0, -1.0]
    normal[2, :, 0] = _unit(np.array([[0.1, 0.05, 1.0]]))[0]  # nearly so
    angle = rng.uniform(0.1, 0.8, size=(6, 3))
    cos, sin = np.cos(angle), np.sin(angle)
    turned = _turn_towards_right(normal, cos, sin)
    for e in range(6):
        for k in range(3):
            n = normal[e, :, k]
            t = np.cross([0.1 * n[2] ** 2, 0.0, 1.0], n)
            expected = cos[e, k] * n + sin[e, k] * t / np.linalg.norm(t)
            np.testing.assert_allclose(turned[e, :, k], expected, atol=1e-12)
            assert np.linalg.norm(turned[e, :, k]) == pytest.approx(1.0, abs=1e-12)
            assert n @ turned[e, :, k] == pytest.approx(cos[e, k], abs=1e-12)  # the whole angle
    np.testing.assert_allclose(_turn_towards_right(-normal, cos, sin), -turned, atol=1e-12)
    # the vertical normal leans towards -y (a x z = (0, -0.1, 0)), the nearly vertical one turns as far
    assert turned[0, 1, 0] == pytest.approx(-sin[0, 0], abs=1e-12)
    assert np.degrees(np.arccos(normal[2, :, 0] @ turned[2, :, 0])) == pytest.approx(np.degrees(angle[2, 0]))


def test_plans_that_meet_fall_back_to_the_positions_and_then_to_opposite_x_by_index():
    gap_now = np.array([[0.0, 3.0, 4.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    i, j = np.array([0, 0, 1]), np.array([1, 1, 0])
    normal = _fallback_direction(gap_now, i, j)
    np.testing.assert_allclose(normal[0], [0.0, 0.6, 0.8], atol=1e-12)  # from j's position to i's
    np.testing.assert_array_equal(normal[1], [1.0, 0.0, 0.0])  # coincident: +x for the lower index ...
    np.testing.assert_array_equal(normal[2], [-1.0, 0.0, 0.0])  # ... and -x for the higher: opposite halves


def _rule(n: int = 2, **params) -> Separating:
    return make_rule(n, params)


def test_the_turn_of_a_tilted_plane_keeps_both_plans_r_s_from_it():
    """The angle is the largest up to `deadlock_angle` with n' . (P_i - m) = |P_i - P_j| / 2 cos angle >=
    r_s, whatever the normal's vertical part."""
    rule = _rule(deadlock_angle=40.0)
    gap = np.array([1.2, 0.0, 0.9])
    normal = (gap / np.linalg.norm(gap))[None, :, None]
    for length, cos in [(1.7, 1.5 / 1.7), (3.0, np.cos(np.radians(40.0))), (1.5, 1.0)]:
        turned = rule._turn(normal, np.array([[length]]))[0, :, 0]
        assert normal[0, :, 0] @ turned == pytest.approx(cos, abs=1e-12)
        assert length / 2 * (normal[0, :, 0] @ turned) >= 0.75 - 1e-12  # the plans' halves keep r_s


@pytest.mark.parametrize("stiffness, ok", [(0.5, False), (1.0, True), (1.5, True), (100.0, True), (1e4, True),
                                           (1.01e4, False)])
def test_stiffness_must_be_at_least_one(stiffness, ok):
    config = AvoidanceConfig("separating", params={"stiffness": stiffness})
    if ok:
        config.validate(2)
    else:
        with pytest.raises(ConfigError, match=r"avoidance.params.stiffness: expected a number in \[1, 10000\]"):
            config.validate(2)


def _still(points, n_p=30):
    return np.array([np.tile(np.asarray(p, float)[:, None], n_p) for p in points])


def test_sensing_range_is_a_distance_in_three_dimensions():
    """An agent 9 m to the side and 5 m above (10.3 m) is out of the rule's 10 m range, whatever its plan
    (the messages are delivered from farther, so that the rule's own test decides)."""
    positions = np.array([[0.0, 0.0, 5.0], [9.0, 0.0, 10.0]])
    plans = _still([[0.0, 0.0, 5.0], [1.0, 0.0, 5.0]])  # plans that would conflict
    assert len(_rule().rows(knowledge(positions, plans, sensing_range=100.0))) == 0
    near = np.array([[0.0, 0.0, 5.0], [8.0, 0.0, 9.0]])  # 8.9 m: in range
    assert len(_rule().rows(knowledge(near, plans, sensing_range=100.0))) > 0


def test_obstacles_are_sensed_by_their_distance_from_the_agent():
    """An obstacle whose surface is beyond the sensing range gives no rows, even where the plan passes it."""
    position = np.array([[6.0, 0.0, 6.0]])
    centre, radius = np.array([[-6.0, 0.0, -6.0]]), np.array([1.0])  # 17 m away; |position + centre| = 0
    plan = _still([[-6.0, 0.0, -4.0]])  # the plan runs into it
    assert len(_rule().rows(knowledge(position, plan, centers=centre, radii=radius))) == 0
    assert len(_rule().rows(knowledge(plan[:, :, 0], plan, centers=centre, radii=radius))) > 0


def test_an_obstacle_gets_rows_once_the_plan_comes_within_r_s_plus_margin_plus_conflict():
    """On demand: rows from clearance <= r_s + margin + conflict (+ the reserve) on; none beyond."""
    rule_params = {"margin": 0.1, "conflict": 2.0}  # and no reserve (make_rule's default)
    centre, radius = np.array([[0.0, 0.0, 5.0]]), np.array([1.0])
    for clearance, expected in ((0.75 + 0.1 + 2.0 - 0.05, True), (0.75 + 0.1 + 2.0 + 0.05, False),
                                (0.75 - 0.1 + 2.0 + 0.05, True)):
        point = [1.0 + clearance, 0.0, 5.0]
        plan = _still([point])
        rows = _rule(**rule_params).rows(knowledge(plan[:, :, 0], plan, centers=centre, radii=radius))
        assert (len(rows) > 0) == expected, clearance


def test_a_slowly_drifting_pair_is_still_deadlocked():
    """Plans that creep (0.05 m/s, towards -x, below deadlock_speed) count as stuck: the motion is a
    length, whatever its direction."""
    rule = _rule(deadlock_time=0.5, deadlock_speed=0.2)
    k = np.arange(1, 31)
    drift = np.array([-0.05, 0.0, 0.0])[:, None] * k * 0.05
    plans = np.array([np.array([0.0, 0.0, 5.0])[:, None] + drift, np.array([1.6, 0.0, 5.0])[:, None] + drift])
    counted = sum(rule.rows(knowledge(plans[:, :, 0], plans, time=0.05 * s)).deadlocks.sum() for s in range(15))
    assert counted == 1


def test_a_stuck_pair_is_told_apart_from_a_moving_one_in_the_same_call():
    """Four agents: (0, 1) stuck head-on, (2, 3) passing each other fast far away: one deadlock, of pair (0, 1)."""
    rule = _rule(4, deadlock_time=0.5)
    k = np.arange(1, 31) * 0.05
    plans = np.array([np.tile([[0.0], [0.0], [5.0]], 30), np.tile([[1.6], [0.0], [5.0]], 30),
                      np.array([0.0, 30.0, 5.0])[:, None] + np.array([2.0, 0, 0])[:, None] * k,
                      np.array([1.6, 30.0, 5.0])[:, None] + np.array([-2.0, 0, 0])[:, None] * k])
    total = np.zeros(4, dtype=int)
    for s in range(15):
        total += rule.rows(knowledge(plans[:, :, 0], plans, time=0.05 * s)).deadlocks
    np.testing.assert_array_equal(total, [1, 0, 0, 0])


def test_nothing_heard_yet_gives_no_pair_rows():
    """Before a delaying channel delivers the first plans the inbox is empty and carries no predictions."""
    import dataclasses

    plans = _still([[0.0, 0.0, 5.0], [1.0, 0.0, 5.0]])
    seen = knowledge(plans[:, :, 0], plans)
    empty = dataclasses.replace(seen.inbox, receiver=np.zeros(0, dtype=int), sender=np.zeros(0, dtype=int),
                                position=np.zeros((0, 3)), yaw=np.zeros(0), stamp=np.zeros(0), prediction=None)
    rows = _rule().rows(dataclasses.replace(seen, inbox=empty))
    assert len(rows) == 0 and rows.deadlocks.tolist() == [0, 0]


def test_a_pair_still_stuck_after_its_turn_is_counted_again():
    """deadlock_time 0.5 s, hold 1 s, stuck for 3 s: a deadlock at 0.5 s and another once the first turn
    has ended (the clock restarts at each deadlock)."""
    rule = _rule(deadlock_time=0.5, deadlock_hold=1.0)
    plans = _still([[0.0, 0.0, 5.0], [1.6, 0.0, 5.0]])
    counts = [rule.rows(knowledge(plans[:, :, 0], plans, time=0.05 * s)).deadlocks[0] for s in range(60)]
    assert sum(counts) >= 2 and counts.index(1) == 9


def test_a_stuck_pair_beyond_the_deadlock_distance_is_not_a_deadlock():
    """Two agents still 2.4 m apart: more than 2 (r_s + margin) + deadlock_band = 2.0 m, so not deadlocked."""
    rule = _rule(deadlock_time=0.2)
    plans = _still([[0.0, 0.0, 5.0], [2.4, 0.0, 5.0]])
    assert sum(rule.rows(knowledge(plans[:, :, 0], plans, time=0.05 * s)).deadlocks.sum() for s in range(20)) == 0


def test_plans_that_meet_at_a_step_get_the_positions_normal_there():
    """Where the two plans pass through the same point, that step's plane is the one of the fallback normal
    (from the other's position to one's own), never NaN."""
    k = np.arange(1, 31) * 0.05
    mine = np.array([-1.0, 0.0, 5.0])[:, None] + np.array([2.0, 0, 0])[:, None] * k  # both at x = 0 at step 10
    theirs = np.array([1.0, 0.0, 5.0])[:, None] + np.array([-2.0, 0, 0])[:, None] * k
    plans = np.array([mine, theirs])
    positions = np.array([[-1.0, 0.0, 5.0], [1.0, 0.0, 5.0]])
    rows = _rule().rows(knowledge(positions, plans))
    assert len(rows) > 0 and np.all(np.isfinite(rows.weights)) and np.all(np.isfinite(rows.lower))
    meet = (rows.agent == 0) & (rows.first == 10)  # step 10 is among the sampled steps
    assert meet.sum() == 1
    w = rows.weights[meet][0]
    np.testing.assert_allclose(w / np.linalg.norm(w), [-1.0, 0.0, 0.0], atol=1e-12)


def test_a_pair_that_moved_and_then_got_stuck_is_a_deadlock():
    """The clock of a pair restarts at 0 while it moves and counts again once it is stuck."""
    rule = _rule(deadlock_time=0.5)
    k = np.arange(1, 31) * 0.05
    moving = np.array([np.array([0.0, 0.0, 5.0])[:, None] + np.array([1.0, 0, 0])[:, None] * k,
                       np.array([4.0, 0.0, 5.0])[:, None] + np.array([-1.0, 0, 0])[:, None] * k])
    stuck = _still([[0.0, 0.0, 5.0], [1.6, 0.0, 5.0]])
    counts = [rule.rows(knowledge(moving[:, :, 0], moving, time=0.05 * s)).deadlocks[0] for s in range(5)]
    counts += [rule.rows(knowledge(stuck[:, :, 0], stuck, time=0.05 * s)).deadlocks[0] for s in range(5, 25)]
    assert sum(counts[:5]) == 0 and sum(counts) == 1


def test_sensing_range_counts_every_axis():
    """9.5 m to the side along y and 3.5 m up (10.1 m): out of a 10 m range; along x the same."""
    plans = _still([[0.0, 0.0, 5.0], [1.0, 0.0, 5.0]])
    for gap in ([0.0, 9.5, 3.5], [9.5, 0.0, 3.5], [3.5, 9.5, 0.0]):
        positions = np.array([[0.0, 0.0, 5.0], np.add([0.0, 0.0, 5.0], gap)])
        assert len(_rule().rows(knowledge(positions, plans, sensing_range=100.0))) == 0, gap


def test_the_tightening_floor_stops_at_half_the_margin():
    """With a steep tightening (1 cm per step) the floor reaches its cap margin / 2 within the horizon:
    plans 1.52 m apart get b = r_s + 0.05 m at the late steps, not more (expected_buffer's formula)."""
    from test_separating import expected_buffer

    apart = 1.52
    plans = np.array([np.tile([[0.0], [0.0], [5.0]], 30), np.tile([[apart], [0.0], [5.0]], 30)])
    rows = _rule(margin=0.1, tightening=0.01).rows(knowledge(plans[:, :, 0], plans))
    mine = rows.agent == 0
    buffer = rows.lower[mine] / np.linalg.norm(rows.weights[mine], axis=1) + apart / 2
    expected = expected_buffer(apart / 2, margin=0.1, tightening=0.01)
    np.testing.assert_allclose(buffer, expected, atol=1e-12)
    assert expected.max() == pytest.approx(0.75 + 0.05)  # the cap binds at the late steps


@pytest.mark.parametrize("closest, expected", [(3.6, True), (3.75, False)])
def test_a_pair_gets_planes_once_its_plans_come_within_2_r_s_plus_margin_plus_conflict(closest, expected):
    """On demand: 2 (r_s + margin) + conflict = 2 (0.75 + 0.1) + 2 = 3.7 m (no reserve) decides."""
    plans = _still([[0.0, 0.0, 5.0], [closest, 0.0, 5.0]])
    rows = _rule(margin=0.1, conflict=2.0).rows(knowledge(plans[:, :, 0], plans))
    assert (len(rows) > 0) == expected


def test_the_fallback_normal_points_along_any_nonzero_gap_however_short():
    gap_now = np.array([[0.0, 0.3, 0.4], [1e-6, 0.0, 0.0]])
    normal = _fallback_direction(gap_now, np.array([1, 1]), np.array([0, 0]))
    np.testing.assert_allclose(normal, [[0.0, 0.6, 0.8], [1.0, 0.0, 0.0]], atol=1e-12)


def test_a_plan_that_moves_in_its_first_step_only_is_not_stuck():
    """The motion of a plan over its first second is measured from its first step on: a pair of which one
    plan jumps 0.5 m away after its first step and holds there is moving, not deadlocked."""
    rule = _rule(deadlock_time=0.2)
    plans = _still([[0.0, 0.0, 5.0], [1.6, 0.0, 5.0]])
    plans[0, 0, 1:] -= 0.5
    assert sum(rule.rows(knowledge(plans[:, :, 0], plans, time=0.05 * s)).deadlocks.sum() for s in range(20)) == 0


def test_a_plan_through_an_obstacles_centre_gets_the_upward_tangent_plane():
    """Where the plan passes through the centre the direction is undefined: the plane is the one on top
    (normal +z), unit length like every other row's normal."""
    centre, radius = np.array([[0.0, 0.0, 5.0]]), np.array([1.0])
    plan = _still([[0.0, 0.0, 5.0]])
    rows = _rule().rows(knowledge(np.array([[0.0, 0.0, 9.0]]), plan, centers=centre, radii=radius))
    assert len(rows) > 0
    np.testing.assert_allclose(rows.weights / np.linalg.norm(rows.weights, axis=1)[:, None],
                               np.tile([0.0, 0.0, 1.0], (len(rows), 1)), atol=1e-12)


@pytest.mark.parametrize("key", ["steps", "drift_steps"])
def test_zero_is_a_valid_step_count_and_a_negative_one_is_refused(key):
    """0 means the whole horizon (steps) or no drift term (drift_steps): accepted; -1 is a one-line error."""
    AvoidanceConfig("separating", params={key: 0}).validate(2)
    with pytest.raises(ConfigError, match=rf"^avoidance.params.{key}: expected an integer >= 0"):
        AvoidanceConfig("separating", params={key: -1}).validate(2)


def test_the_deadlock_probe_looks_one_second_ahead_including_a_step_at_exactly_one_second():
    """With every step sampled (step_growth 0), step 20 (20 x 0.05 s = 1 s) is the probe, and the
    plan may move deadlock_speed x 19 steps x 0.05 s = 0.19 m by then and still count as stuck."""
    rule = _rule(step_growth=0.0)
    assert rule.steps[rule.probe] == 20
    assert rule.slow == pytest.approx(0.2 * 19 * 0.05)
