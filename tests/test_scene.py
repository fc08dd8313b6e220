import mujoco
import numpy as np
import pytest

from mjdmc import ConfigError, MjdmcError
from mjdmc.plant.scene import Obstacle, SceneConfig, build_scene
from mjdmc.plant.state import StateReader

THESIS_STARTS = ((2, 1, 0, 0), (-3, -7, 0, 0.1), (5, 5, 0, 0.4), (8, 0, 0, 0.5))


def test_scene_has_named_quads_obstacles_and_handles():
    scene = build_scene(SceneConfig(starts=THESIS_STARTS, obstacles=(Obstacle((2, -2, 8), 2.0),)))
    m = scene.model
    assert scene.n_agents == 4
    for i in range(4):
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, scene.body_ids[i]) == f"quad_{i + 1}/"
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, scene.actuator_ids[i, 0]) == f"quad_{i + 1}/rotor1"
        owned = np.flatnonzero(scene.geom_agent == i)
        assert len(owned) > 10
        assert all(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g).startswith(f"quad_{i + 1}/") for g in owned)
    k = np.flatnonzero(scene.geom_obstacle == 0)
    assert len(k) == 1 and m.geom_size[k[0], 0] == 2.0
    np.testing.assert_allclose(m.geom_pos[k[0]], (2, -2, 8))


def test_states_read_back_the_start_poses():
    scene = build_scene(SceneConfig(starts=THESIS_STARTS))
    s = StateReader(scene).read()
    starts = np.array(THESIS_STARTS, dtype=float)
    np.testing.assert_allclose(s.position, starts[:, :3], atol=1e-12)
    np.testing.assert_allclose(s.euler[:, 2], starts[:, 3], atol=1e-12)
    np.testing.assert_allclose(s.euler[:, :2], 0.0, atol=1e-12)


def test_safety_spheres_are_visual_only():
    scene = build_scene(SceneConfig(starts=THESIS_STARTS, safety_radius=0.75))
    m = scene.model
    safety = [g for g in range(m.ngeom) if (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "").endswith("safety")]
    assert len(safety) == 4
    assert all(m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0 and m.geom_size[g, 0] == 0.75 for g in safety)
    assert m.body_subtreemass[scene.body_ids[0]] == pytest.approx(2.0)


def test_sixty_four_quad_scene_builds_and_steps():
    starts = tuple((3.0 * (i % 8), 3.0 * (i // 8), 0.0, 0.0) for i in range(64))
    scene = build_scene(SceneConfig(starts=starts))
    assert scene.n_agents == 64 and scene.model.nu == 256
    scene.data.ctrl[:] = scene.quad.hover_thrust / 4
    for _ in range(100):
        mujoco.mj_step(scene.model, scene.data)
    z = StateReader(scene).read().position[:, 2]
    assert np.all(np.isfinite(z)) and np.all(np.abs(z) < 0.05)


@pytest.mark.parametrize("config, message", [
    (dict(starts=()), "expected at least 1 agent"),
    (dict(starts=((0, 0, 0, 0), (0.5, 0, 0, 0))), r"agents.1.start and agents.2.start are 0.500 m apart"),
    (dict(starts=((0, 0, 0),)), r"agents.start: expected \[x, y, z, psi\]"),
    (dict(starts=((0, 0, -1, 0),)), r"agents.1.start: z = -1.0 is below the ground"),
    (dict(starts=((0, 0, 0, 0),), obstacles=(Obstacle((5, 5, 5), 0.0),)), r"obstacles.1.radius: .* got 0.0"),
    (dict(starts=((0, 0, 0, 0),), obstacles=(Obstacle((5, 5, 5), -2.0),)), r"obstacles.1.radius: .* got -2.0"),
    (dict(starts=((2, -2, 7, 0),), obstacles=(Obstacle((2, -2, 8), 2.0),)),
     r"agents.1.start \[2.0, -2.0, 7.0\] is inside obstacles.1 \(centre \[2.0, -2.0, 8.0\], radius 2.0\)"),
    (dict(starts=((0, 0, 0, 0),), timestep=0.0), "physics.timestep: expected a positive number, got 0.0"),
])
def test_bad_input_raises_the_package_error_naming_the_value(config, message):
    with pytest.raises(ConfigError, match=message) as info:
        build_scene(SceneConfig(**config))
    assert isinstance(info.value, MjdmcError)
    assert "\n" not in str(info.value)


def test_scene_uses_the_requested_timestep():
    # the robot file carries its own <option timestep>; the scene's must win
    for timestep in (1 / 240, 0.001):
        scene = build_scene(SceneConfig(starts=((0.0, 0.0, 0.0, 0.0), (3.0, 0.0, 0.0, 0.0)), timestep=timestep))
        assert scene.model.opt.timestep == timestep


ENVIRONMENT_PROBE = """
import json, os
FIRST
before = dict(os.environ)
import mjdmc
from mjdmc.plant.scene import SceneConfig, build_scene
from mjdmc.scenario import load_scenario
scenario = load_scenario("thesis/case2")
build_scene(SceneConfig(starts=scenario.starts, obstacles=scenario.obstacles, timestep=scenario.timestep))
import mujoco
print(json.dumps({"unchanged": dict(os.environ) == before, "gl_context": hasattr(mujoco, "GLContext")}))
"""


@pytest.mark.parametrize("mujoco_gl", [None, "egl"])
def test_importing_loading_and_building_leave_the_environment_alone(mujoco_gl):
    """os.environ is the user's after `import mjdmc`, a scenario and a scene; MuJoCo's renderer keeps its GL
    context (MUJOCO_GL unset: GLFW, as MuJoCo chooses), and PyMJCF's import stays quiet without a display.
    With MUJOCO_GL = "egl" the user imports MuJoCo first: MuJoCo's import sets PYOPENGL_PLATFORM itself."""
    import json
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    if mujoco_gl is not None:
        env["MUJOCO_GL"] = mujoco_gl
    probe = ENVIRONMENT_PROBE.replace("FIRST", "" if mujoco_gl is None else "import mujoco")
    done = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0 and done.stderr == "", done.stderr
    assert json.loads(done.stdout) == {"unchanged": True, "gl_context": True}


@pytest.mark.parametrize("obstacle, message", [
    (Obstacle((0.0, np.nan, 3.0), 1.0), "obstacles.2.center: expected finite numbers [m], got [0.0, nan, 3.0]"),
    (Obstacle((0.0, 9.0, 3.0), 1.0, velocity=(np.inf, 0.0, 0.0)),
     "obstacles.2.velocity: expected finite numbers [m/s], got [inf, 0.0, 0.0]"),
    (Obstacle((0.0, 9.0, 3.0), -1.0), "obstacles.2.radius: expected a positive number, got -1.0"),
])
def test_a_scene_built_in_python_names_the_obstacle_and_field_it_refuses(obstacle, message):
    """A scenario file refuses these first; a scene built in Python says the same in its own words."""
    with pytest.raises(ConfigError) as err:
        build_scene(SceneConfig(starts=((0.0, 0.0, 0.0, 0.0),), obstacles=(Obstacle((9.0, 0.0, 3.0), 1.0), obstacle)))
    assert str(err.value) == message
