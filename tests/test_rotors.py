"""The rotors as motors on the free joints (`mjdmc.plant.rotors`): the robot file's site motors' forces, at
O(1) per motor; and the physics steps without sensors."""

from pathlib import Path

import mujoco
import numpy as np
import pytest
from dm_control import mjcf

from mjdmc import ConfigError
from mjdmc.plant.quad import DEFAULT_QUAD_XML
from mjdmc.plant.rotors import ThrustAxes
from mjdmc.plant.scene import SceneConfig, build_scene
from mjdmc.plant.state import StateReader
from mjdmc.sim.sensing import MujocoSensors
from mjdmc.sim.stepping import Simulation

STARTS = ((0.0, 0.0, 30.0, 0.3), (3.0, 1.0, 40.0, -1.2))  # high: the reference has no ground


def _site_motor_model(starts) -> mujoco.MjModel:
    """The robot file as it is, its rotors motors on sites, attached under free joints (the reference)."""
    root = mjcf.RootElement(model="reference")
    root.option.timestep = 1 / 240
    for i, start in enumerate(starts):
        robot = mjcf.from_path(str(DEFAULT_QUAD_XML))
        robot.model = f"quad_{i + 1}"
        robot.option.timestep = 1 / 240
        frame = root.attach(robot)
        frame.pos, frame.quat = start[:3], [np.cos(start[3] / 2), 0, 0, np.sin(start[3] / 2)]
        frame.add("freejoint", name="free")
    return mujoco.MjModel.from_xml_string(root.to_xml_string())


def _tilt(rng, data, qpos_adr, qvel_adr):
    for a, v in zip(qpos_adr, qvel_adr):
        quat = np.zeros(4)
        mujoco.mju_euler2Quat(quat, rng.uniform(-0.8, 0.8, 3), "xyz")
        data.qpos[a + 3:a + 7] = quat
        data.qvel[v:v + 6] = rng.normal(0, 1, 6)


def test_the_scenes_motors_act_on_the_free_joints_with_the_site_motors_forces():
    scene = build_scene(SceneConfig(starts=STARTS, timestep=1 / 240))
    model, data = scene.model, scene.data
    assert np.all(model.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT)  # O(1) moments, not O(nv) Jacobians
    reference = _site_motor_model(STARTS)
    assert np.all(reference.actuator_trntype == mujoco.mjtTrn.mjTRN_SITE)
    ref = mujoco.MjData(reference)
    axes = ThrustAxes(scene)
    rng = np.random.default_rng(4)
    for _ in range(10):
        _tilt(rng, data, scene.qpos_adr, scene.qvel_adr)
        ref.qpos[:], ref.qvel[:] = data.qpos, data.qvel
        data.ctrl[:] = ref.ctrl[:] = rng.uniform(0.0, 15.0, model.nu)
        axes.update()
        mujoco.mj_forward(model, data)
        mujoco.mj_forward(reference, ref)
        np.testing.assert_allclose(data.qfrc_actuator, ref.qfrc_actuator, rtol=0, atol=1e-12)
        assert np.abs(data.qfrc_actuator).max() > 1.0
    # and in flight: one second of tumbling under varying commands, thrust axes updated every step
    for k in range(240):
        data.ctrl[:] = ref.ctrl[:] = 4.0 + 2.0 * np.sin(0.05 * k + np.arange(model.nu))
        axes.update()
        mujoco.mj_step(model, data)
        mujoco.mj_step(reference, ref)
    assert np.abs(data.qpos - ref.qpos).max() < 1e-9
    assert np.abs(data.qpos[scene.qpos_adr[0]:scene.qpos_adr[0] + 3] - STARTS[0][:3]).max() > 0.5  # it moved


def test_without_the_update_the_thrust_stays_where_it_was():
    """The control run of the test above: the moments are the gear written last, so a tilted quad whose
    axes are not updated pushes along its old z axis, not along the site motor's."""
    scene = build_scene(SceneConfig(starts=STARTS[:1], timestep=1 / 240))
    reference = _site_motor_model(STARTS[:1])
    ref = mujoco.MjData(reference)
    _tilt(np.random.default_rng(1), scene.data, scene.qpos_adr, scene.qvel_adr)
    ref.qpos[:], ref.qvel[:] = scene.data.qpos, scene.data.qvel
    scene.data.ctrl[:] = ref.ctrl[:] = 5.0
    mujoco.mj_forward(scene.model, scene.data)
    mujoco.mj_forward(reference, ref)
    assert np.abs(scene.data.qfrc_actuator[:3] - ref.qfrc_actuator[:3]).max() > 1.0


def test_a_rotor_on_a_rotated_site_is_refused(tmp_path):
    text = Path(DEFAULT_QUAD_XML).read_text().replace('<site name="rotor2" pos="0 -0.3 0.03"',
                                                      '<site name="rotor2" pos="0 -0.3 0.03" euler="0.1 0 0"')
    robot = tmp_path / "tilted_rotor.xml"
    robot.write_text(text)
    with pytest.raises(ConfigError, match="quad model: rotor 'rotor2': expected a motor on an unrotated site"):
        build_scene(SceneConfig(starts=STARTS[:1], quad_xml=robot))


def test_a_rotor_whose_body_is_moved_is_refused_in_one_line(tmp_path):
    text = Path(DEFAULT_QUAD_XML).read_text().replace('<body name="body" childclass="quad">',
                                                      '<body name="body" childclass="quad" pos="0 0 0.01">')
    robot = tmp_path / "moved_body.xml"
    robot.write_text(text)
    with pytest.raises(ConfigError) as err:
        build_scene(SceneConfig(starts=STARTS[:1], quad_xml=robot))
    assert str(err.value) == "quad model: rotor 'rotor1': its site's body must sit at the robot's origin, unrotated"


def test_a_rotor_without_a_gear_is_refused_with_mujocos_default_gear(tmp_path):
    """A motor that writes no gear has MuJoCo's default (1, 0, 0, 0, 0, 0), a force along the site's x: refused,
    not flown as a rotor of no thrust."""
    text = Path(DEFAULT_QUAD_XML).read_text()
    text = text.replace('<motor name="rotor3" class="rotor" site="rotor3" gear="0 0 1 0 0 -0.016"/>',
                        '<motor name="rotor3" class="rotor" site="rotor3"/>')
    assert 'site="rotor3"/>' in text
    robot = tmp_path / "gearless_rotor.xml"
    robot.write_text(text)
    with pytest.raises(ConfigError, match=r"^quad model: rotor 'rotor3': expected gear \(0, 0, g, 0, 0, c\), got "
                                          r"\[1.0, 0.0, 0.0, 0.0, 0.0, 0.0\]$"):
        build_scene(SceneConfig(starts=STARTS[:1], quad_xml=robot))


def test_the_physics_steps_compute_no_sensors_and_the_sensors_still_read_the_state():
    scene = build_scene(SceneConfig(starts=STARTS))
    sim = Simulation(scene)
    assert scene.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_SENSOR
    sim.apply_rotor_forces(np.full((2, 4), 5.5))
    sim.advance()
    scene.data.sensordata[:] = np.nan  # nothing the steps left there is read
    states = StateReader(scene).read()
    true = MujocoSensors(scene, sim.thrust_axes).read(states)
    np.testing.assert_allclose(true.position, states.position, atol=1e-12)
    np.testing.assert_allclose(true.velocity, states.velocity, atol=1e-12)
    np.testing.assert_allclose(true.gyro, states.body_rates, atol=1e-12)
    # climbing under 22 N of thrust on 2 kg: the specific force is the thrust over the mass, along body z
    np.testing.assert_allclose(true.specific_force[:, 2], 22.0 / scene.quad.mass, rtol=1e-6)
    assert scene.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_SENSOR  # left off for the next steps


@pytest.mark.parametrize("gear", ["1 0 1 0 0 -0.016", "0 1 1 0 0 -0.016", "0 0 1 0.1 0 -0.016",
                                  "0 0 1 0 0.1 -0.016"])
def test_a_rotor_gear_with_any_force_or_torque_off_its_axis_is_refused(tmp_path, gear):
    """Only (0, 0, g, 0, 0, c) is a rotor on the site's z axis: a force along x or y, or a torque about x or y,
    in any one component of the gear is refused in one line naming it."""
    text = Path(DEFAULT_QUAD_XML).read_text()
    original = '<motor name="rotor3" class="rotor" site="rotor3" gear="0 0 1 0 0 -0.016"/>'
    assert original in text
    robot = tmp_path / "off_axis_rotor.xml"
    robot.write_text(text.replace(original, f'<motor name="rotor3" class="rotor" site="rotor3" gear="{gear}"/>'))
    with pytest.raises(ConfigError) as err:
        build_scene(SceneConfig(starts=STARTS[:1], quad_xml=robot))
    values = [float(v) for v in gear.split()]
    assert str(err.value) == f"quad model: rotor 'rotor3': expected gear (0, 0, g, 0, 0, c), got {values}"


def test_the_ground_effect_reads_the_rotor_radius_from_the_robot_file(tmp_path):
    """The rotor radius of the ground effect is the disc's radius in the robot file (0.12 m in ours), so a
    robot with 0.10 m discs gets 0.10 m and its clip height."""
    from mjdmc.sim.aerodynamics import GROUND_EFFECT_COEFF, AeroConfig, Aerodynamics

    text = Path(DEFAULT_QUAD_XML).read_text()
    disc = '<geom name="disc1" class="collision" type="cylinder" pos="0.3 0 0.03" size="0.12 0.004" mass="0.02"/>'
    assert disc in text
    robot = tmp_path / "small_discs.xml"
    robot.write_text(text.replace(disc, disc.replace('size="0.12 0.004"', 'size="0.10 0.004"')))
    for xml, radius in ((None, 0.12), (robot, 0.10)):
        config = SceneConfig(starts=STARTS[:1]) if xml is None else SceneConfig(starts=STARTS[:1], quad_xml=xml)
        air = Aerodynamics(build_scene(config), AeroConfig(ground_effect=True), seed=0)
        assert air.rotor_radius == radius
        assert air.ground_clip == pytest.approx(radius / 4 * np.sqrt(15 * GROUND_EFFECT_COEFF / 4), rel=1e-15)


def test_rotor_forces_held_directly_add_their_change_to_the_saturated_count():
    sim = Simulation(build_scene(SceneConfig(starts=STARTS)))
    before = sim.saturated_rotor_commands
    sim.apply_rotor_forces(np.full((2, 4), 5.0), 2)
    sim.apply_rotor_forces(np.full((2, 4), 5.0), 3)
    assert sim.saturated_rotor_commands == before + 5
    np.testing.assert_array_equal(sim.scene.data.ctrl[sim.scene.actuator_ids.reshape(-1)], 5.0)
