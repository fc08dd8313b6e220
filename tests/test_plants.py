"""The three plants: MuJoCo and the thesis' own models (3.26) and (3.27)-(3.30) (`mjdmc.sim.plant`)."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from mjdmc.apps.cli import main
from mjdmc.errors import ConfigError
from mjdmc.control.feedback.hold import PositionHold
from mjdmc.control.multiagent.team import build_team
from mjdmc.plant.scene import Obstacle, SceneConfig, build_scene
from mjdmc.plant.thesis_models import LinearModel, NonlinearModel, agent_states, initial_state
from mjdmc.plant.tilt import world_tilt
from mjdmc.run import load_scenario, simulate
from mjdmc.sim.distances import DistanceMonitor
from mjdmc.sim.loop import fly
from mjdmc.sim.plant import PLANTS, make_plant

ROOT = Path(__file__).resolve().parents[1]
THESIS = ROOT / "scenarios" / "thesis"


def _one_step_prediction_errors(plant: str, name: str = "case2", steps: int = 60,
                                initial_input: str = "hold") -> np.ndarray:
    """|predicted - measured| of every agent's and axis' output one control step ahead, (steps - 1, N, 4)."""
    scenario = load_scenario(THESIS / f"{name}.toml", [f"control.initial_input={initial_input}"])
    scene = build_scene(SceneConfig(starts=scenario.starts, obstacles=scenario.obstacles, timestep=scenario.timestep))
    team = build_team(scene.starts, np.array(scenario.adjacency), scenario.formation, scenario.control, scene.quad,
                      scenario.avoidance, scene.obstacle_centers, scene.obstacle_radii)
    sim = make_plant(plant, scene, scenario.control.sample_time, 2 * scenario.avoidance.safety_radius)
    predicted = []

    def record(t, states, inputs):  # after the step: values[0] predicts the output at t + delta
        predicted.append(team.dmc.predictions.values[:, :, 0].copy())

    traj = fly(sim, team, steps * scenario.control.sample_time, record).arrays()
    measured = np.concatenate([traj["position"], traj["euler"][:, :, 2:]], axis=2)  # outputs x, y, z, psi
    assert np.max(np.abs(np.diff(measured, axis=0))) > 0.1  # the team really moved
    return np.abs(np.array(predicted)[:-1] - measured[1:])


def test_dmc_one_step_prediction_is_exact_on_the_linear_plant():
    """The DMC predicts with the sampled closed loop of (3.27)-(3.30): on that plant its prediction of the
    next output is exact on every axis (within the first n_p steps, before the truncated step response
    matters), while on MuJoCo and on (3.26) it is not (thrust-tilt coupling (T/m) sin theta)."""
    linear = _one_step_prediction_errors("linear")
    assert linear.max(axis=(0, 1)) == pytest.approx(np.zeros(4), abs=1e-9)
    for plant in ("mujoco", "nonlinear"):
        assert _one_step_prediction_errors(plant).max() > 1e-3, plant
    # u^-(0) = 0 (the thesis files' reading): the prediction starts flat at the start, but the feedback
    # alone pulls each agent towards the origin, so x, y and psi (whose starts are off the origin) are
    # mispredicted while z (every agent starts at z = 0) stays exact
    zero = _one_step_prediction_errors("linear", initial_input="zero").max(axis=(0, 1))
    assert np.all(zero[[0, 1, 3]] > 1e-3) and zero[2] == pytest.approx(0.0, abs=1e-9)


def _step(kind: str, yaw: float, step=(0.5, 0.0, 0.5, 0.0), duration: float = 8.0) -> dict:
    scene = build_scene(SceneConfig(starts=((0.0, 0.0, 2.0, yaw),)))
    from mjdmc.control.feedback.state_feedback import StateFeedback, design_feedback

    feedback = StateFeedback(design_feedback(scene.quad.mass, scene.quad.gravity))
    target = np.array([[0.0, 0.0, 2.0, yaw]]) + np.array(step)
    return fly(make_plant(kind, scene), PositionHold(feedback, target), duration).arrays()


@pytest.mark.parametrize("yaw", [0.0, 0.5])
def test_the_three_plants_agree_on_a_small_step(yaw):
    """0.5 m in x and in z from hover: positions agree to 1 % of the step while the angles stay small."""
    runs = {kind: _step(kind, yaw) for kind in PLANTS}
    reference = runs["linear"]["position"]
    assert reference[-1, 0, 0] > 0.45 and reference[-1, 0, 2] > 2.45  # the step happened
    for kind, traj in runs.items():
        assert np.max(np.abs(traj["euler"][:, 0, :2])) < 0.02, kind
        assert np.max(np.abs(traj["position"] - reference)) < 0.01 * 0.5, kind


def _tilted(theta_w: float, phi_w: float, seconds: float = 1.0) -> dict[str, np.ndarray]:
    """Both models from rest at hover thrust with a fixed world tilt, after `seconds`."""
    h = 0.002
    s0 = initial_state(np.array([[0.0, 0.0, 10.0, 0.3]]))
    s0[0, 8], s0[0, 10] = theta_w, phi_w
    out = {}
    for model in (LinearModel(2.0, 9.81, h), NonlinearModel(2.0, 9.81, h)):
        s = s0.copy()
        for _ in range(int(round(seconds / h))):
            s = model.step(s, np.zeros((1, 4)))
        out[model.kind] = s[0]
    return out


def test_nonlinear_model_matches_the_linear_at_small_angles_and_not_at_large():
    small = _tilted(0.01, -0.01)
    dx = small["linear"][[0, 2]]
    assert np.all(np.abs(dx) > 0.04)  # x_ddot = +g theta, y_ddot = -g phi: 0.049 m each in 1 s
    assert np.sign(dx).tolist() == [1.0, 1.0]
    np.testing.assert_allclose(small["nonlinear"][[0, 2]], dx, rtol=1e-3)
    assert abs(small["nonlinear"][4] - 10.0) < 1e-3
    large = _tilted(1.0, 0.0)
    assert abs(large["nonlinear"][0] - large["linear"][0]) > 0.1 * abs(large["linear"][0])
    # (3.26) with constant tilt is constant acceleration: the closed form, RK4 exactly
    assert large["nonlinear"][0] == pytest.approx(0.5 * 9.81 * np.sin(1.0), rel=1e-9)
    assert large["nonlinear"][4] == pytest.approx(10.0 + 0.5 * 9.81 * (np.cos(1.0) - 1.0), rel=1e-9)
    tilted_y = _tilted(0.4, 0.6)["nonlinear"]
    assert tilted_y[2] == pytest.approx(-0.5 * 9.81 * np.cos(0.4) * np.sin(0.6), rel=1e-9)


def test_model_states_read_back_as_the_controllers_world_tilt():
    s = initial_state(np.array([[1.0, 2.0, 3.0, 0.7], [0.0, 0.0, 0.0, -1.2]]))
    s[:, 7:] = [[0.3, 0.05, -0.2, -0.04, 0.1], [-0.5, -0.1, 0.3, 0.2, -0.6]]  # psi_dot, theta, theta_dot, phi, ...
    states = agent_states(s)
    theta_w, phi_w, theta_w_dot, phi_w_dot = world_tilt(states.euler, states.euler_rates)
    np.testing.assert_allclose(np.column_stack([theta_w, theta_w_dot, phi_w, phi_w_dot]), s[:, 8:], atol=1e-15)
    np.testing.assert_array_equal(states.position, s[:, [0, 2, 4]])
    np.testing.assert_array_equal(states.euler[:, 2], s[:, 6])


@pytest.mark.parametrize("plant", PLANTS)
def test_metrics_name_the_plant_and_the_lowest_altitude(plant):
    result = simulate(load_scenario(THESIS / "case4.toml", [f"plant={plant}", "duration=1"]))
    m = result.metrics
    assert m["plant"] == plant
    assert m["min_altitude_m"] == pytest.approx(np.min(result.trajectory["position"][:, :, 2]), abs=5e-3)
    if plant != "mujoco":
        assert m["quad_contacts"] == m["obstacle_contacts"] == 0
        assert m["min_altitude_m"] >= 0.0  # at rest on z = 0, then climbing: no ground needed to stay up


@pytest.mark.parametrize("plant", PLANTS)
def test_every_plant_counts_the_time_inside_the_scenarios_own_safety_distance(plant):
    """2 r_s from `avoidance.safety_radius` on every plant: with r_s = 3 m Case 2's closest pair (4.7-4.8 m) is
    inside 6 m for the whole second; with the default 0.75 m it never is."""
    wide = simulate(load_scenario("thesis/case2", ["duration=1", f"plant={plant}", "avoidance.safety_radius=3"]))
    assert wide.metrics["min_pair_distance_m"] < 6.0
    assert wide.metrics["safety_violation_s"] == pytest.approx(1.0)
    default = simulate(load_scenario("thesis/case2", ["duration=1", f"plant={plant}"])).metrics
    assert default["min_pair_distance_m"] > 1.5 and default["safety_violation_s"] == 0.0


@pytest.mark.parametrize("plant", PLANTS)
def test_a_monitor_sees_every_physics_step_at_its_own_time(plant, feedback):
    """Two control periods under a position hold: a monitor gets each physics step's positions stamped k dt,
    k = 1 .. 2 x substeps, the last one the position the plant reports at its own clock."""
    scene = build_scene(SceneConfig(starts=((0.0, 0.0, 0.0, 0.0), (4.0, 0.0, 0.0, 0.0)), timestep=0.002))
    sim = make_plant(plant, scene, 0.05, 1.5)
    seen = []

    class Spy:
        def update_batch(self, times, positions):
            seen.append((np.array(times), np.array(positions)))

    sim.add_monitor(Spy())
    hold = PositionHold(feedback, np.array([[0.0, 0.0, 1.0, 0.0], [4.0, 0.0, 1.0, 0.0]]))
    for _ in range(2):
        sim.apply(hold.compute(sim.time, sim.observe()), sim.observe())
        sim.advance()
        np.testing.assert_allclose(seen[-1][1][-1], sim.observe().position, atol=1e-12)
    times = np.concatenate([t for t, _ in seen])
    np.testing.assert_allclose(times, 0.002 * np.arange(1, 51), rtol=0, atol=1e-12)
    assert sim.time == pytest.approx(0.1)


def test_bad_plant_exits_2_with_one_line_naming_the_key(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(THESIS / "case2.toml"), "--set", "plant=rigid", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    # the registered plants: the three built-in ones, and those a plug-in test of this process registered
    assert re.fullmatch(r"mjdmc: error: plant: expected one of the registered plants \[('\w+', )*'\w+'\], got 'rigid'",
                        err), err
    assert all(f"'{name}'" in err for name in ("linear", "mujoco", "nonlinear"))
    assert not out.exists()


def test_linear_plant_run_writes_figures_and_a_recording_without_ground(tmp_path):
    out, rrd = tmp_path / "out", tmp_path / "run.rrd"
    assert main(["run", str(THESIS / "case2.toml"), "--set", "plant=linear", "--duration", "2", "--out", str(out),
                 "--plots", "--rerun", str(rrd), "--quiet"]) == 0
    assert json.loads((out / "metrics.json").read_text())["plant"] == "linear"
    assert json.loads((out / "scenario.json").read_text())["plant"] == "linear"
    assert all((out / f"{name}.png").stat().st_size > 10_000 for name in ("trajectories_2d", "distances", "angles"))
    paths = set(RrdReader(str(rrd)).stream().collect().schema().entity_paths())
    assert "/world/quad_1" in paths and "/plots/distance/Q1-2" in paths
    assert "/world/ground" not in paths


def test_distance_monitor_counts_obstacle_time_and_the_lowest_altitude():
    scene = build_scene(SceneConfig(starts=((0, 0, 0, 0), (3, 0, 0, 0)), obstacles=(Obstacle((10.0, 0.0, 5.0), 2.0),)))
    monitor = DistanceMonitor(scene, 1.5)
    times = 0.002 * np.arange(1, 4)
    positions = np.array([[[0, 0, -0.5], [3, 0, 1]], [[0, 0, 0], [7.5, 0, 5]], [[0, 0, 0], [7.0, 0, 5]]], float)
    monitor.update_batch(times, positions)
    assert monitor.min_altitude == -0.5
    assert monitor.obstacle_violation_time == pytest.approx(0.002)  # clearance 0.5 < r_s = 0.75 once; 1.0 is not
    assert monitor.min_obstacle_clearance == pytest.approx(0.5)
    assert monitor.min_obstacle_pair == (2, 1) and monitor.min_obstacle_time == pytest.approx(0.004)
    wider = DistanceMonitor(scene, 1.5, obstacle_safety=1.2)  # a clearance of its own: both samples inside it
    wider.update_batch(times, positions)
    assert wider.obstacle_violation_time == pytest.approx(0.004)
    bare = DistanceMonitor(build_scene(SceneConfig(starts=((0, 0, 0, 0), (3, 0, 0, 0)))), 1.5)
    bare.update_batch(times, positions)  # no obstacles: nothing to report, as null in metrics.json
    assert bare.min_obstacle_clearance is None and bare.min_obstacle_pair is None and bare.min_obstacle_time is None


def test_a_plant_registered_with_a_factory_that_cannot_be_called_is_one_line_naming_it():
    from mjdmc.sim.plant import PlantCapabilities, register_plant

    with pytest.raises(ConfigError) as err:
        register_plant("no_factory", 5, capabilities=PlantCapabilities())
    assert str(err.value) == "plant 'no_factory': factory: expected a callable, got 5"


def test_a_plant_name_registered_already_is_refused_unless_replaced():
    from mjdmc.sim.plant import PlantCapabilities, plant_factory, register_plant

    def mujoco_again(*args):  # defined here, so forgotten after the test (tests/conftest.py)
        return plant_factory("mujoco")(*args)

    with pytest.raises(ConfigError) as err:
        register_plant("mujoco", mujoco_again, capabilities=PlantCapabilities())
    assert str(err.value) == "plant 'mujoco' is registered already (pass replace=True)"
    assert plant_factory("mujoco") is not mujoco_again
    register_plant("mujoco", mujoco_again, capabilities=PlantCapabilities(), replace=True)
    assert plant_factory("mujoco") is mujoco_again


def test_an_unknown_thesis_model_is_named_in_one_line():
    from mjdmc.plant.thesis_models import thesis_model

    with pytest.raises(ConfigError, match=r"^plant: expected one of \('linear', 'nonlinear'\), got 'mujoco2'$"):
        thesis_model("mujoco2", 2.0, 9.81, 0.002)


def test_a_plants_capabilities_read_as_what_is_true():
    from mjdmc.sim.plant import PlantCapabilities

    assert PlantCapabilities(rotors=True, air=True, ground=True, contacts=True, sensors="mujoco",
                             wrapped_angles=True).summary() == \
        "rotors, air, ground, contacts, sensors: mujoco, angles wrapped"
    assert PlantCapabilities(thesis_model=True).summary() == "thesis model, sensors: state, angles unwrapped"
