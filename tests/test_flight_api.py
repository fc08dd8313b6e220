"""`mjdmc.flight.Flight`: the steppable run against a loop assembled by hand, episodes and seeds, the
caller's overrides, the plants' declared hooks, and the environments flying every realism key."""

import numpy as np
import pytest

from mjdmc.control.multiagent.team import build_team, dmc_controller
from mjdmc.envs import parallel_env
from mjdmc.errors import ConfigError, MjdmcError
from mjdmc.flight import Flight
from mjdmc.plant.scene import SceneConfig, build_scene
from mjdmc.run import load_scenario, simulate
from mjdmc.sim.loop import Override, fly
from mjdmc.sim.plant import make_plant

CASE2 = "thesis/case2"
PHYSICAL = ("time", "position", "velocity", "euler", "inputs", "rotor_forces")
REALISM = ["sensing.position_noise=0.05", "sensing.velocity_noise=0.05", "sensing.estimator=kalman",
           "communication.delay=0.1", "communication.loss=0.2", "physics.wind=[2.0, 0.0, 0.0]", "physics.gust=0.5"]


def test_a_flight_flies_as_the_loop_assembled_by_hand():
    """The reference: the scene, plant, team and `fly` put together here, as a user of the sim layer would."""
    scenario = load_scenario(CASE2, ["duration=1.5"])
    scene = build_scene(SceneConfig(starts=scenario.flown_starts(), obstacles=scenario.obstacles,
                                    timestep=scenario.timestep, safety_radius=scenario.avoidance.safety_radius))
    plant = make_plant(scenario.plant, scene, control_period=scenario.control.sample_time,
                       safety_distance=2 * scenario.avoidance.safety_radius, mixer=scenario.mixer)
    team = build_team(scene.starts, np.array(scenario.adjacency), scenario.formation, scenario.control, scene.quad,
                      scenario.avoidance, scene.obstacle_centers, scene.obstacle_radii)
    ref = fly(plant, team, scenario.duration).arrays()
    flight = Flight(scenario)
    flight.reset()
    records = []
    while not flight.done:
        records.append(flight.step())
    traj = flight.result().trajectory
    assert len(records) == flight.steps == 30
    for key in PHYSICAL:
        assert np.array_equal(traj[key], ref[key]), key
    assert np.array_equal(records[7].inputs, ref["inputs"][7]) and records[7].time == ref["time"][7]
    assert traj["constraint_active"].any()  # Case 2's rows were posed: the comparison covers them


def test_episodes_repeat_exactly_and_a_seed_replaces_the_scenarios():
    scenario = load_scenario(CASE2, ["duration=0.5", "start_jitter=0.1"])
    flight = Flight(scenario)
    runs = []
    for seed in (None, None, 5):
        flight.reset(seed)
        while not flight.done:
            flight.step()
        runs.append(flight.result())
    assert np.array_equal(runs[0].trajectory["position"], runs[1].trajectory["position"])
    assert runs[2].scenario.seed == 5 and runs[0].scenario.seed == scenario.seed
    assert not np.array_equal(runs[0].trajectory["position"][0], runs[2].trajectory["position"][0])
    assert np.array_equal(runs[0].trajectory["position"], simulate(scenario).trajectory["position"])


def test_a_controller_object_flies_one_episode_and_a_factory_every_one():
    scenario = load_scenario(CASE2, ["duration=0.1"])
    flight = Flight(scenario, controller=lambda sc, scene, links: dmc_controller(sc, scene, links))
    for _ in range(2):
        flight.reset()
        flight.step()
    built = build_scene(SceneConfig(starts=scenario.flown_starts()))
    once = Flight(scenario, controller=dmc_controller(scenario, built))
    once.reset()
    with pytest.raises(MjdmcError, match="flies one episode"):
        once.reset()
    with pytest.raises(ConfigError, match="controller: expected a TeamController or a factory"):
        Flight(scenario, controller=3)


def test_the_steps_are_refused_out_of_order():
    flight = Flight(load_scenario(CASE2, ["duration=0.1"]))
    with pytest.raises(MjdmcError, match="call reset"):
        flight.step()
    flight.reset()
    flight.step(), flight.step()
    assert flight.done and flight.time == pytest.approx(0.1)
    with pytest.raises(MjdmcError, match="flown its 2 control periods"):
        flight.step()
    with pytest.raises(ConfigError, match="duration: expected a whole number"):
        Flight(load_scenario(CASE2, ["duration=0.07"]))


def test_an_override_holds_the_callers_inputs_for_its_agents_only():
    scenario = load_scenario(CASE2, ["duration=0.5"])
    ref = simulate(scenario).trajectory
    flight = Flight(scenario)
    flight.reset()
    mine = np.array([[0.5, -0.5, 1.0, 0.1]])
    record = flight.step(Override(np.array([2]), mine))
    assert np.array_equal(record.inputs[2], mine[0])
    assert np.array_equal(record.inputs[[0, 1, 3]], ref["inputs"][0][[0, 1, 3]])
    for bad, key in ((Override(np.array([4]), mine), "override.agents"),
                     (Override(np.array([1]), np.ones((1, 3))), "override.inputs"),
                     (Override(np.array([1]), mine, rotor_forces=np.full((1, 4), np.nan)), "override.rotor_forces")):
        with pytest.raises(ConfigError, match=key):
            flight.step(bad)


def test_a_hovering_agent_keeps_its_failsafe_whatever_the_override():
    scenario = load_scenario(CASE2, ["duration=0.3", 'faults=[{agent = 2, time = 0.0, kind = "hover"}]'])
    flight = Flight(scenario)
    flight.reset()
    record = flight.step(Override(np.array([1]), np.array([[5.0, 5.0, 5.0, 5.0]])))
    assert not np.allclose(record.inputs[1], 5.0)


def test_the_thesis_models_refuse_a_physics_step_hook_and_feed_monitors():
    scenario = load_scenario(CASE2, ["duration=0.1", "plant=linear"])
    scene = build_scene(SceneConfig(starts=scenario.flown_starts()))
    plant = make_plant("linear", scene)
    with pytest.raises(ConfigError, match="plant: 'linear' has no physics bodies"):
        plant.add_before_step(lambda: None)
    seen = []

    class Watch:
        def update_batch(self, times, positions):
            seen.append((times.copy(), positions.copy()))

    plant.add_monitor(Watch())
    plant.apply(np.zeros((4, 4)), plant.observe())
    plant.advance()
    assert len(seen) == 1 and seen[0][1].shape == (plant.substeps, 4, 3)
    assert seen[0][0][-1] == pytest.approx(plant.time)


def test_the_mujoco_plants_hooks_run_before_every_physics_step_in_order():
    scenario = load_scenario(CASE2, ["duration=0.1"])
    plant = make_plant("mujoco", build_scene(SceneConfig(starts=scenario.flown_starts())))
    calls = []
    plant.add_before_step(lambda: calls.append(("a", plant.scene.data.time)))
    plant.add_before_step(lambda: calls.append(("b", plant.scene.data.time)))
    plant.advance()
    assert [c[0] for c in calls] == ["a", "b"] * plant.substeps
    assert calls[-1][1] == pytest.approx(plant.control_period - plant.scene.model.opt.timestep)


def test_the_environment_flies_every_realism_key_as_simulate_does():
    """Every agent by DMC inside the environment, under noise with the Kalman filter, delay, loss, wind and
    gusts, and a rotor failure: the same run as `mjdmc run`'s."""
    scenario = load_scenario(CASE2, ["duration=1.5", *REALISM,
                                     'faults=[{agent = 3, time = 1.0, kind = "motor_out"}]'])
    ref = simulate(scenario)
    env = parallel_env(scenario, dmc_agents=["q1", "q2", "q3", "q4"])
    env.reset()
    for _ in range(env.steps):
        try:
            env.step({})
        except MjdmcError:  # the episode ended: the failed agent flipped
            break
    traj = env.trajectory()
    flown = len(traj["time"])
    assert flown > 1.0 / scenario.control.sample_time  # past the fault's time
    for key in PHYSICAL + ("estimated_position",):
        assert np.array_equal(traj[key], ref.trajectory[key][:flown]), key
    metrics = env.metrics()
    assert metrics["messages"]["lost"] > 0 and metrics["messages"]["sent"] == ref.metrics["messages"]["sent"] * \
        flown // len(ref.trajectory["time"])
    assert metrics["faults"] == ref.metrics["faults"] and metrics["faults"][0]["applied"]
    assert metrics["estimation_error"]["position_rms_m"] > 0.01


def test_the_callers_agents_observe_what_the_sensors_report():
    scenario = load_scenario(CASE2, ["duration=0.5", "sensing.position_noise=0.2"])
    env = parallel_env(scenario, dmc_agents=["q1", "q2", "q3"])
    observations, _ = env.reset(seed=3)
    true = env.state().reshape(4, 12)[3, :3]
    seen = observations["q4"][:3]
    assert 0.01 < np.linalg.norm(seen - true) < 2.0  # a noisy fix, not the true position
    observations, *_ = env.step({"q4": np.zeros(4)})
    assert np.linalg.norm(observations["q4"][:3] - env.state().reshape(4, 12)[3, :3]) > 0.01


def test_a_radio_needs_agents_that_send_through_it():
    scenario = load_scenario(CASE2, ["duration=0.5", "communication.loss=0.2"])
    with pytest.raises(ConfigError, match="communication: no agent of this environment flies by DMC"):
        parallel_env(scenario)
    parallel_env(scenario, dmc_agents=["q1"]).reset()  # the DMC agent's messages go through it
