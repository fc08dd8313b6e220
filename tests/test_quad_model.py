from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjdmc.plant.quad import DEFAULT_QUAD_XML, ROTOR_NAMES, load_quad_params


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(DEFAULT_QUAD_XML))


def test_compiles_alone_as_the_robot_only(model):
    assert model.nbody == 2  # world + the quad body
    assert model.njnt == 0, "no free joint: the scene builder attaches one"
    assert model.nlight == 0
    assert not any(model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE for g in range(model.ngeom))


def test_total_mass_is_two_kilograms_at_the_body_origin(model):
    assert model.body_subtreemass[1] == pytest.approx(2.000, abs=1e-9)
    np.testing.assert_allclose(model.body_ipos[1], 0.0, atol=1e-9)


def test_four_motors_on_rotor_sites_in_plus_layout(model, quad):
    assert model.nu == 4
    expected = {"rotor1": (0.3, 0.0), "rotor2": (0.0, -0.3), "rotor3": (-0.3, 0.0), "rotor4": (0.0, 0.3)}
    for i, name in enumerate(ROTOR_NAMES):
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
        assert model.actuator_trnid[i, 0] == site
        np.testing.assert_allclose(model.site_pos[site, :2], expected[name], atol=1e-12)
        assert model.actuator_gear[i, 2] == 1.0  # thrust along body z
        assert model.actuator_ctrlrange[i, 0] == 0.0
    assert quad.arm_length == pytest.approx(0.3)
    # alternating spin: 1 and 3 one way, 2 and 4 the other
    c = model.actuator_gear[:4, 5]
    assert c[0] == c[2] == -c[1] == -c[3] != 0


def test_rotor_limit_fits_the_thesis_thrust_margin_and_torque_authority(quad):
    f_max = quad.max_rotor_force
    per_rotor_full_thrust = (quad.hover_thrust + 20.0) / 4
    roll_torque = 12.0 * quad.inertia[0, 0]  # normalised limit times inertia [N m]
    assert per_rotor_full_thrust + roll_torque / (2 * quad.arm_length) < f_max
    # at hover, the full roll or pitch authority stays inside [0, f_max]
    assert quad.hover_thrust / 4 - roll_torque / (2 * quad.arm_length) > 0


def test_visual_geoms_do_not_collide_and_collision_geoms_do(model):
    groups = {int(model.geom_group[g]): [] for g in range(model.ngeom)}
    for g in range(model.ngeom):
        groups[int(model.geom_group[g])].append(g)
    assert all(model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0 for g in groups[2])
    assert all(model.geom_contype[g] == 1 for g in groups[3])
    names = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in groups[3]}
    assert {"core", "arm_x", "arm_y", "disc1", "disc4", "leg1"} <= names


def test_has_an_imu_site(model):
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "imu") >= 0


@pytest.mark.parametrize("reverse", [False, True], ids=["legs written top to bottom", "bottom to top"])
def test_the_rest_height_is_the_feet_depth_whichever_way_the_legs_are_written(tmp_path, reverse):
    """The legs' capsules end at z = -0.13 m with a radius of 0.01 m (models/quad.xml), so the quad's centre of mass
    (its body origin) rests 0.14 m above the ground; a capsule written bottom to top is rotated by 180 degrees in
    its geom frame, and the height must not change."""
    text = Path(DEFAULT_QUAD_XML).read_text()
    if reverse:
        for a, b in (("0.15 0", "0.15 0"), ("0 -0.15", "0 -0.15"), ("-0.15 0", "-0.15 0"), ("0 0.15", "0 0.15")):
            text = text.replace(f'fromto="{a} -0.01 {b} -0.13"', f'fromto="{b} -0.13 {a} -0.01"')
        assert text.count("-0.13 ") == 4 and 'fromto="0.15 0 -0.13 0.15 0 -0.01"' in text
    robot = tmp_path / "quad.xml"
    robot.write_text(text)
    assert load_quad_params(robot).rest_height == pytest.approx(0.14, abs=1e-12)
