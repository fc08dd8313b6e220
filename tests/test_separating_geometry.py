"""The separating rule's plane geometry, piece by piece: the turn about z, the fallback normal of
plans that meet, and parameter bounds (mjdmc.control.avoidance.separating).  Written against what
mutation testing found unguarded (docs/testing.md)."""

import numpy as np
import pytest

from mjdmc.control.avoidance import AvoidanceConfig
from mjdmc.control.avoidance.separating import _fallback_direction, _rotate_about_z, Separating
from mjdmc.control.avoidance.rules import RuleContext
from mjdmc.errors import ConfigError


def test_rotating_about_z_turns_any_normal_and_keeps_its_vertical_part():
    rng = np.random.default_rng(7)
    normal = rng.normal(size=(5, 3, 4))
    angle = rng.uniform(-1.0, 1.0, size=(5, 4))
    turned = _rotate_about_z(normal, np.cos(angle), np.sin(angle))
    for e in range(5):
        for k in range(4):
            c, s = np.cos(angle[e, k]), np.sin(angle[e, k])
            expected = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ normal[e, :, k]
            np.testing.assert_allclose(turned[e, :, k], expected, atol=1e-12)


def test_plans_that_meet_fall_back_to_the_positions_and_then_to_opposite_x_by_index():
    gap_now = np.array([[0.0, 3.0, 4.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    i, j = np.array([0, 0, 1]), np.array([1, 1, 0])
    normal = _fallback_direction(gap_now, i, j)
    np.testing.assert_allclose(normal[0], [0.0, 0.6, 0.8], atol=1e-12)  # from j's position to i's
    np.testing.assert_array_equal(normal[1], [1.0, 0.0, 0.0])  # coincident: +x for the lower index ...
    np.testing.assert_array_equal(normal[2], [-1.0, 0.0, 0.0])  # ... and -x for the higher: opposite halves


def _rule(**params) -> Separating:
    config = AvoidanceConfig("separating", safety_radius=0.75, params=params, neighbours="range", sensing_range=10.0)
    config.validate(2)
    return Separating(config, RuleContext(2, 30, 0.05, np.zeros((0, 3)), np.zeros(0)))


def test_the_turn_of_a_tilted_plane_keeps_both_plans_r_s_from_it():
    """A plane with a vertical part turns by less: n' . (P_i - m) = |P_i - P_j| / 2 (n_z^2 + (1 - n_z^2)
    cos angle) >= r_s decides the angle."""
    rule = _rule(deadlock_angle=40.0)
    gap = np.array([1.2, 0.0, 0.9])  # |gap| = 1.5 = 2 r_s: with n_z = 0.6 no turn keeps r_s ...
    length = 1.7  # ... at 1.7 m the largest cos allowed is (2 r_s / 1.7 - n_z^2) / (1 - n_z^2)
    normal = (gap / np.linalg.norm(gap))[None, :, None]
    turned = rule._turn(normal, np.array([[length]]))[0, :, 0]
    n_z2 = 0.36
    need = (1.5 / length - n_z2) / (1 - n_z2)
    cos = max(np.cos(np.radians(40.0)), need)
    assert turned[2] == pytest.approx(normal[0, 2, 0])
    horizontal = normal[0, :2, 0] @ turned[:2] / (np.linalg.norm(normal[0, :2, 0]) * np.linalg.norm(turned[:2]))
    assert horizontal == pytest.approx(cos, abs=1e-9)
    assert length / 2 * (n_z2 + (1 - n_z2) * cos) >= 0.75 - 1e-12


@pytest.mark.parametrize("stiffness, ok", [(0.5, False), (1.0, True), (1.5, True), (100.0, True)])
def test_stiffness_must_be_at_least_one(stiffness, ok):
    config = AvoidanceConfig("separating", params={"stiffness": stiffness})
    if ok:
        config.validate(2)
    else:
        with pytest.raises(ConfigError, match=r"avoidance.params.stiffness: expected a number >= 1"):
            config.validate(2)
