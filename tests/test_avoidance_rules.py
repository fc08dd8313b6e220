"""The constraint rules of Chapter 5 (Tables 5.1, 5.2; (5.11)-(5.14)), without physics."""

import numpy as np
import pytest

from mjdmc.control.avoidance import AvoidanceConfig, Knowledge, OutputRows, RuleContext, avoidance_rule
from mjdmc.control.avoidance.table_5_1 import shape_bounds
from mjdmc.control.dmc.problems import move_problems, row_capacity
from mjdmc.control.messages import Inbox
from mjdmc.errors import ConfigError

INF = np.inf


class AgentAvoidance:
    """One agent (index `index` of a team of `n` = 2) seen through a thesis rule: bounds (3,) per axis."""

    def __init__(self, config, index, n_p, centers=None, radii=None, n=2):
        self.index, self.n_p = index, n_p
        self.centers = np.zeros((0, 3)) if centers is None else np.asarray(centers, float)
        self.radii = np.zeros(0) if radii is None else np.asarray(radii, float)
        config.validate(n)
        self.rule = avoidance_rule(config.method).factory(config, RuleContext(n, n_p, 0.05, self.centers, self.radii))
        self.active = np.zeros(3, dtype=bool)

    def bounds(self, position, free, neighbours):
        """(lower, upper), each (3, n_p): what the rule's rows bound on x, y, z over the horizon."""
        neighbours = np.asarray(neighbours, float).reshape(-1, 3)
        e = len(neighbours)
        inbox = Inbox(np.zeros(e, dtype=int), np.arange(e) + 100, neighbours, np.zeros(e), np.zeros(e))
        rows = self.rule.rows(Knowledge(np.array([self.index]), 0.0, np.asarray(position, float)[None],
                                        np.zeros((1, 3)), np.asarray(free, float)[None], inbox, self.centers,
                                        self.radii))
        lower, upper = np.full((3, self.n_p), -INF), np.full((3, self.n_p), INF)
        for w, first, last, lo, hi in zip(rows.weights, rows.first, rows.last, rows.lower, rows.upper):
            assert np.count_nonzero(w) == 1 and w.max() == 1.0  # the thesis' rules bound one axis each
            a = int(np.argmax(w))
            lower[a, first - 1:last] = np.maximum(lower[a, first - 1:last], lo)
            upper[a, first - 1:last] = np.minimum(upper[a, first - 1:last], hi)
        self.active = np.isfinite(lower).any(axis=1) | np.isfinite(upper).any(axis=1)
        return lower, upper


def case(k, **kw):
    return AvoidanceConfig(method=f"case{k}", **kw)


@pytest.mark.parametrize("shape, s1, s2, xy, z", [
    ("a", 1.0, 2.0, (-INF, 1.0), (0.0, 1.0)),
    ("b", 2.0, 1.0, (2.0, INF), (2.0, INF)),
    ("c", -1.0, 2.0, (-INF, -1.0), (0.0, INF)),
    ("d", 1.0, -2.0, (1.0, INF), (1.0, INF)),
    ("e", -2.0, -1.0, (-INF, -2.0), (0.0, INF)),
    ("f", -1.0, -2.0, (-1.0, INF), (0.0, INF)),
    ("g", 1.0, 1.0, (-INF, 1.0), (0.0, 1.0)),
    ("h", -1.0, -1.0, (-INF, -1.0), (0.0, INF)),  # the table's x_min = +inf read as -inf
])
def test_table_5_1(shape, s1, s2, xy, z):
    assert shape_bounds(s1, s2, vertical=False) == xy
    assert shape_bounds(s1, s2, vertical=True) == z


def _free(start, velocity, n=180, dt=0.05):
    t = np.arange(1, n + 1) * dt
    return np.asarray(start)[:, None] + np.asarray(velocity)[:, None] * t


def test_case_1_caps_z_by_the_evasive_value():
    av = AgentAvoidance(case(1, distance=6.0), 0, 180)
    pos = np.array([0.0, 0.0, 10.0])
    lower, upper = av.bounds(pos, _free(pos, [0, 0, 0]), np.array([[4.0, 0.0, 10.0], [20.0, 0, 0]]))
    np.testing.assert_allclose(upper[2], 10.0 - (6.0 - 4.0))  # (5.11)-(5.12)
    assert np.all(np.isinf(upper[:2])) and np.all(np.isinf(lower))
    far = AgentAvoidance(case(1, distance=6.0), 0, 180)
    lower, upper = far.bounds(pos, _free(pos, [0, 0, 0]), np.array([[7.0, 0.0, 10.0]]))
    assert np.all(np.isinf(upper)) and not far.active.any()
    floored = AgentAvoidance(case(1, distance=6.0, evasion_floor=1.0), 0, 180)
    _, upper = floored.bounds(np.zeros(3), _free(np.zeros(3), [0, 0, 0]), np.array([[3.0, 0.0, 0.0]]))
    np.testing.assert_allclose(upper[2], 1.0)


def test_case_2_constrains_only_the_predetermined_axis_at_the_first_conflict():
    av = AgentAvoidance(case(2, distance=7.0, directions=("x", "z")), 0, 180)
    pos = np.array([0.0, 0.0, 15.0])
    free = _free(pos, [1.0, 0, 0])  # heading +x towards a neighbour at x = 12
    lower, upper = av.bounds(pos, free, np.array([[12.0, 0.0, 15.0]]))
    k1 = np.flatnonzero(np.abs(free[0] - 12.0) <= 7.0)[0]
    np.testing.assert_allclose(upper[0], free[0, k1])  # rising prediction: x_max = sigma_1 (5.3)
    assert np.all(np.isinf(upper[1:])) and np.all(np.isinf(lower))


def test_case_3_holds_x_y_on_the_side_of_motion_and_evades_in_z():
    up = AgentAvoidance(case(3, distance=5.0, evasion=(1, -1)), 0, 180)
    down = AgentAvoidance(case(3, distance=5.0, evasion=(1, -1)), 1, 180)
    for av in (up, down):
        av.bounds(np.array([1.0, 2.0, 10.0]), _free([1.0, 2.0, 10.0], [0, 0, 0]), np.zeros((0, 3)))
    pos = np.array([1.5, 1.0, 10.0])  # moved +x and -y since the last step (Table 5.2)
    nb = np.array([[4.5, 1.0, 10.0]])  # 3 m away, r_a = 5: z_e = 2
    lower, upper = up.bounds(pos, _free(pos, [0, 0, 0]), nb)
    assert upper[0, 0] == 1.5 and lower[0, 0] == -INF
    assert lower[1, 0] == 1.0 and upper[1, 0] == INF
    assert lower[2, 0] == 12.0 and upper[2, 0] == INF  # (5.13)
    lower, upper = down.bounds(pos, _free(pos, [0, 0, 0]), nb)
    assert upper[2, 0] == 8.0 and lower[2, 0] == 0.0  # (5.14) with z_min = 0


def test_case_4_measures_to_the_sphere_surface_on_all_axes():
    centre, radius = np.array([[10.0, 0.0, 15.0]]), np.array([3.0])
    av = AgentAvoidance(case(4, distance=3.0), 0, 180, centre, radius)
    pos = np.array([0.0, 0.0, 15.0])
    free = _free(pos, [1.0, 0.0, 0.1])
    lower, upper = av.bounds(pos, free, np.zeros((0, 3)))
    clearance = np.linalg.norm(free.T - centre, axis=1) - 3.0
    k1 = np.flatnonzero(clearance <= 3.0)[0]
    assert upper[0, 0] == pytest.approx(free[0, k1]) and upper[2, 0] == pytest.approx(free[2, k1])
    assert av.active[[0, 2]].all()
    side = AgentAvoidance(case(4, distance=3.0, rule="side"), 0, 180, centre, radius)
    lower, upper = side.bounds(pos, free, np.zeros((0, 3)))
    assert upper[0, 0] == pytest.approx(free[0, k1])  # west of the centre: no closer in +x
    assert lower[2, 0] == pytest.approx(free[2, 0])  # above the centre: no lower than now


def _one_agent_problems(rows, G, free):
    H = np.array([g.T @ g + np.eye(2) for g in G])
    return move_problems(G, H, np.zeros((1, 4, G.shape[1])), free[None], -np.ones((1, 4)), np.ones((1, 4)), rows)


def test_output_rows_are_5_4_and_5_5():
    """x_min <= free + G du <= x_max over the rows' steps becomes x_min - free <= G du <= x_max - free."""
    G1 = np.tril(np.ones((4, 2)))
    G = np.stack([G1, 2 * G1, 3 * G1, G1])
    free = np.array([[0.0, 1.0, 2.0, 3.0]] * 4)
    rows = OutputRows(np.array([0, 0]), np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]]), np.array([1, 3]),
                      np.array([4, 4]), np.array([-INF, 0.5]), np.array([2.5, INF]))
    groups = _one_agent_problems(rows, G, free)
    constrained = [g for g in groups if g.batch.rows is not None]
    assert len(constrained) == 1 and constrained[0].slot.tolist() == [1]  # y only
    batch = constrained[0].batch
    np.testing.assert_array_equal(batch.rows.matrix[0], G[1])
    for du in (np.array([0.2, -0.1]), np.array([1.0, 0.0]), np.array([-1.0, 0.0]), np.array([-0.3, 0.1])):
        pred = free[1] + G[1] @ du
        expected = np.all(pred <= 2.5) and np.all(pred[2:] >= 0.5)
        inside = np.all((G[1] @ du <= batch.rows.high[0]) & (G[1] @ du >= batch.rows.low[0]))
        assert bool(inside) == expected


def test_one_step_rows_bound_their_own_step_as_a_loop_over_them_would():
    """Rows with first == last (a moving sphere's per-step bounds), many per step, against a brute-force
    x_min(k) = max of the lower bounds of the rows at step k (x_max the min of the upper)."""
    rng = np.random.default_rng(3)
    n_p = 6
    G1 = np.tril(np.ones((n_p, 2)))
    G = np.stack([G1, 2 * G1, 3 * G1, G1])
    free = np.zeros((4, n_p))
    R = 40
    axis = rng.integers(0, 3, R)
    weights = np.zeros((R, 3))
    weights[np.arange(R), axis] = rng.choice([-2.0, 1.0, 3.0], R)
    step = rng.integers(1, n_p + 1, R)
    lower, upper = rng.normal(-2, 1, R), rng.normal(2, 1, R)
    rows = OutputRows(np.zeros(R, dtype=int), weights, step, step, lower, upper)
    expected_lo, expected_hi = np.full((3, n_p), -INF), np.full((3, n_p), INF)
    for r in range(R):
        w = weights[r, axis[r]]
        lo, hi = (lower[r] / w, upper[r] / w) if w > 0 else (upper[r] / w, lower[r] / w)
        expected_lo[axis[r], step[r] - 1] = max(expected_lo[axis[r], step[r] - 1], lo)
        expected_hi[axis[r], step[r] - 1] = min(expected_hi[axis[r], step[r] - 1], hi)
    for group in _one_agent_problems(rows, G, free):
        if group.batch.rows is None:
            continue
        for p, a in enumerate(group.slot):
            np.testing.assert_array_equal(group.batch.rows.low[p], expected_lo[a])
            np.testing.assert_array_equal(group.batch.rows.high[p], expected_hi[a])


def test_a_row_that_couples_axes_makes_one_problem_over_x_y_z():
    """w . y_hat(k) = w . (free(k) + G(k) du): one problem over the stacked moves (du_x, du_y, du_z)."""
    rng = np.random.default_rng(0)
    G = np.stack([np.tril(rng.uniform(0.1, 1.0, (5, 2))) for _ in range(4)])
    free = rng.normal(size=(4, 5))
    w = np.array([0.6, -0.8, 0.0])
    rows = OutputRows(np.array([0]), w[None], np.array([2]), np.array([4]), np.array([-1.0]), np.array([0.5]))
    groups = _one_agent_problems(rows, G, free)
    coupled = [g for g in groups if g.coupled]
    assert len(coupled) == 1 and coupled[0].batch.n == 6
    rest = sorted(s for g in groups if not g.coupled for s in g.slot.tolist())
    assert rest == [3]  # psi alone
    batch = coupled[0].batch
    du = rng.normal(size=(3, 2))
    predicted = np.array([free[a] + G[a] @ du[a] for a in range(3)])  # (3, 5)
    value = w @ predicted[:, 1:4]
    np.testing.assert_allclose(batch.rows.matrix[0, :3] @ du.reshape(-1), value - w @ free[:3, 1:4], atol=1e-12)
    np.testing.assert_allclose(batch.rows.low[0, :3], -1.0 - w @ free[:3, 1:4])
    np.testing.assert_allclose(batch.rows.high[0, :3], 0.5 - w @ free[:3, 1:4])
    # the rest pads the problem to its row capacity with inactive rows (zero, -inf, +inf)
    assert batch.rows.matrix.shape[1] == row_capacity(3)
    assert not batch.rows.matrix[0, 3:].any()
    assert np.all(batch.rows.low[0, 3:] == -INF) and np.all(batch.rows.high[0, 3:] == INF)


@pytest.mark.parametrize("config, message", [
    (AvoidanceConfig("case5"), r"avoidance.method: expected one of the registered avoidance rules \['none', 'bvc', 'case1'"),
    (case(2, distance=1.0), r"avoidance.distance: expected r_a > 2 r_s = 1.5, got 1.0"),
    (case(2, directions=("x", "w")), "avoidance.directions: expected each of"),
    (case(3, distance=5.0, evasion=(1, 0)), r"avoidance.evasion: expected \+1 or -1, got 0"),
    (case(4, distance=3.0, rule="any"), "avoidance.rule"),
])
def test_bad_avoidance_configuration(config, message):
    with pytest.raises(ConfigError, match=message):
        config.validate(2)


@pytest.mark.parametrize("config, message", [
    (case(3, distance=5.0), r"^avoidance.evasion: expected one of \+1/-1 per agent \(2\), got none$"),
    (case(3, distance=5.0, evasion=(1,)), r"^avoidance.evasion: expected one of \+1/-1 per agent \(2\), got 1$"),
    (case(2, distance=5.0), r"^avoidance.directions: expected one direction per agent \(2\), got none$"),
    (case(2, distance=5.0, directions=("x", "y", "z")), r"per agent \(2\), got 3$"),
    (case(3, distance=5.0, evasion=(1, -1), evasion_floor=-1.0),
     r"^avoidance.evasion_floor: expected a number of metres >= 0, got -1.0$"),
    (case(1, distance=5.0, evasion_floor=float("nan")), r"^avoidance.evasion_floor: expected a number of metres >= 0"),
])
def test_missing_or_short_rule_parameters_are_one_line_naming_the_key(config, message):
    with pytest.raises(ConfigError, match=message):
        config.validate(2)


def test_case_1_ground_row_adds_z_min_0_only_with_a_neighbour_in_range():
    av = AgentAvoidance(case(1, distance=6.0, ground_row=True), 0, 180)
    pos = np.array([0.0, 0.0, 10.0])
    lower, upper = av.bounds(pos, _free(pos, [0, 0, 0]), np.array([[4.0, 0.0, 10.0]]))
    assert np.all(lower[2] == 0.0) and np.all(upper[2] == 8.0)
    assert np.all(np.isinf(lower[:2])) and np.all(np.isinf(upper[:2]))
    lower, upper = av.bounds(pos, _free(pos, [0, 0, 0]), np.array([[7.0, 0.0, 10.0]]))
    assert not av.active.any()


def test_case_1_with_evasion_signs_lifts_the_up_agents_and_caps_the_down_agents():
    """Ours: with `avoidance.evasion`, a +1 agent within r_a of a neighbour takes z_min = z_i + z_e (5.13)
    and no cap; a -1 agent the thesis' cap (5.12), floored, with the ground row's z_min = 0."""
    config = case(1, distance=6.0, evasion=(1, -1), evasion_floor=7.5, ground_row=True)
    up, down = AgentAvoidance(config, 0, 180), AgentAvoidance(config, 1, 180)
    pos, nb = np.array([0.0, 0.0, 10.0]), np.array([[3.0, 0.0, 10.0]])  # r = 3 m: z_e = 3
    lower, upper = up.bounds(pos, _free(pos, [0, 0, 0]), nb)
    assert np.all(lower[2] == 13.0) and np.all(upper[2] == INF)
    assert np.all(np.isinf(lower[:2])) and np.all(np.isinf(upper[:2]))
    lower, upper = down.bounds(pos, _free(pos, [0, 0, 0]), nb)
    assert np.all(upper[2] == 7.5) and np.all(lower[2] == 0.0)  # 10 - 3 = 7 m, floored to 7.5 m
    lower, upper = up.bounds(pos, _free(pos, [0, 0, 0]), np.array([[7.0, 0.0, 10.0]]))
    assert not up.active.any()
    # without the signs every agent takes the cap, as the thesis' Case 1
    lower, upper = AgentAvoidance(case(1, distance=6.0), 0, 180).bounds(pos, _free(pos, [0, 0, 0]), nb)
    assert np.all(upper[2] == 7.0) and np.all(np.isinf(lower[2]))


def test_case_1_needs_no_evasion_signs():
    case(1, distance=6.0).validate(2)  # the thesis' Case 1: every agent evades down
    case(1, distance=6.0, evasion=(-1, 1)).validate(2)


@pytest.mark.parametrize("evasion, message", [
    ((1, 0), r"^avoidance.evasion: expected \+1 or -1, got 0$"),
    ((1,), r"^avoidance.evasion: expected one of \+1/-1 per agent \(2\), got 1$"),
])
def test_case_1_evasion_signs_are_checked_as_case_3s(evasion, message):
    with pytest.raises(ConfigError, match=message):
        case(1, distance=6.0, evasion=evasion).validate(2)


def test_case_3_bounds_no_axis_without_motion_and_floors_its_z_cap():
    """Table 5.2: at the first step (no previous position) and on an axis the agent did not move along,
    x and y are free; evasion_floor caps (5.14) from below."""
    down = AgentAvoidance(case(3, distance=5.0, evasion=(1, -1), evasion_floor=9.0), 1, 180)
    pos = np.array([1.5, 1.0, 10.0])
    nb = np.array([[4.5, 1.0, 10.0]])  # 3 m away: z_e = 2, so (5.14) gives 8 m, floored to 9 m
    lower, upper = down.bounds(pos, _free(pos, [0, 0, 0]), nb)
    assert np.all(np.isinf(lower[:2])) and np.all(np.isinf(upper[:2]))
    assert upper[2, 0] == 9.0 and lower[2, 0] == 0.0
    moved = pos + [0.0, 0.5, 0.0]  # along +y only: x stays free, y is capped
    lower, upper = down.bounds(moved, _free(moved, [0, 0, 0]), nb)
    assert np.all(np.isinf(lower[0])) and np.all(np.isinf(upper[0]))
    assert np.all(upper[1] == 1.5) and np.all(np.isinf(lower[1]))


def test_a_rule_is_built_knowing_the_static_spheres_and_steps_knowing_the_moving_ones_within_range():
    """Case 4's two spheres and a third moving one (1 m radius) 12.5 m from agent 1's start, the sensing
    range 12 m: the rule is built with the two static spheres (`RuleContext`), and at its first step agent 1
    knows the moving sphere (11.5 m from its surface) while agents 2 and 3, over 12.5 m from its surface, do
    not (their centres' distances minus the radius)."""
    from mjdmc.control.avoidance import register_avoidance_rule
    from mjdmc.control.multiagent.team import build_team
    from mjdmc.plant.quad import load_quad_params
    from mjdmc.plant.state import AgentStates
    from mjdmc.run import load_scenario

    seen = {}

    class Recorder:
        wants_predictions = False

        def __init__(self, config, context):
            seen["context"] = context

        def rows(self, knowledge):
            seen["moving"] = knowledge.moving
            none = np.zeros(0, dtype=int)
            return OutputRows(none, np.zeros((0, 3)), none, none, np.zeros(0), np.zeros(0))

    register_avoidance_rule("recorder", Recorder, replace=True)
    s = load_scenario("thesis/case4", ["avoidance.method=recorder"])
    assert s.avoidance.sensing_range == 12.0
    starts = np.array(s.starts)
    static = np.array([o.center for o in s.obstacles])
    centers = np.vstack([static, starts[0, :3] + [0.0, 12.5, 0.0]])
    radii = np.array([2.0, 3.0, 1.0])
    velocities = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    team = build_team(starts, np.array(s.adjacency), s.formation, s.control, load_quad_params(), s.avoidance,
                      centers, radii, velocities)
    np.testing.assert_array_equal(seen["context"].obstacle_centers, static)
    np.testing.assert_array_equal(seen["context"].obstacle_radii, [2.0, 3.0])
    z = np.zeros((3, 3))
    team.compute(0.0, AgentStates(position=starts[:, :3], velocity=z, euler=z.copy(), euler_rates=z.copy(),
                                  body_rates=z.copy()))
    surface = np.linalg.norm(starts[:, :3] - centers[2], axis=1) - 1.0
    assert surface[0] == pytest.approx(11.5) and np.all(surface[1:] > 12.5)
    assert seen["moving"].known[:, 0].tolist() == [True, False, False]
