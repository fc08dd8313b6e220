"""The field's baselines (ORCA, barrier certificates, buffered Voronoi cells): each method's geometry against
its paper's, computed here independently; their parameters' checks; one short MuJoCo flight each."""

import dataclasses

import numpy as np
import pytest

from mjdmc import load_scenario, simulate
from mjdmc.control.avoidance import AvoidanceConfig, Knowledge, RuleContext, avoidance_rule
from mjdmc.control.avoidance.baselines.cbf import barrier_certificates
from mjdmc.control.avoidance.baselines.orca import orca_half_spaces
from mjdmc.control.messages import Inbox
from mjdmc.errors import ConfigError

DT = 0.05  # [s] the control period of the rules below
R_S = 0.75  # [m]


def rule(method: str, n_agents: int = 2, centers=(), radii=(), **params):
    config = AvoidanceConfig(method=method, safety_radius=R_S, params=params)
    config.validate(n_agents)
    context = RuleContext(n_agents, 180, DT, np.asarray(centers, float).reshape(-1, 3), np.asarray(radii, float))
    return avoidance_rule(method).factory(config, context)


def knowledge(time: float, positions, velocities=None, centers=(), radii=()) -> Knowledge:
    """What every one of N agents knows at `time`: its own position and every other agent's message, sent now."""
    p = np.asarray(positions, float)
    n = len(p)
    receiver, sender = np.nonzero(~np.eye(n, dtype=bool))
    inbox = Inbox(receiver, sender, p[sender], np.zeros(len(sender)), np.full(len(sender), time))
    v = np.zeros_like(p) if velocities is None else np.asarray(velocities, float)
    return Knowledge(np.arange(n), time, p, v, np.repeat(p[:, :, None], 180, axis=2), inbox,
                     np.asarray(centers, float).reshape(-1, 3), np.asarray(radii, float))


def fly_pair(r, start, velocity, steps: int = 2, **kw):
    """The rule's rows after `steps` control periods of two agents at constant velocities (the rule's finite
    differences need two messages); returns the last step's rows and positions."""
    start, velocity = np.asarray(start, float), np.asarray(velocity, float)
    for k in range(steps):
        positions = start + velocity * k * DT
        rows = r.rows(knowledge(k * DT, positions, velocity, **kw))
    return rows, positions


# -- ORCA ------------------------------------------------------------------------------------------------------------

def closest_on_cone(v, p, R, tau):
    """The point of the boundary of the truncated velocity obstacle {w : t w in B(p, R), t <= tau} closest to v,
    by brute force: points on the cone's generators (every azimuth about p, beyond the tangent points of the
    cut-off sphere) and on the cut-off sphere's near cap; the closest of them."""
    d = np.linalg.norm(p)
    axis = p / d
    beta = np.arcsin(R / d)
    e1 = np.cross(axis, [0.0, 0.0, 1.0])
    e1 = e1 / np.linalg.norm(e1) if np.linalg.norm(e1) > 1e-9 else np.array([1.0, 0.0, 0.0])
    e2 = np.cross(axis, e1)
    phi = np.linspace(0, 2 * np.pi, 1441)
    sides = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2  # (Φ, 3) unit vectors across the axis
    generator = np.cos(beta) * axis + np.sin(beta) * sides  # (Φ, 3)
    reach = (d / tau) * np.cos(beta)  # the generators start at the tangent points of the cut-off sphere
    along = np.maximum(generator @ v, reach)
    cone = along[:, None] * generator
    center, radius = p / tau, R / tau
    theta = np.linspace(0, np.pi / 2 - beta, 2001)  # the cap seen from the origin's side
    cap = center - radius * (np.cos(theta)[None, :, None] * axis + np.sin(theta)[None, :, None] * sides[:, None])
    points = np.concatenate([cone, cap.reshape(-1, 3)])
    return points[np.argmin(np.linalg.norm(points - v, axis=1))]


def test_orca_head_on_half_planes_by_hand():
    """Two agents 4 m apart flying at each other at 1 m/s: relative velocity 2 m/s along the axis, inside the
    cone of half-angle asin(R / d); ORCA's u is the shortest way out of the cone, |v| sin(beta) along the
    cone's normal (the boundary point the rule takes on the axis: in the horizontal plane, on the side z x p)."""
    d, R, tau = 4.0, 2 * R_S + 0.2, 3.0
    sin = R / d
    cos = np.sqrt(1 - sin ** 2)
    n, u = orca_half_spaces(np.array([[d, 0, 0], [-d, 0, 0]]), np.array([[2.0, 0, 0], [-2.0, 0, 0]]),
                            np.array([R, R]), tau, DT)
    normal = np.array([-sin, cos, 0.0])
    np.testing.assert_allclose(n[0], normal, atol=1e-12)
    np.testing.assert_allclose(u[0], 2.0 * sin * normal, atol=1e-12)
    np.testing.assert_allclose(n[1], -normal, atol=1e-12)  # the other agent's is the mirror: they pass
    np.testing.assert_allclose(u[1], -u[0], atol=1e-12)
    # the rule: each agent's row is n . (y_hat(K) - p) >= K delta n . (v_i + u / 2), half of u each
    r = rule("orca", margin=0.2, time_horizon=tau, window=5)
    rows, positions = fly_pair(r, [[0, 0, 2], [d + 2 * DT, 0, 2]], [[1.0, 0, 0], [-1.0, 0, 0]])
    assert list(rows.first) == [5, 5] and list(rows.last) == [5, 5]
    np.testing.assert_allclose(rows.weights[0], normal, atol=1e-9)
    point = np.array([1.0, 0, 0]) + 0.5 * 2.0 * sin * normal
    np.testing.assert_allclose(rows.lower[0], normal @ positions[0] + 5 * DT * normal @ point, atol=1e-9)
    np.testing.assert_allclose(rows.weights[1], -normal, atol=1e-9)


@pytest.mark.parametrize("v", [[2.0, 0.3, 0.1], [1.2, -0.8, 0.4], [0.5, 0.0, 0.0], [0.2, 0.1, -0.05]])
def test_orca_u_is_the_way_to_the_closest_boundary_point(v):
    """u = (the boundary point of the truncated velocity obstacle closest to v) - v, found by brute force, for
    velocities whose closest point lies on the cone (the first two) and on the cut-off sphere (the others)."""
    p, R, tau = np.array([4.0, 0.0, 0.0]), 1.7, 3.0
    v = np.array(v)
    n, u = orca_half_spaces(p[None], v[None], np.array([R]), tau, DT)
    target = closest_on_cone(v, p, R, tau)
    np.testing.assert_allclose(v + u[0], target, atol=2e-3)
    assert np.linalg.norm(n[0]) == pytest.approx(1.0)
    assert n[0] @ u[0] == pytest.approx(np.linalg.norm(u[0]) * np.sign(n[0] @ u[0]))  # u along n


def test_orca_obstacle_takes_all_of_u():
    """A sphere is a neighbour that does not reciprocate: the agent's half-space passes through v_i + u."""
    c, R = np.array([4.0, 0.0, 2.0]), 1.0
    r = rule("orca", centers=c, radii=[R], window=5, margin=0.2)
    rows, positions = fly_pair(r, [[0, 0.5, 2], [0, 20, 2]], [[1.0, 0, 0], [0, 0, 0]], centers=c, radii=[R])
    n, u = orca_half_spaces((c - positions[0])[None], np.array([[1.0, 0, 0]]), np.array([R + R_S + 0.2]), 3.0, DT)
    mine = np.flatnonzero((rows.agent == 0) & np.isclose(rows.weights @ n[0], 1.0))
    assert len(mine) == 1
    point = np.array([1.0, 0, 0]) + u[0]
    np.testing.assert_allclose(rows.lower[mine[0]], n[0] @ positions[0] + 5 * DT * n[0] @ point, atol=1e-9)


def test_received_velocity_is_a_finite_difference_of_messages():
    """The neighbours' velocities come from their messages alone: 0 at the first message, then the difference of
    the last two received positions over their stamps."""
    from mjdmc.control.avoidance.baselines.common import ReceivedMotion

    motion = ReceivedMotion(2)
    _, v = motion.update(knowledge(0.0, [[0, 0, 0], [5, 0, 0]]))
    np.testing.assert_array_equal(v, 0.0)
    now, v = motion.update(knowledge(0.05, [[0, 0, 0], [5, 0.1, 0]]))
    np.testing.assert_allclose(v[0], [0, 2.0, 0])
    np.testing.assert_allclose(now[0], [5, 0.1, 0])
    # the same message again at 0.1 s (the new one lost): the estimate kept, the position carried forward
    repeated = knowledge(0.1, [[0, 0, 0], [5, 0.1, 0]])
    old = Inbox(*(getattr(repeated.inbox, f) for f in ("receiver", "sender", "position", "yaw")),
                np.full(len(repeated.inbox), 0.05))
    now, v = motion.update(dataclasses.replace(repeated, inbox=old))
    np.testing.assert_allclose(v[0], [0, 2.0, 0])
    np.testing.assert_allclose(now[0], [5, 0.2, 0])


def test_orca_cone_of_a_small_combined_radius_by_hand():
    """R = 0.5 m at 0.8 m: the cone's half-angle has sin = R / |p| = 0.625 (below 1 m as above it); v nearly
    straight at the neighbour, and v towards the cone's side, each against the brute-force closest point."""
    p, R, tau = np.array([0.8, 0.0, 0.0]), 0.5, 3.0
    v = np.array([0.3, 0.05, 0.0])
    n, u = orca_half_spaces(p[None], v[None], np.array([R]), tau, DT)
    target = closest_on_cone(v, p, R, tau)
    np.testing.assert_allclose(v + u[0], target, atol=2e-3)
    v = np.array([1.0, 0.5, 0.0])  # towards the cone's side
    n, u = orca_half_spaces(p[None], v[None], np.array([R]), tau, DT)
    np.testing.assert_allclose(v + u[0], closest_on_cone(v, p, R, tau), atol=2e-3)



def test_orca_half_spaces_of_pairs_at_rest_or_on_the_axis_by_hand_without_warnings():
    """p = (2, 0, 0), R = 1, tau = 3: the cut-off sphere has centre (2/3, 0, 0) and radius 1/3; v = 0 and
    v = (0.2, 0, 0) (no component across the axis) both take its near point (1/3, 0, 0), n = (-1, 0, 0).
    No NumPy warning: a zero vector's direction is zero, not 0 / 0."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        n, u = orca_half_spaces(np.array([[2.0, 0, 0], [2.0, 0, 0]]), np.array([[0.0, 0, 0], [0.2, 0, 0]]),
                                np.array([1.0, 1.0]), 3.0, DT)
    np.testing.assert_allclose(n, [[-1.0, 0, 0], [-1.0, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(u, [[1 / 3, 0, 0], [1 / 3 - 0.2, 0, 0]], atol=1e-12)


def test_orca_within_r_at_the_centre_of_the_one_step_sphere_takes_minus_the_axis():
    """Closer than R (|p| = 0.25 m, R = 1 m) with v = p / delta (delta = 0.25 s): v is the centre of the
    one-step sphere B(p / delta, R / delta), every point of its boundary is closest, and the rule takes the
    one away from the neighbour: n = -p / |p| = (-1, 0, 0), u = (R / delta) n = (-4, 0, 0)."""
    n, u = orca_half_spaces(np.array([[0.25, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([1.0]), 3.0, 0.25)
    np.testing.assert_allclose(n[0], [-1.0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(u[0], [-4.0, 0, 0], atol=1e-12)

# -- barrier certificates ----------------------------------------------------------------------------------------------

def test_cbf_certificate_is_the_derivative_of_the_barrier():
    """b of -dp . da <= b is where h_dot = -gamma h^3 exactly: flying the pair with da on that boundary, h
    changes at -gamma h^3 (a finite difference of the paper's h, written here)."""
    alpha, gamma, D = 2.0, 1.0, 1.7

    def h(dp, dv):
        d = np.linalg.norm(dp)
        return np.sqrt(2 * 2 * alpha * (d - D)) + dp @ dv / d

    dp, dv = np.array([-4.0, 0.3, 0.1]), np.array([2.0, -0.2, 0.0])
    value, b = barrier_certificates(dp[None], dv[None], np.array([D]), np.array([2 * alpha]), gamma)
    assert value[0] == pytest.approx(h(dp, dv))
    da = -b[0] * dp / (dp @ dp)  # -dp . da = b
    eps = 1e-6
    rate = (h(dp + dv * eps + 0.5 * da * eps ** 2, dv + da * eps) - h(dp, dv)) / eps
    assert rate == pytest.approx(-gamma * value[0] ** 3, rel=1e-4)


def test_cbf_filtered_acceleration_of_a_head_on_pair_is_the_hand_solved_qp():
    """Two agents 3 m apart at 1 m/s towards each other, the nominal acceleration 1.5 m/s^2 towards the other:
    the paper's filter min |a - a_nom|^2 s.t. -dp . a <= b / 2, |a| <= alpha, solved by hand, equals the QP
    (qpsolvers, DAQP) on the half-space the rule's row poses on the mean acceleration over K steps."""
    import qpsolvers

    alpha, gamma, D = 2.0, 1.0, 2 * R_S + 0.2
    dp, dv = np.array([-3.0, 0.0, 0.0]), np.array([2.0, 0.0, 0.0])
    d, s = 3.0, dp @ dv / 3.0
    root = np.sqrt(2 * 2 * alpha * (d - D))
    h = root + s
    b = gamma * h ** 3 * d - s ** 2 + dv @ dv + 2 * alpha * s * d / root  # the paper's bound, written out
    nominal = np.array([1.5, 0.0, 0.0])
    by_hand = np.array([max(-alpha, min(1.5, b / 2 / d)), 0.0, 0.0])  # d a_x <= b / 2, within the box
    assert -alpha < by_hand[0] < 0  # the certificate binds: the agent must brake
    r = rule("cbf", margin=0.2, max_acceleration=alpha, gamma=gamma, window=10)
    rows, positions = fly_pair(r, [[0, 0, 2], [d + 2 * DT, 0, 2]], [[1.0, 0, 0], [-1.0, 0, 0]])
    T = rows.first[0] * DT
    w = rows.weights[0]
    # the row w . y_hat(T) >= lower, with y_hat(T) = p + v T + a T^2 / 2: w . a >= (lower - w . (p + v T)) / (T^2 / 2)
    bound = (rows.lower[0] - w @ (positions[0] + np.array([1.0, 0, 0]) * T)) / (0.5 * T * T)
    a = qpsolvers.solve_qp(np.eye(3), -nominal, G=-w[None], h=np.array([-bound]), lb=-alpha * np.ones(3),
                           ub=alpha * np.ones(3), solver="daqp")
    np.testing.assert_allclose(a, by_hand, atol=1e-9)


def test_cbf_obstacle_takes_the_whole_bound_and_brakes_alone():
    c, R, alpha = np.array([4.0, 0.0, 2.0]), 1.0, 2.0
    r = rule("cbf", centers=c, radii=[R], max_acceleration=alpha, window=10)
    rows, positions = fly_pair(r, [[0, 0, 2], [0, 20, 2]], [[1.0, 0, 0], [0, 0, 0]], centers=c, radii=[R])
    dp = positions[0] - c
    _, b = barrier_certificates(dp[None], np.array([[1.0, 0, 0]]), np.array([R + R_S + 0.2]), np.array([alpha]), 1.0)
    mine = np.flatnonzero((rows.agent == 0) & np.isclose(rows.weights[:, 0], -1.0))
    T = 10 * DT
    assert len(mine) == 1
    np.testing.assert_allclose(rows.lower[mine[0]], -(positions[0][0] + T) - b[0] / np.linalg.norm(dp) * T * T / 2,
                               atol=1e-9)


# -- buffered Voronoi cells ----------------------------------------------------------------------------------------

def test_bvc_face_is_the_bisector_moved_in_by_r_s():
    """Agents at x = 0 and x = 4: the Voronoi face is x = 2; agent 0's buffered cell x <= 2 - r_s, agent 1's
    x >= 2 + r_s, at every constrained step; a sphere (centre (0, 5, 0), radius 1) bounds y <= 5 - 1 - r_s
    (the paper's cell: margin 0)."""
    r = rule("bvc", centers=[0, 5, 0], radii=[1.0], margin=0.0)
    rows = r.rows(knowledge(0.0, [[0, 0, 0], [4, 0, 0]], centers=[0, 5, 0], radii=[1.0]))
    zero = rows.agent == 0
    faces = {tuple(np.round(w, 12)): lo for w, lo in zip(rows.weights[zero], rows.lower[zero])}
    assert faces[(-1.0, 0.0, 0.0)] == pytest.approx(-(2 - R_S))  # -x >= -(2 - r_s)
    assert faces[(0.0, -1.0, 0.0)] == pytest.approx(-(5 - 1 - R_S))
    one = (rows.agent == 1) & (rows.weights[:, 0] == 1.0)
    np.testing.assert_allclose(rows.lower[one], 2 + R_S)
    steps = np.unique(rows.first[zero])
    assert steps[0] == 1 and steps[-1] == 180  # the whole horizon
    assert np.array_equal(rows.first, rows.last)


def test_bvc_face_of_a_moving_sphere_follows_its_predicted_centre():
    """A sphere of radius 1 at (0, 5, 0) coming at 0.5 m/s along -y towards the agent at the origin: at each
    constrained step k (t_k = k delta ahead, up to 9 s) agent 0's face is the tangent plane of the sphere at
    (0, 5 - 0.5 t_k, 0) nearest it, y <= 5 - 0.5 t_k - 1 - r_s - margin; a sphere passing beside it (at
    (3, 5, 0), along -y) turns its face with the predicted centre, n_k = (p - c_k) / |p - c_k|."""
    from mjdmc.control.avoidance.rules import MovingSpheres

    for centre in ([0.0, 5.0, 0.0], [3.0, 5.0, 0.0]):
        r = rule("bvc", margin=0.1)
        k = knowledge(0.0, [[0, 0, 0], [40, 0, 0]])
        moving = MovingSpheres(np.array([[centre], [centre]]), np.array([[[0.0, -0.5, 0.0]]] * 2), np.array([1.0]),
                               np.array([[True], [False]]))
        rows = r.rows(Knowledge(k.agents, k.time, k.position, k.velocity, k.prediction, k.inbox, k.obstacle_centers,
                                k.obstacle_radii, moving=moving))
        sphere = (rows.agent == 0) & (rows.weights[:, 1] < 0)  # the faces towards +y (agent 1's is along x)
        steps = rows.first[sphere]
        assert len(steps) == len(np.unique(steps)) and steps.min() == 1 and steps.max() == 180
        for w, lo, step in zip(rows.weights[sphere], rows.lower[sphere], steps):
            c = np.array(centre) + np.array([0.0, -0.5, 0.0]) * step * DT
            n = (np.zeros(3) - c) / np.linalg.norm(c)
            np.testing.assert_allclose(w, n, atol=1e-12)
            assert lo == pytest.approx(n @ c + 1.0 + R_S + 0.1)
        assert not np.any((rows.agent == 1) & (rows.weights[:, 1] < 0))  # agent 1 does not know the sphere


@pytest.mark.parametrize("params, buffer", [({"margin": 0.0}, R_S), ({}, R_S + 0.1)])
def test_bvc_cells_keep_two_agents_apart(params, buffer):
    """Any two points of the two buffered cells are at least 2 (r_s + margin) apart (random pairs); the
    default margin is 0.1 m."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        p = rng.normal(size=(2, 3)) * 3
        r = rule("bvc", **params)
        rows = r.rows(knowledge(0.0, p))
        n0, lo0 = rows.weights[rows.agent == 0][0], rows.lower[rows.agent == 0][0]
        n1, lo1 = rows.weights[rows.agent == 1][0], rows.lower[rows.agent == 1][0]
        assert np.allclose(n0, -n1)
        assert lo0 + lo1 == pytest.approx(2 * buffer)  # n0 . (y0 - y1) >= lo0 + lo1


def _late_knowledge(time: float, own, sent, stamps) -> Knowledge:
    """Two agents at `own` (2, 3) now, each holding the other's message `sent` (2, 3) of time `stamps` (2,)."""
    own, sent = np.asarray(own, float), np.asarray(sent, float)
    inbox = Inbox(np.array([0, 1]), np.array([1, 0]), sent[[1, 0]], np.zeros(2), np.asarray(stamps, float)[[1, 0]])
    return Knowledge(np.arange(2), time, own, np.zeros((2, 3)), np.repeat(own[:, :, None], 180, axis=2), inbox,
                     np.zeros((0, 3)), np.zeros(0))


def _face(rows, agent):
    first = np.flatnonzero(rows.agent == agent)[0]
    return rows.weights[first], rows.lower[first]


def test_bvc_pairs_a_late_position_with_the_agents_own_of_the_same_stamp():
    """Messages two periods late: each agent's face is the bisector of the two positions *sent at that stamp*
    (written out here), so the two faces are one plane 2 (r_s + margin) wide; paired with its position now
    instead (`sync_periods` = 0) each agent's face lies on a bisector of its own."""
    track = np.array([[[0.0, 0, 5], [4.0, 0, 5]], [[0.3, 0, 5], [3.8, 0.2, 5]], [[0.6, 0.1, 5], [3.6, 0.4, 5]]])
    for sync, same_plane in [(20, True), (0, False)]:
        r = rule("bvc", margin=0.1, sync_periods=sync)
        for k in range(3):  # positions of periods 0, 1, 2; from period 2 on the messages are those of period 0
            stamps = [0.0, 0.0] if k == 2 else [k * DT, k * DT]
            sent = track[0] if k == 2 else track[k]
            rows = r.rows(_late_knowledge(k * DT, track[k], sent, stamps))
        (n0, lo0), (n1, lo1) = _face(rows, 0), _face(rows, 1)
        if same_plane:
            p, q = track[0]
            n = (p - q) / np.linalg.norm(p - q)
            np.testing.assert_allclose(n0, n, atol=1e-12)
            assert lo0 == pytest.approx(n @ (p + q) / 2 + R_S + 0.1)
            np.testing.assert_allclose(n1, -n, atol=1e-12)
            assert lo0 + lo1 == pytest.approx(2 * (R_S + 0.1))
        else:
            assert not np.allclose(n0, -n1)  # two different planes


def test_bvc_keeps_its_position_now_for_a_message_older_than_its_history():
    r = rule("bvc", margin=0.1, sync_periods=2)
    now = np.array([[0.5, 0, 5], [3.5, 0, 5]])
    for k in range(3):
        rows = r.rows(_late_knowledge(k * DT, now if k == 2 else now * 0 + [[0.0, 0, 5], [4.0, 0, 5]],
                                      [[0.0, 0, 5], [4.0, 0, 5]], [0.0, 0.0]))
    n0, lo0 = _face(rows, 0)  # the message is 2 periods old: beyond a history of 2, so i's position now
    p, q = now[0], np.array([4.0, 0, 5])
    n = (p - q) / np.linalg.norm(p - q)
    np.testing.assert_allclose(n0, n, atol=1e-12)
    assert lo0 == pytest.approx(n @ (p + q) / 2 + R_S + 0.1)


def test_bvc_never_takes_a_stale_slot_of_its_history_for_the_stamp():
    """An agent that skipped a period holds no position of that stamp: its ring slot still holds an older
    period's, which must not be taken for it (the position now is used)."""
    r = rule("bvc", margin=0.1, sync_periods=2)
    other = [[0.0, 0, 5], [4.0, 0, 5]]
    for k, own in [(0, [[-1.0, 0, 5], [4.0, 0, 5]]), (1, other)]:
        r.rows(_late_knowledge(k * DT, own, other, [k * DT] * 2))
    now = np.array([[0.5, 0, 5], [3.5, 0, 5]])  # period 3, the messages of period 2 (not stepped then)
    n0, lo0 = _face(r.rows(_late_knowledge(3 * DT, now, other, [2 * DT] * 2)), 0)
    p, q = now[0], np.array([4.0, 0, 5])
    n = (p - q) / np.linalg.norm(p - q)
    np.testing.assert_allclose(n0, n, atol=1e-12)
    assert lo0 == pytest.approx(n @ (p + q) / 2 + R_S + 0.1)


# -- parameters ----------------------------------------------------------------------------------------------------

SWAP4 = """name = "swap4"
duration = {duration}
[formation]
shape = "goals"
goals = [[-3.0, 0.0, 2.0], [0.0, -3.0, 2.0], [3.0, 0.0, 2.0], [0.0, 3.0, 2.0]]
[topology]
adjacency = [[0, 1, 0, 1], [1, 0, 1, 0], [0, 1, 0, 1], [1, 0, 1, 0]]
[avoidance]
method = "{method}"
[[agents]]
start = [3.0, 0.0, 2.0, 0.0]
[[agents]]
start = [0.0, 3.0, 2.0, 0.0]
[[agents]]
start = [-3.0, 0.0, 2.0, 0.0]
[[agents]]
start = [0.0, -3.0, 2.0, 0.0]
"""


def swap4(tmp_path, method: str, duration: float = 12.0, overrides=()):
    path = tmp_path / "swap4.toml"
    path.write_text(SWAP4.format(duration=duration, method=method))
    return load_scenario(path, list(overrides))


@pytest.mark.parametrize("method, override, key", [
    ("orca", "avoidance.params.time_horizon=0", "avoidance.params.time_horizon"),
    ("orca", "avoidance.params.window=0", "avoidance.params.window"),
    ("orca", "avoidance.params.window=2.5", "avoidance.params.window"),
    ("orca", "avoidance.params.margin=-0.1", "avoidance.params.margin"),
    ("orca", "avoidance.params.speed=1", "avoidance.params.speed"),
    ("cbf", "avoidance.params.gamma=0", "avoidance.params.gamma"),
    ("cbf", "avoidance.params.max_acceleration=true", "avoidance.params.max_acceleration"),
    ("cbf", 'avoidance.params.window="10"', "avoidance.params.window"),
    ("cbf", "avoidance.params.alpha=1", "avoidance.params.alpha"),
    ("bvc", "avoidance.params.steps=-1", "avoidance.params.steps"),
    ("bvc", "avoidance.params.margin=-1", "avoidance.params.margin"),
    ("bvc", "avoidance.params.step_growth=-0.1", "avoidance.params.step_growth"),
    ("bvc", "avoidance.params.range=6", "avoidance.params.range"),
])
def test_bad_params_are_one_line_errors_naming_the_key(tmp_path, method, override, key):
    with pytest.raises(ConfigError) as err:
        swap4(tmp_path, method, overrides=[override])
    message = str(err.value)
    assert message.startswith(key + ":") and "\n" not in message


@pytest.mark.parametrize("override, message", [
    ("avoidance.params.time_horizon=0", "avoidance.params.time_horizon: expected seconds in (0, 10000], got 0"),
    ("avoidance.params.margin=-0.1", "avoidance.params.margin: expected metres in [0, 10000], got -0.1"),
])
def test_a_bad_param_says_its_interval_open_or_closed(tmp_path, override, message):
    with pytest.raises(ConfigError) as err:
        swap4(tmp_path, "orca", overrides=[override])
    assert str(err.value) == message


@pytest.mark.parametrize("method, route", [("orca", "daqp"), ("cbf", "compiled"), ("bvc", "compiled")])
def test_the_method_brings_the_arena_settings(tmp_path, method, route):
    s = swap4(tmp_path, method)
    expected = {"physics.mixer": "attitude", "control.tilt_limit": 0.3, "avoidance.neighbours": "range",
                "control.initial_input": "hold", "avoidance.bound": "prediction"}
    assert s.method_defaults == {**expected, **({"control.coupled_solver": "daqp"} if route == "daqp" else {})}
    assert s.control.coupled_route == route and s.avoidance.neighbours == "range"


@pytest.mark.parametrize("method", ["orca", "cbf", "bvc"])
@pytest.mark.parametrize("key, value", [("control.initial_input", '"zero"'), ("avoidance.bound", '"moves"')])
def test_a_scenario_that_writes_another_reading_is_refused(tmp_path, method, key, value):
    path = tmp_path / "swap4.toml"
    section, name = key.split(".")
    text = SWAP4.format(duration=12.0, method=method)
    text = text.replace(f"[{section}]\n", f"[{section}]\n{name} = {value}\n") if f"[{section}]" in text \
        else text + f"[{section}]\n{name} = {value}\n"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    message = str(err.value)
    assert message.startswith(f"{key}:") and "\n" not in message and method in message


# -- flown in MuJoCo -----------------------------------------------------------------------------------------------

def test_without_avoidance_the_swap_collides(tmp_path):
    """The flight tests below are not vacuous: with no avoidance the four agents meet at the centre."""
    m = simulate(swap4(tmp_path, "none", duration=4.0)).metrics
    assert m["min_pair_distance_m"] < 2 * R_S and m["quad_contacts"] > 0


def test_orca_flies_the_swap_safely(tmp_path):
    """Four agents swap through the centre, 12 s in MuJoCo: no pair closer than 2 r_s, no contact (MuJoCo's own
    state), nobody dives to the ground, and the agents reach the far side."""
    m = simulate(swap4(tmp_path, "orca")).metrics
    assert m["min_pair_distance_m"] >= 2 * R_S
    assert m["quad_contacts"] == 0 and m["min_altitude_m"] > 0.5
    assert m["final_formation_error_m"] < 1.0


def test_cbf_keeps_the_swap_apart_and_escapes_its_deadlock_downwards(tmp_path):
    """The certificates keep every pair 2 r_s apart, but the symmetric swap first stalls (each pair's certificate
    faces the other head-on), then passes vertically: two agents go down to the ground, and after 12 s the
    formation is not yet reached (docs/arena.md)."""
    m = simulate(swap4(tmp_path, "cbf")).metrics
    assert m["min_pair_distance_m"] >= 2 * R_S
    assert m["quad_contacts"] == 0
    assert m["min_altitude_m"] < 0.1
    assert m["final_formation_error_m"] > 1.0


def test_bvc_is_safe_but_stops_short_in_the_symmetric_swap(tmp_path):
    """The buffered cells keep the four agents apart, but without the paper's deadlock heuristic (not flown
    here) they stall at the centre: each agent's goal lies across its neighbours' faces.  The cells' floor is
    2 (r_s + margin), 1.7 m: the default margin keeps the DMC's landing off its prediction above 2 r_s."""
    m = simulate(swap4(tmp_path, "bvc")).metrics
    assert m["min_pair_distance_m"] >= 2 * R_S
    assert m["quad_contacts"] == 0
    assert m["final_formation_error_m"] > 2.0


def test_orcas_side_vector_is_z_cross_the_axis_or_x_cross_it_along_z():
    """The perpendicular ORCA turns to when v lies on the axis: unit z x axis, or x x axis for a vertical axis
    (so -axis gives its negative: two agents' choices mirror each other)."""
    from mjdmc.control.avoidance.baselines.orca import _across

    axis = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, 0, -1.0], [0.6, 0, 0.8]])
    np.testing.assert_allclose(_across(axis), [[0, 1.0, 0], [0, -1.0, 0], [0, 1.0, 0], [0, 1.0, 0]], atol=1e-12)
    np.testing.assert_allclose(_across(-axis), -_across(axis), atol=1e-12)
