"""The separating rule's rows: planes between the plans, the buffer, obstacle tangents, range sensing,
deadlocks (mjdmc.control.avoidance.separating)."""

import dataclasses

import numpy as np
import pytest

from mjdmc.control.avoidance import AvoidanceConfig, Knowledge, RuleContext, avoidance_rule
from mjdmc.control.avoidance.rules import sampled_steps
from mjdmc.control.messages import Broadcasts
from mjdmc.control.multiagent.network import Network
from mjdmc.errors import ConfigError

R_S = 0.75
N_P = 30


def make_rule(n, params=None, centers=np.zeros((0, 3)), radii=np.zeros(0), sensing_range=10.0):
    """The rule with `params`; without a reserve unless they give one (the geometry tests pose the
    buffer of r_s itself; the reserve's own tests and `test_the_default_reserve_is_a_tenth_of_a_metre`
    give it)."""
    config = AvoidanceConfig("separating", safety_radius=R_S, params={"reserve": 0.0, **(params or {})},
                             neighbours="range", sensing_range=sensing_range)
    config.validate(n)
    return avoidance_rule("separating").factory(config, RuleContext(n, N_P, 0.05, centers, radii))


def knowledge(positions, plans, agents=None, centers=np.zeros((0, 3)), radii=np.zeros(0), sensing_range=10.0,
              time=0.0):
    """What `agents` know when every agent broadcasts its position and plan (N, 3, n_p)."""
    positions, plans = np.asarray(positions, float), np.asarray(plans, float)
    n = len(positions)
    agents = np.arange(n) if agents is None else np.asarray(agents)
    sent = Broadcasts(positions, np.zeros(n), time, prediction=plans)
    inbox = Network.deliver_within(agents, sent, sensing_range)
    return Knowledge(agents, time, positions[agents], np.zeros((len(agents), 3)), plans[agents], inbox, centers,
                     radii, plans[agents])


def straight(start, velocity, n_p=N_P, dt=0.05):
    """(3, n_p) a plan at constant velocity from `start` (steps 1..n_p)."""
    k = np.arange(1, n_p + 1)
    return np.asarray(start, float)[:, None] + np.asarray(velocity, float)[:, None] * k * dt


def rows_of(rows, agent):
    """An agent's rows as (unit normals, steps, lower bounds in metres): the rule scales each row by its
    stiffness, which the norm of its weights is."""
    mine = rows.agent == agent
    stiffness = np.linalg.norm(rows.weights[mine], axis=1)
    return rows.weights[mine] / stiffness[:, None], rows.first[mine], rows.lower[mine] / stiffness


def test_the_two_halves_of_a_pair_share_one_plane_and_keep_two_buffers():
    """Agent i's row n . y_i >= n . m + b and j's row -n . y_j >= -n . m + b add up to
    n . (y_i - y_j) >= 2 b >= 2 r_s, at every constrained step, with the plane between the plans."""
    plans = np.array([straight([0, 0, 5], [1.0, 0.2, 0]), straight([4, 0.5, 5.5], [-1.0, 0, 0.1])])
    rule = make_rule(2)
    rows = rule.rows(knowledge(plans[:, :, 0], plans))
    wi, ki, li = rows_of(rows, 0)
    wj, kj, lj = rows_of(rows, 1)
    steps = sampled_steps(N_P, 0.2)
    np.testing.assert_array_equal(ki, steps)
    np.testing.assert_array_equal(kj, steps)
    np.testing.assert_array_equal(wj, -wi)  # the same plane, seen from either side
    gap = (plans[0] - plans[1])[:, steps - 1].T
    np.testing.assert_allclose(wi, gap / np.linalg.norm(gap, axis=1)[:, None], atol=1e-12)
    midpoint = 0.5 * (plans[0] + plans[1])[:, steps - 1].T
    buffer = li - np.sum(wi * midpoint, axis=1)
    np.testing.assert_allclose(li + lj, 2 * buffer, atol=1e-12)
    assert np.all(buffer >= R_S - 1e-12) and np.all(buffer <= R_S + 0.1 + 1e-12)
    assert np.all(rows.upper == np.inf) and np.all(rows.first == rows.last)


def expected_buffer(clearance, margin=0.1, tightening=0.001):
    """b_k = max(r_s + f_k, min(r_s + margin, clearance)), f_k = min(margin / 2, tightening (k - 1))."""
    steps = sampled_steps(N_P, 0.2)
    floor = np.minimum(margin / 2, tightening * (steps - 1))
    return np.maximum(R_S + floor, np.minimum(R_S + margin, clearance))


@pytest.mark.parametrize("apart", [3.0, 1.6, 1.52, 1.2])
def test_the_buffer_splits_the_margin_above_a_tightening_floor(apart):
    """Plans 3 m apart: b = r_s + margin.  1.6 m: b = 0.8, each plan exactly on its boundary (the
    shifted previous plan stays feasible).  1.52 m: b = 0.76 where the floor r_s + 1 mm (k - 1) is
    lower, the floor beyond (what a step's prediction error takes the next step gives back).  1.2 m:
    b >= r_s, the plans violate it (the kernel softens such rows, it never drops them)."""
    plans = np.array([np.tile([[0.0], [0.0], [5.0]], N_P), np.tile([[apart], [0.0], [5.0]], N_P)])
    rows = make_rule(2, {"margin": 0.1}).rows(knowledge(plans[:, :, 0], plans))
    w, _, low = rows_of(rows, 0)
    np.testing.assert_allclose(w, [[-1.0, 0.0, 0.0]] * len(w))
    buffer = low - (-apart / 2)  # n . m = -apart / 2
    np.testing.assert_allclose(buffer, expected_buffer(apart / 2), atol=1e-12)
    assert buffer[0] == pytest.approx(max(R_S, min(R_S + 0.1, apart / 2)))
    slack = w @ plans[0, :, 0] - low
    floor = R_S + np.minimum(0.05, 0.001 * (sampled_steps(N_P, 0.2) - 1))
    np.testing.assert_array_equal(slack >= -1e-12, apart / 2 >= floor - 1e-12)


@pytest.mark.parametrize("apart", [3.0, 1.7, 1.2])
def test_a_fixed_reserve_raises_the_agents_own_half_of_the_buffer(apart):
    """params.reserve r: the buffer of the agent's own half is the one of a safety radius r_s + r
    (floor r_s + r + f_k, at most r_s + r + margin), so a pair's plans keep 2 (r_s + r) apart."""
    plans = np.array([np.tile([[0.0], [0.0], [5.0]], N_P), np.tile([[apart], [0.0], [5.0]], N_P)])
    rows = make_rule(2, {"margin": 0.1, "reserve": 0.2}).rows(knowledge(plans[:, :, 0], plans))
    _, _, low = rows_of(rows, 0)
    buffer = low - (-apart / 2)
    steps = sampled_steps(N_P, 0.2)
    floor = np.minimum(0.05, 0.001 * (steps - 1))
    np.testing.assert_allclose(buffer, np.maximum(R_S + 0.2 + floor, np.minimum(R_S + 0.3, apart / 2)), atol=1e-12)


def test_the_default_reserve_is_a_tenth_of_a_metre():
    plans = np.array([np.tile([[0.0], [0.0], [5.0]], N_P), np.tile([[1.5], [0.0], [5.0]], N_P)])
    config = AvoidanceConfig("separating", safety_radius=R_S, neighbours="range", sensing_range=10.0)
    config.validate(2)
    default = avoidance_rule("separating").factory(config, RuleContext(2, N_P, 0.05, np.zeros((0, 3)), np.zeros(0)))
    seen = knowledge(plans[:, :, 0], plans)
    np.testing.assert_array_equal(default.rows(seen).lower, make_rule(2, {"reserve": 0.1}).rows(seen).lower)
    assert not np.array_equal(default.rows(seen).lower, make_rule(2).rows(seen).lower)


def test_the_adaptive_reserve_follows_how_far_an_agent_lands_from_its_plan():
    """params.reserve_gain g: the reserve is g times a decaying peak of |position - the agent's own plan
    for this step| (time constant reserve_window); none before the first plan."""
    dt, g, window = 0.05, 2.0, 1.0
    plans = np.array([straight([0, 0, 5], [1.0, 0, 0]), straight([3, 0, 5], [-1.0, 0, 0])])
    rule = make_rule(2, {"reserve_gain": g, "reserve_window": window})
    first = rule.rows(knowledge(plans[:, :, 0] - np.array([[1.0, 0, 0], [-1.0, 0, 0]]) * dt, plans, time=0.0))
    plain = make_rule(2).rows(knowledge(plans[:, :, 0] - np.array([[1.0, 0, 0], [-1.0, 0, 0]]) * dt, plans))
    np.testing.assert_array_equal(first.lower, plain.lower)  # nothing planned yet: no reserve
    landed = plans[:, :, 0] + np.array([[0.0, 0.04, 0.0], [0.0, 0.0, 0.0]])  # agent 0 lands 4 cm off its plan
    later = plans[:, :, 1:].copy()
    later = np.concatenate([later, later[:, :, -1:]], axis=2)
    second = rule.rows(knowledge(landed, later, time=dt))
    reference = make_rule(2).rows(knowledge(landed, later, time=dt))
    _, _, low = rows_of(second, 0)
    _, _, ref = rows_of(reference, 0)
    floor_lift = low - ref  # the reserve where the plan's clearance does not decide the buffer
    assert np.all(floor_lift >= -1e-12) and np.max(floor_lift) == pytest.approx(g * 0.04, abs=1e-9)
    _, _, low_j = rows_of(second, 1)
    _, _, ref_j = rows_of(reference, 1)
    np.testing.assert_allclose(low_j, ref_j, atol=1e-12)  # agent 1 landed on its plan: no reserve
    # the peak decays with the window when the agent lands on its plan again
    again = np.concatenate([later[:, :, 1:], later[:, :, -1:]], axis=2)
    third = rule.rows(knowledge(later[:, :, 0], again, time=2 * dt))
    _, _, low3 = rows_of(third, 0)
    _, _, ref3 = rows_of(make_rule(2).rows(knowledge(later[:, :, 0], again, time=2 * dt)), 0)
    assert np.max(low3 - ref3) == pytest.approx(g * 0.04 * np.exp(-dt / window), abs=1e-9)


def test_rows_are_stiffer_at_the_first_steps():
    """Each row is scaled by stiffness^(1 - f_k / margin): the same constraint, but where a problem's
    rows conflict the kernel's uniform relaxation moves the next positions least."""
    plans = np.array([np.tile([[0.0], [0.0], [5.0]], N_P), np.tile([[2.0], [0.0], [5.0]], N_P)])
    rows = make_rule(2).rows(knowledge(plans[:, :, 0], plans))
    stiffness = np.linalg.norm(rows.weights[rows.agent == 0], axis=1)
    floor = np.minimum(0.05, 0.001 * (sampled_steps(N_P, 0.2) - 1))
    np.testing.assert_allclose(stiffness, 100.0 ** (1 - floor / 0.1))
    assert stiffness[0] == pytest.approx(100.0) and np.all(np.diff(stiffness) <= 0)


def test_an_obstacle_gives_the_tangent_plane_at_the_point_nearest_the_plan():
    centre, radius = np.array([3.0, 0.0, 5.0]), 1.5
    plan = straight([0, 0.5, 5], [1.0, 0.0, 0.0])
    rule = make_rule(1, centers=centre[None], radii=np.array([radius]))
    rows = rule.rows(knowledge(plan[None, :, 0], plan[None], centers=centre[None], radii=np.array([radius])))
    steps = sampled_steps(N_P, 0.2)
    point = plan[:, steps - 1].T
    normal = (point - centre) / np.linalg.norm(point - centre, axis=1)[:, None]
    weights, _, lower = rows_of(rows, 0)
    np.testing.assert_allclose(weights, normal, atol=1e-12)
    clearance = np.linalg.norm(point - centre, axis=1) - radius
    expected = np.sum(normal * centre, axis=1) + radius + expected_buffer(clearance)
    np.testing.assert_allclose(lower, expected, atol=1e-12)
    # every point on the far side of a row's tangent plane is at least r_s from the sphere's surface
    for n, low in zip(weights, lower):
        foot = centre + (low - n @ centre) * n
        assert np.linalg.norm(foot - centre) - radius >= R_S - 1e-12


def test_far_obstacles_and_agents_whose_plans_stay_apart_give_no_rows():
    plans = np.array([straight([0, 0, 5], [1, 0, 0]), straight([0, 6, 5], [1, 0, 0])])  # parallel, 6 m apart
    rows = make_rule(2, centers=np.array([[30.0, 0, 5]]), radii=np.array([1.0])).rows(
        knowledge(plans[:, :, 0], plans, centers=np.array([[30.0, 0, 5]]), radii=np.array([1.0])))
    assert len(rows) == 0


def test_range_delivery_gives_every_agent_within_range_whatever_the_graph():
    rng = np.random.default_rng(3)
    positions = rng.uniform(-8, 8, (9, 3))
    sent = Broadcasts(positions, np.zeros(9), 1.5)
    everyone = Network.deliver_within(np.arange(9), sent, 6.0)
    for i in range(9):
        alone = Network.deliver_within(np.array([i]), sent, 6.0)
        expected = [j for j in range(9) if j != i and np.linalg.norm(positions[j] - positions[i]) <= 6.0]
        assert alone.sender.tolist() == expected
        np.testing.assert_array_equal(everyone.sender[everyone.receiver == i], alone.sender)
        np.testing.assert_array_equal(alone.position, positions[expected])
    assert np.all(np.diff(everyone.receiver) >= 0)


def test_a_thesis_case_with_range_sensing_sees_an_agent_that_is_not_its_neighbour():
    """Case 1 on a graph where agent 0 hears nobody near: with neighbours = "range" it evades agent 2."""
    from mjdmc.run import load_scenario

    positions = np.array([[0.0, 0, 5], [20.0, 0, 5], [3.0, 0, 5]])
    adjacency = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]])
    rule = avoidance_rule("case1").factory(AvoidanceConfig("case1", distance=6.0), RuleContext(3, N_P, 0.05,
                                                                                             np.zeros((0, 3)),
                                                                                             np.zeros(0)))
    sent = Broadcasts(positions, np.zeros(3), 0.0)
    free = np.repeat(positions[:, :, None], N_P, axis=2)
    by_graph = rule.rows(Knowledge(np.array([0]), 0.0, positions[:1], np.zeros((1, 3)), free[:1],
                                   Network(adjacency).deliver(np.array([0]), sent), np.zeros((0, 3)), np.zeros(0)))
    by_range = rule.rows(Knowledge(np.array([0]), 0.0, positions[:1], np.zeros((1, 3)), free[:1],
                                   Network.deliver_within(np.array([0]), sent, 10.0), np.zeros((0, 3)), np.zeros(0)))
    assert len(by_graph) == 0 and len(by_range) == 1 and by_range.upper[0] == pytest.approx(5.0 - 3.0)
    scenario = load_scenario("thesis/case1", ["avoidance.neighbours=range", "avoidance.sensing_range=8.0"])
    assert scenario.avoidance.neighbours == "range" and scenario.avoidance.sensing_range == 8.0


def _stuck_pair(gap=1.7, offset=(0.0, 0.0)):
    """Two agents hovering head-on `gap` apart along x, their plans static."""
    a, b = np.array([0.0, 0.0, 5.0]), np.array([gap, offset[0], 5.0 + offset[1]])
    plans = np.array([np.tile(a[:, None], N_P), np.tile(b[:, None], N_P)])
    return plans[:, :, 0], plans


def test_a_deadlocked_pair_turns_its_plane_about_z_and_both_pass_on_their_right():
    rule = make_rule(2, {"deadlock_time": 1.0, "deadlock_angle": 25.0, "deadlock_hold": 2.0})
    positions, plans = _stuck_pair(1.6)
    counted = []
    for step in range(55):  # the turn lasts 2 s (40 steps) from step 19
        rows = rule.rows(knowledge(positions, plans, time=0.05 * step))
        counted.append(rows.deadlocks.copy())
        wi, _, li = rows_of(rows, 0)
        wj, _, lj = rows_of(rows, 1)
        np.testing.assert_array_equal(wj, -wi)  # both agents keep one plane
        np.testing.assert_allclose(li + lj, 2 * (li - wi @ (0.5 * (positions[0] + positions[1]))), atol=1e-12)
        if step < 19:
            np.testing.assert_allclose(wi, [[-1.0, 0, 0]] * len(wi), atol=1e-12)
        elif step == 19:  # 20 steps = 1 s stuck: turned, by the largest angle (< 25 deg) the plans' 1.6 m allow
            angle = np.degrees(np.arctan2(-wi[0, 1], -wi[0, 0]))
            assert angle == pytest.approx(np.degrees(np.arccos(1.5 / 1.6)), abs=1e-6)
            midpoint = 0.5 * (positions[0] + positions[1])
            assert np.all(wi @ (positions[0] - midpoint) >= R_S - 1e-12)  # both plans keep r_s from the plane
            # along its turned plane agent 0 (facing +x, towards j) advances to -y, agent 1 (facing -x) to
            # +y: both on their right
            ahead_i, ahead_j = np.array([1.0, 0, 0]), np.array([-1.0, 0, 0])
            assert (ahead_i - (ahead_i @ wi[0]) * wi[0])[1] < 0 and (ahead_j - (ahead_j @ wj[0]) * wj[0])[1] > 0
            turned = wi.copy()
        else:
            np.testing.assert_array_equal(wi, turned)
    counts = np.array(counted)
    assert counts[:, 0].sum() == 1 and counts[:, 1].sum() == 0  # one deadlock, counted once
    assert counts[19, 0] == 1


def test_a_pair_stuck_one_above_the_other_turns_its_plane_too():
    """A plane between an agent and the one right above it (a vertical normal, which a turn about z leaves
    as it is) tilts by the largest angle the plans allow, the same plane for both."""
    rule = make_rule(2, {"deadlock_time": 1.0, "deadlock_angle": 25.0, "deadlock_hold": 2.0})
    positions, plans = _stuck_pair(0.0, (0.0, 1.6))  # agent 1 hovers 1.6 m above agent 0
    for step in range(21):
        rows = rule.rows(knowledge(positions, plans, time=0.05 * step))
        wi, _, li = rows_of(rows, 0)
        wj, _, lj = rows_of(rows, 1)
        np.testing.assert_array_equal(wj, -wi)
        if step < 19:
            np.testing.assert_allclose(wi, [[0.0, 0, -1.0]] * len(wi), atol=1e-12)
    cos = 1.5 / 1.6  # the largest angle (< 25 deg) that keeps both plans r_s from the plane
    np.testing.assert_allclose(wi, [[0.0, np.sqrt(1 - cos * cos), -cos]] * len(wi), atol=1e-12)
    midpoint = 0.5 * (positions[0] + positions[1])
    assert np.all(wi @ (positions[0] - midpoint) >= R_S - 1e-12)
    assert rows.deadlocks is not None


def test_the_turn_is_capped_by_the_angle_and_never_makes_the_plans_infeasible():
    positions, plans = _stuck_pair(3.0)
    rule = make_rule(2, {"deadlock_time": 0.0, "deadlock_angle": 25.0, "deadlock_band": 2.0})
    rows = rule.rows(knowledge(positions, plans))
    w, _, low = rows_of(rows, 0)
    assert np.degrees(np.arctan2(w[0, 1], -w[0, 0])) == pytest.approx(-25.0) or \
        np.degrees(np.arccos(-w[0, 0])) == pytest.approx(25.0)
    assert np.all(w @ (positions[0] - 0.5 * (positions[0] + positions[1])) >= R_S - 1e-12)  # r_s from the plane
    positions, plans = _stuck_pair(1.5)  # plans at exactly 2 r_s: no room to turn
    rows = make_rule(2, {"deadlock_time": 0.0}).rows(knowledge(positions, plans))
    np.testing.assert_allclose(rows_of(rows, 0)[0], [[-1.0, 0, 0]] * len(rows_of(rows, 0)[0]), atol=1e-12)


def test_moving_agents_are_not_deadlocked():
    rule = make_rule(2, {"deadlock_time": 0.5})
    plans = np.array([straight([0, 0, 5], [0, 1.0, 0]), straight([1.7, 0, 5], [0, -1.0, 0])])
    for step in range(40):
        rows = rule.rows(knowledge(plans[:, :, 0], plans, time=0.05 * step))
        assert not rows.deadlocks.any()


@pytest.mark.parametrize("age", [1, 2, 5])
def test_a_late_plan_is_read_at_the_receivers_times(age):
    """A plan stamped `age` periods ago (a delayed message, or the last one kept after losses) gives
    the rows of a fresh plan that is the same trajectory read `age` steps further on (its last point
    held past its end): both plans are compared at the same times."""
    dt, now = 0.05, 3.0
    plans = np.array([straight([0, 0, 5], [1.0, 0, 0]), straight([4, 0.3, 5], [-1.0, 0, 0])])
    late = knowledge(plans[:, :, 0], plans, time=now)
    stamps = np.where(late.inbox.sender == 1, now - age * dt, now)
    late = dataclasses.replace(late, inbox=dataclasses.replace(late.inbox, stamp=stamps))
    shifted = plans.copy()
    shifted[1] = plans[1][:, np.minimum(np.arange(N_P) + age, N_P - 1)]
    fresh = knowledge(plans[:, :, 0], shifted, time=now)
    fresh = dataclasses.replace(fresh, inbox=dataclasses.replace(fresh.inbox, position=late.inbox.position))
    got, expected = make_rule(2).rows(late), make_rule(2).rows(fresh)
    mine = got.agent == 0
    np.testing.assert_array_equal(got.weights[mine], expected.weights[expected.agent == 0])
    np.testing.assert_array_equal(got.lower[mine], expected.lower[expected.agent == 0])
    # and it is not what reading the late plan as if it were fresh gives
    stale = make_rule(2).rows(knowledge(plans[:, :, 0], plans, time=now))
    assert not np.allclose(stale.lower[stale.agent == 0], got.lower[mine])


def _replanned(step, dt=0.05):
    """(2, 3, n_p) the two agents' plans at control period `step`: head-on, each replanned every period
    (its plan turns by a little more each period, not only shifted along)."""
    bend = 0.02 * step
    return np.array([straight([0.05 * step, 0, 5], [1.0, bend, 0]), straight([4 - 0.05 * step, 0.3, 5],
                                                                             [-1.0, -bend, 0.1 * bend])])


def _delayed_knowledge(step, age, dt=0.05):
    """What both agents know at period `step` when each holds the other's message of period step - age."""
    now, plans = step * dt, _replanned(step)
    old = _replanned(step - age)
    sent = Broadcasts(old[:, :, 0], np.zeros(2), now - age * dt, prediction=old)
    inbox = Network.deliver_within(np.arange(2), sent, 10.0)
    return Knowledge(np.arange(2), now, plans[:, :, 0], np.zeros((2, 3)), plans, inbox, np.zeros((0, 3)),
                     np.zeros(0), plans)


@pytest.mark.parametrize("age", [1, 2, 4])
def test_a_pair_that_holds_each_others_late_plans_poses_one_plane(age):
    """Each agent pairs the neighbour's plan sent `age` periods ago with its own plan sent then, both
    read at this step's times: the two halves lie on the plane between those two plans (computed here
    from the plans themselves), so the pair keeps 2 b apart as with fresh messages.  With
    `sync_periods = 0` (each agent's current plan against the neighbour's late one) they do not."""
    rule, unsynced = make_rule(2), make_rule(2, {"sync_periods": 0})
    for step in range(age + 3):
        rows, other = rule.rows(_delayed_knowledge(step, age)), unsynced.rows(_delayed_knowledge(step, age))
    steps = sampled_steps(N_P, 0.2)
    sent = _replanned(step - age)
    read = np.minimum(steps - 1 + age, N_P - 1)
    gap = (sent[0] - sent[1])[:, read].T
    normal = gap / np.linalg.norm(gap, axis=1)[:, None]
    midpoint = 0.5 * (sent[0] + sent[1])[:, read].T
    wi, ki, li = rows_of(rows, 0)
    wj, kj, lj = rows_of(rows, 1)
    np.testing.assert_array_equal(ki, steps)
    np.testing.assert_allclose(wi, normal, atol=1e-12)
    np.testing.assert_allclose(wj, -normal, atol=1e-12)
    bi, bj = li - np.sum(wi * midpoint, axis=1), lj - np.sum(wj * midpoint, axis=1)
    np.testing.assert_allclose(bi, bj, atol=1e-12)  # the same buffer on either side of one plane
    assert np.all(bi >= R_S - 1e-12)
    ui, _, _ = rows_of(other, 0)
    uj, _, _ = rows_of(other, 1)
    assert not np.allclose(ui, -uj, atol=1e-6)  # the unsynced halves are two different planes


def test_a_plan_older_than_the_history_is_paired_with_the_current_plan():
    """A message `sync_periods` or more periods old (a sender silent that long) meets the receiver's
    current plan, as with `sync_periods = 0`."""
    synced, unsynced = make_rule(2, {"sync_periods": 3}), make_rule(2, {"sync_periods": 0})
    for step in range(8):
        rows, other = synced.rows(_delayed_knowledge(step, 3)), unsynced.rows(_delayed_knowledge(step, 3))
    for field in ("weights", "first", "lower"):
        np.testing.assert_array_equal(getattr(rows, field), getattr(other, field), err_msg=field)
    closer = make_rule(2, {"sync_periods": 4})
    for step in range(8):
        paired = closer.rows(_delayed_knowledge(step, 3))
    assert not np.array_equal(paired.lower, other.lower)


def test_each_agent_gets_the_same_rows_alone_as_in_the_team():
    rng = np.random.default_rng(7)
    n = 6
    centers, radii = np.array([[0.0, 0.0, 5.0]]), np.array([1.0])
    team, alone = make_rule(n, centers=centers, radii=radii), make_rule(n, centers=centers, radii=radii)
    for step in range(30):
        positions = rng.uniform(-3, 3, (n, 3)) + [0, 0, 5]
        plans = positions[:, :, None] + np.cumsum(rng.normal(0, 0.05, (n, 3, N_P)), axis=2)
        together = team.rows(knowledge(positions, plans, centers=centers, radii=radii, time=0.05 * step))
        for i in range(n):
            own = alone.rows(knowledge(positions, plans, agents=[i], centers=centers, radii=radii,
                                       time=0.05 * step))
            mine = together.agent == i
            for field in ("weights", "first", "last", "lower", "upper"):
                np.testing.assert_array_equal(getattr(own, field), getattr(together, field)[mine], err_msg=field)
            assert own.deadlocks[0] == together.deadlocks[i]


@pytest.mark.parametrize("params, message", [
    ({"stepz": 3}, r"avoidance.params.stepz: unknown key"),
    ({"steps": -1}, r"avoidance.params.steps: expected an integer >= 0"),
    ({"margin": -0.1}, r"avoidance.params.margin: expected a number in \[0, 10000\], got -0.1"),
    ({"reserve_gain": 1e300}, r"avoidance.params.reserve_gain: expected a number in \[0, 10000\], got 1e\+300"),
    ({"reserve": float("nan")}, r"avoidance.params.reserve: expected a number in \[0, 10000\], got nan"),
    ({"deadlock_angle": 90}, r"avoidance.params.deadlock_angle: expected degrees in \[0, 90\)"),
    ({"conflict": "far"}, r"avoidance.params.conflict: expected a number in \[0, 10000\]"),
    ({"drift_steps": 1.5}, r"avoidance.params.drift_steps: expected an integer >= 0"),
    ({"drift_window": -1}, r"avoidance.params.drift_window: expected a number in \[0, 10000\]"),
    ({"sync_periods": 2.5}, r"avoidance.params.sync_periods: expected an integer >= 0"),
    ({"sync_periods": -1}, r"avoidance.params.sync_periods: expected an integer >= 0"),
])
def test_bad_parameters_name_the_key(params, message):
    with pytest.raises(ConfigError, match=message):
        AvoidanceConfig("separating", params=params).validate(2)


@pytest.mark.parametrize("override, message", [
    ("avoidance.neighbours=all", r"avoidance.neighbours: expected one of \['graph', 'range'\]"),
    ("avoidance.sensing_range=1.0", r"avoidance.sensing_range: expected a number of metres > 2 r_s"),
    ("control.tilt_limit=2.0", r"control.tilt_limit: expected a number of radians in \(0, pi/2\)"),
    ("formation.shape=goals", r"formation.goals: expected 4 points \[x, y, z\]"),
    ("formation.goals=[[0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 0, 1, 3]]",
     r"formation.goals: expected a list of \[x, y, z\] points"),
    ("formation.lead=0", r"formation.lead: expected a positive number of metres"),
])
def test_bad_scenario_keys_are_one_line_errors(override, message):
    from mjdmc.run import load_scenario

    with pytest.raises(ConfigError, match=message) as err:
        load_scenario("thesis/case2", [override])
    assert "\n" not in str(err.value)


def test_the_drift_moves_an_agents_own_rows_by_where_it_keeps_landing_off_its_plan():
    """params.drift_steps K: the rows hold on y_hat(k) + min(k, K) d, d a moving average (time constant
    drift_window) of where the agent lands against its plan per step: each row's lower bound drops by
    n . d min(k, K); no drift before the first plan, none for an agent that lands on its plan."""
    dt, K, window = 0.05, 10, 0.5
    plans = np.array([straight([0, 0, 5], [1.0, 0, 0]), straight([3, 0, 5], [-1.0, 0, 0])])
    start = plans[:, :, 0] - np.array([[1.0, 0, 0], [-1.0, 0, 0]]) * dt
    rule = make_rule(2, {"drift_steps": K, "drift_window": window})
    np.testing.assert_array_equal(rule.rows(knowledge(start, plans, time=0.0)).lower,
                                  make_rule(2).rows(knowledge(start, plans)).lower)  # nothing planned yet
    off = np.array([0.03, 0.0, 0.0])  # agent 0 lands 3 cm further along +x (towards agent 1) than planned
    landed = plans[:, :, 0] + np.array([off, [0.0, 0.0, 0.0]])
    later = np.concatenate([plans[:, :, 1:], plans[:, :, -1:]], axis=2)
    drifting = rule.rows(knowledge(landed, later, time=dt))
    reference = make_rule(2).rows(knowledge(landed, later, time=dt))
    normal, steps, low = rows_of(drifting, 0)
    _, _, ref = rows_of(reference, 0)
    d = (1 - np.exp(-dt / window)) * off
    np.testing.assert_allclose(low, ref - (normal @ d) * np.minimum(steps, K), atol=1e-12)
    assert np.all(low > ref)  # it drifts towards the plane: its rows ask for more room
    _, _, low_j = rows_of(drifting, 1)
    _, _, ref_j = rows_of(reference, 1)
    np.testing.assert_allclose(low_j, ref_j, atol=1e-12)  # agent 1 landed on its plan


def test_the_stamped_history_holds_the_last_periods_values_and_pairs_late_messages_by_hand():
    """A ring of 3 periods of 0.1 s for 2 agents: after periods 4, 5, 6 are recorded (agent 1 missing 5), at
    period 6 messages 1 and 2 periods old meet the value kept for their stamp; a message of now, one 3
    periods old (out of the ring, also while its value is still in its slot) and one whose period agent 1
    did not record are not late.  With 0 periods nothing is kept and no message is late."""
    from mjdmc.control.avoidance.stamped import StampedHistory

    history = StampedHistory(2, 3, 0.1, (1,))
    history.record(4, np.array([0, 1]), np.array([[40.0], [41.0]]))
    history.record(5, np.array([0]), np.array([[50.0]]))
    history.record(6, np.array([0, 1]), np.array([[60.0], [61.0]]))
    agent = np.array([0, 0, 0, 0, 1, 1])
    stamps = np.array([0.6, 0.5, 0.4, 0.3, 0.5, 0.4])  # ages 0, 1, 2, 3, 1, 2 periods at t = 0.6 s
    late, slot, age = history.held(agent, stamps, 0.6, 6)
    assert late.tolist() == [1, 2, 5] and age.tolist() == [1, 2, 2]
    assert history.values[slot, agent[late], 0].tolist() == [50.0, 40.0, 41.0]
    stale = StampedHistory(1, 3, 0.1, (1,))  # period 3 still in its slot at period 6 (6 not recorded yet)
    stale.record(3, np.array([0]), np.array([[30.0]]))
    assert [len(part) for part in stale.held(np.array([0]), np.array([0.3]), 0.6, 6)] == [0, 0, 0]
    empty = StampedHistory(2, 0, 0.1, (1,))
    empty.record(6, np.array([0, 1]), np.array([[60.0], [61.0]]))
    for part in empty.held(agent, stamps, 0.6, 6):
        assert part.shape == (0,) and part.dtype == np.int64
