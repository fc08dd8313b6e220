"""The constraint rules of Chapter 5 (Tables 5.1, 5.2; (5.11)-(5.14)), without physics."""

import numpy as np
import pytest

from mjdmc.control.avoidance import AgentAvoidance, AvoidanceConfig, shape_bounds
from mjdmc.control.dmc_agent import output_rows
from mjdmc.errors import ConfigError

INF = np.inf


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
    av = AgentAvoidance(AvoidanceConfig(1, distance=6.0), 0, 180)
    pos = np.array([0.0, 0.0, 10.0])
    lower, upper = av.bounds(pos, _free(pos, [0, 0, 0]), np.array([[4.0, 0.0, 10.0], [20.0, 0, 0]]))
    np.testing.assert_allclose(upper[2], 10.0 - (6.0 - 4.0))  # (5.11)-(5.12)
    assert np.all(np.isinf(upper[:2])) and np.all(np.isinf(lower))
    far = AgentAvoidance(AvoidanceConfig(1, distance=6.0), 0, 180)
    lower, upper = far.bounds(pos, _free(pos, [0, 0, 0]), np.array([[7.0, 0.0, 10.0]]))
    assert np.all(np.isinf(upper)) and not far.active.any()
    floored = AgentAvoidance(AvoidanceConfig(1, distance=6.0, evasion_floor=1.0), 0, 180)
    _, upper = floored.bounds(np.zeros(3), _free(np.zeros(3), [0, 0, 0]), np.array([[3.0, 0.0, 0.0]]))
    np.testing.assert_allclose(upper[2], 1.0)


def test_case_2_constrains_only_the_predetermined_axis_at_the_first_conflict():
    av = AgentAvoidance(AvoidanceConfig(2, distance=7.0, directions=("x", "z")), 0, 180)
    pos = np.array([0.0, 0.0, 15.0])
    free = _free(pos, [1.0, 0, 0])  # heading +x towards a neighbour at x = 12
    lower, upper = av.bounds(pos, free, np.array([[12.0, 0.0, 15.0]]))
    k1 = np.flatnonzero(np.abs(free[0] - 12.0) <= 7.0)[0]
    np.testing.assert_allclose(upper[0], free[0, k1])  # rising prediction: x_max = sigma_1 (5.3)
    assert np.all(np.isinf(upper[1:])) and np.all(np.isinf(lower))


def test_case_3_holds_x_y_on_the_side_of_motion_and_evades_in_z():
    up = AgentAvoidance(AvoidanceConfig(3, distance=5.0, evasion=(1, -1)), 0, 180)
    down = AgentAvoidance(AvoidanceConfig(3, distance=5.0, evasion=(1, -1)), 1, 180)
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
    av = AgentAvoidance(AvoidanceConfig(4, distance=3.0), 0, 180, centre, radius)
    pos = np.array([0.0, 0.0, 15.0])
    free = _free(pos, [1.0, 0.0, 0.1])
    lower, upper = av.bounds(pos, free, np.zeros((0, 3)))
    clearance = np.linalg.norm(free.T - centre, axis=1) - 3.0
    k1 = np.flatnonzero(clearance <= 3.0)[0]
    assert upper[0, 0] == pytest.approx(free[0, k1]) and upper[2, 0] == pytest.approx(free[2, k1])
    assert av.active[[0, 2]].all()
    side = AgentAvoidance(AvoidanceConfig(4, distance=3.0, rule="side"), 0, 180, centre, radius)
    lower, upper = side.bounds(pos, free, np.zeros((0, 3)))
    assert upper[0, 0] == pytest.approx(free[0, k1])  # west of the centre: no closer in +x
    assert lower[2, 0] == pytest.approx(free[2, 0])  # above the centre: no lower than now


def test_output_rows_are_5_4_and_5_5():
    G = np.tril(np.ones((4, 2)))
    free = np.array([0.0, 1.0, 2.0, 3.0])
    low, high = output_rows(free, np.array([-INF, -INF, 0.5, 0.5]), np.full(4, 2.5))
    for du in (np.array([0.2, -0.1]), np.array([1.0, 0.0]), np.array([-1.0, 0.0])):
        pred = free + G @ du
        expected = np.all(pred <= 2.5) and np.all(pred[2:] >= 0.5)
        assert bool(np.all((G @ du <= high) & (G @ du >= low))) == expected


@pytest.mark.parametrize("config, message", [
    (AvoidanceConfig(5), "avoidance.case"),
    (AvoidanceConfig(2, distance=1.0), r"avoidance.distance: expected r_a > 2 r_s = 1.5, got 1.0"),
    (AvoidanceConfig(2, directions=("x", "w")), "avoidance.directions: expected each of"),
    (AvoidanceConfig(3, distance=5.0, evasion=(1, 0)), r"avoidance.evasion: expected \+1 or -1, got 0"),
    (AvoidanceConfig(4, distance=3.0, rule="any"), "avoidance.rule"),
])
def test_bad_avoidance_configuration(config, message):
    with pytest.raises(ConfigError, match=message):
        config.validate(2)
