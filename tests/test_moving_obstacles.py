"""Spheres that move at constant velocity (`[[obstacles]] velocity`): where MuJoCo has them, what the distance
monitor sees, what the agents know, how the rules avoid them, and the outputs that show them."""

import dataclasses

import numpy as np
import pytest

from mjdmc.apps.cli import main
from mjdmc.control.avoidance import AvoidanceConfig, Knowledge, RuleContext, avoidance_rule
from mjdmc.control.avoidance.rules import MovingSpheres, sampled_steps
from mjdmc.control.messages import Broadcasts
from mjdmc.control.multiagent.network import Network
from mjdmc.plant.scene import Obstacle, SceneConfig, build_scene
from mjdmc.run import load_scenario, simulate
from mjdmc.sim.moving_obstacles import ObstacleSensor
from mjdmc.sim.stepping import Simulation
from tests.scenario_texts import hovering_agent

#: one agent hovering at 5 m; a sphere of 1 m crossing its position at 2 m/s along x, 0.3 m off in y, at t = 3 s
CROSSING = hovering_agent("crossing", 5.0, """[[obstacles]]
center = [-6.0, 0.3, 5.0]
radius = 1.0
velocity = [2.0, 0.0, 0.0]
""", avoidance="""[avoidance]
method = "separating"
""")


def _file(tmp_path, text=CROSSING):
    path = tmp_path / "crossing.toml"
    path.write_text(text)
    return path


def test_the_mocap_sphere_is_where_velocity_times_time_says_at_every_physics_step():
    c, v = np.array([-8.0, 0.3, 5.0]), np.array([2.0, -0.5, 0.25])
    scene = build_scene(SceneConfig(starts=((0.0, 0.0, 0.0, 0.0),), obstacles=(
        Obstacle(tuple(c), 1.0, tuple(v)), Obstacle((5.0, 5.0, 5.0), 1.0))))
    sim = Simulation(scene)
    geom = [int(np.flatnonzero(scene.geom_obstacle == k)[0]) for k in (0, 1)]  # moving, static
    seen = []
    sim.before_step.append(lambda: seen.append((scene.data.time, scene.data.mocap_pos[0].copy())))
    for _ in range(3):  # 75 physics steps
        sim.advance()
        step_start = scene.data.time - scene.model.opt.timestep
        # the geom the last step collided with stood at c + v t of that step's start
        np.testing.assert_allclose(scene.data.geom_xpos[geom[0]], c + v * step_start, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(scene.data.geom_xpos[geom[1]], [5.0, 5.0, 5.0])
    assert len(seen) == 3 * sim.substeps
    for t, p in seen:
        np.testing.assert_allclose(p, c + v * t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(scene.obstacle_centers_at(seen[-1][0]), [c + v * seen[-1][0], [5.0, 5.0, 5.0]])


@pytest.mark.parametrize("plant", ["mujoco", "linear"])
def test_the_clearance_monitor_sees_the_moving_sphere_at_the_physics_rate(tmp_path, plant):
    """Without avoidance the sphere passes 0.3 m off the agent's centre: the monitor's least clearance
    is the brute-force minimum over every physics step of |p - (c + v t)| - R, in MuJoCo and on the
    thesis' models."""
    scenario = load_scenario(_file(tmp_path), ["avoidance.method=none", f"plant={plant}"])

    import mjdmc.sim.plant

    samples = dataclasses.make_dataclass("Samples", [("times", list), ("positions", list)])([], [])
    original = mjdmc.sim.plant.make_plant

    def plant(*args, **kwargs):
        """The plant, its distance monitor's samples kept."""
        p = original(*args, **kwargs)
        update = p.distances.update_batch

        def keep(times, positions):
            samples.times.append(times.copy())
            samples.positions.append(positions.copy())
            update(times, positions)

        p.distances.update_batch = keep
        return p

    mjdmc.sim.plant.make_plant = plant
    try:
        result = simulate(scenario)
    finally:
        mjdmc.sim.plant.make_plant = original
    t, p = np.concatenate(samples.times), np.concatenate(samples.positions)[:, 0]
    assert len(t) == 5 / 0.002 and np.allclose(np.diff(t), 0.002)
    moving = np.linalg.norm(p - (np.array([-6.0, 0.3, 5.0]) + np.outer(t, [2.0, 0.0, 0.0])), axis=1) - 1.0
    still = np.linalg.norm(p - [-6.0, 0.3, 5.0], axis=1) - 1.0
    m = result.metrics
    assert m["min_obstacle_clearance_m"] == pytest.approx(moving.min(), abs=1e-12)
    assert m["min_obstacle_clearance_m"] < 0.5 < still.min()  # it hit; a sphere left at its start is far away
    assert m["obstacle_violation_s"] == pytest.approx(0.002 * np.count_nonzero(moving < 0.75), abs=1e-9)
    if plant == "mujoco":
        assert m["obstacle_contacts"] > 0  # the control run: without avoidance the sphere hits the agent


@pytest.mark.parametrize("method", ["separating", "case4"])
def test_the_rules_avoid_a_sphere_crossing_a_hovering_agent(tmp_path, method):
    overrides = [f"avoidance.method={method}"] + (["avoidance.distance=3.0"] if method == "case4" else [])
    m = simulate(load_scenario(_file(tmp_path), overrides)).metrics
    assert m["obstacle_contacts"] == 0 and m["obstacle_violation_s"] == 0
    assert m["min_obstacle_clearance_m"] >= 0.75


def test_both_engines_fly_moving_spheres_and_their_noisy_readings_alike(tmp_path):
    text = CROSSING.replace("goals = [[0.0, 0.0, 5.0]]", "goals = [[0.0, 0.0, 5.0], [0.0, 3.0, 5.0]]").replace(
        "adjacency = [[0]]", "adjacency = [[0, 1], [1, 0]]").replace(
        "[[obstacles]]", '[[agents]]\nstart = [0.0, 3.0, 5.0, 0.0]\n[sensing]\nposition_noise = 0.05\n'
                         'velocity_noise = 0.05\nestimator = "kalman"\n[[obstacles]]')
    runs = [simulate(load_scenario(_file(tmp_path, text), ["duration=2", f"control.engine={e}"])).trajectory
            for e in ("batched", "per_agent")]
    np.testing.assert_array_equal(runs[0]["position"], runs[1]["position"])


def test_the_agents_read_moving_spheres_with_the_sensing_noise_and_only_within_range():
    scene = build_scene(SceneConfig(starts=((0.0, 0.0, 0.0, 0.0), (30.0, 0.0, 0.0, 0.0)),
                                    obstacles=(Obstacle((-8.0, 0.0, 5.0), 1.0, (2.0, 0.0, 0.0)),)))
    sensor = ObstacleSensor(scene, position_noise=0.05, velocity_noise=0.02, seed=4)
    readings = [sensor.read(1.5, np.zeros((2, 3))) for _ in range(2000)]
    centers, velocities = np.array([r[0] for r in readings]), np.array([r[1] for r in readings])
    assert centers.shape == (2000, 2, 1, 3)
    np.testing.assert_allclose(centers.mean(axis=0), [[[-5.0, 0.0, 5.0]]] * 2, atol=0.006)
    np.testing.assert_allclose(centers.std(axis=0), 0.05, rtol=0.1)
    np.testing.assert_allclose(velocities.std(axis=0), 0.02, rtol=0.1)
    assert not np.array_equal(centers[0, 0], centers[0, 1])  # each agent its own reading
    noise = velocities - [2.0, 0.0, 0.0]  # each agent and component its own velocity noise, uncorrelated
    assert np.abs(np.corrcoef(noise.reshape(2000, -1).T) - np.eye(6)).max() < 0.1
    again = ObstacleSensor(scene, position_noise=0.05, velocity_noise=0.02, seed=4).read(1.5, np.zeros((2, 3)))
    np.testing.assert_array_equal(again[0], readings[0][0])  # seeded
    from mjdmc.control.multiagent.team import dmc_controller

    scenario = load_scenario("thesis/baseline", ["avoidance.method=separating", "control.initial_input=hold",
                                                  "avoidance.bound=prediction"])
    scenario = dataclasses.replace(scenario, starts=scene.starts[:, :4].tolist(), adjacency=((0, 1), (1, 0)),
                                   formation=dataclasses.replace(scenario.formation, shape="ring"))
    team = dmc_controller(scenario, scene)
    known = team._sense_moving(0.0, scene.starts[:, :3]).known  # the sphere's surface 7 m / 37 m away, range 12 m
    assert known.tolist() == [[True], [False]]


def test_the_separating_rule_poses_its_planes_on_the_spheres_predicted_centres():
    config = AvoidanceConfig("separating", params={"reserve": 0.0}, neighbours="range", sensing_range=20.0)
    rule = avoidance_rule("separating").factory(config, RuleContext(1, 30, 0.05, np.zeros((0, 3)), np.zeros(0)))
    plan = np.repeat([[0.0], [0.0], [5.0]], 30, axis=1)[None]  # hovering at (0, 0, 5)
    sent = Broadcasts(plan[:, :, 0], np.zeros(1), 0.0, prediction=plan)
    c, v = np.array([-3.0, 0.5, 5.0]), np.array([2.0, 0.0, 0.0])
    moving = MovingSpheres(c[None, None], v[None, None], np.array([1.0]), np.array([[True]]))
    k = Knowledge(np.array([0]), 0.0, plan[:, :, 0], np.zeros((1, 3)), plan, Network.deliver_within(
        np.array([0]), sent, 20.0), np.zeros((0, 3)), np.zeros(0), plan, moving)
    rows = rule.rows(k)
    steps = sampled_steps(30, 0.2)
    assert rows.first.tolist() == steps.tolist()
    stiffness = np.linalg.norm(rows.weights, axis=1)
    normal = rows.weights / stiffness[:, None]
    center = c + np.outer(steps * 0.05, v)  # where the sphere will be at each step
    expected = (plan[0, :, 0] - center) / np.linalg.norm(plan[0, :, 0] - center, axis=1)[:, None]
    np.testing.assert_allclose(normal, expected, atol=1e-12)
    # each row: the plane tangent to the sphere there, pushed out by the buffer (r_s at least)
    surface = np.sum(normal * center, axis=1) + 1.0
    assert np.all(rows.lower / stiffness - surface >= 0.75 - 1e-12)


def test_bad_velocities_exit_2_with_one_line_naming_the_key(tmp_path, capsys):
    for value, message in (("[1.0, 2.0]", "obstacles.1.velocity: expected a list of 3 numbers, got 2"),
                           ('"fast"', "obstacles.1.velocity: expected a list of 3 numbers, got 'fast'"),
                           ("[1.0, nan, 0.0]", "obstacles.1.velocity: expected a list of 3 numbers, got [1.0, nan")):
        out = tmp_path / "out"
        assert main(["run", str(_file(tmp_path)), "--set", f"obstacles.1.velocity={value}", "--out", str(out),
                     "--quiet"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err, err
        assert not out.exists()


def test_a_static_sphere_stays_a_world_geom():
    """velocity 0 (or none) builds the scene as before: no mocap body."""
    scene = build_scene(SceneConfig(starts=((0.0, 0.0, 0.0, 0.0),), obstacles=(
        Obstacle((5.0, 5.0, 5.0), 1.0), Obstacle((-5.0, 5.0, 5.0), 1.0, (0.0, 0.0, 0.0)))))
    assert scene.model.nmocap == 0 and scene.obstacle_mocap.tolist() == [-1, -1]
    assert len(scene.moving_obstacles) == 0


def test_case4_takes_table_5_1_in_the_frame_of_a_moving_sphere():
    """Case 4's rows for a sphere that moves: Table 5.1 (horizontal rows) on the relative prediction
    x_hat - c(k), from its first conflict step, shifted back by the sphere's predicted coordinate c_a(k)
    at every step k."""
    from mjdmc.control.avoidance.table_5_1 import shape_bounds

    n_p, dt = 60, 0.05
    config = AvoidanceConfig("case4", distance=3.0)
    rule = avoidance_rule("case4").factory(config, RuleContext(1, n_p, dt, np.zeros((0, 3)), np.zeros(0)))
    prediction = np.repeat([[0.0], [0.2], [5.0]], n_p, axis=1)[None]  # hovering
    c, v = np.array([-6.0, 0.0, 5.5]), np.array([2.0, 0.0, 0.0])
    moving = MovingSpheres(c[None, None], v[None, None], np.array([1.0]), np.array([[True]]))
    sent = Broadcasts(prediction[:, :, 0], np.zeros(1), 0.0)
    k = Knowledge(np.array([0]), 0.0, prediction[:, :, 0], np.zeros((1, 3)), prediction,
                  Network(np.zeros((1, 1))).deliver(np.array([0]), sent), np.zeros((0, 3)), np.zeros(0), None, moving)
    rows = rule.rows(k)
    center = c + np.outer(np.arange(1, n_p + 1) * dt, v)  # (n_p, 3)
    relative = prediction[0].T - center
    first = np.flatnonzero(np.linalg.norm(relative, axis=1) - 1.0 <= 3.0)[0]
    for axis in range(3):
        low, high = shape_bounds(relative[first, axis], relative[-1, axis], False)
        mine = np.flatnonzero(rows.weights[:, axis] == 1.0)
        assert rows.first[mine].tolist() == list(range(1, n_p + 1)) and np.array_equal(rows.first, rows.last)
        np.testing.assert_allclose(rows.lower[mine], low + center[:, axis], rtol=0, atol=1e-12)
        np.testing.assert_allclose(rows.upper[mine], high + center[:, axis], rtol=0, atol=1e-12)
    # x: the sphere comes on (the relative x falls), so the agent is floored ahead of it, more at each step
    x = np.flatnonzero(rows.weights[:, 0] == 1.0)
    assert np.all(np.isinf(rows.upper[x])) and np.all(np.diff(rows.lower[x]) > 0)
