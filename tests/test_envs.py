"""The PettingZoo and Gymnasium environments: the APIs' own checkers, mixed teams flying exactly as
`simulate`, our DMC as a policy, seeding, termination, truncation, rewards and bad input."""

import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

from mjdmc.envs import DmcPolicy, gym_env, parallel_env
from mjdmc.envs.actions import axis_inputs_of_forces
from mjdmc.envs.reward import SAFETY_PENALTY
from mjdmc.errors import ConfigError, MjdmcError
from mjdmc.plant.actuation import Actuation
from mjdmc.plant.quad import load_quad_params
from mjdmc.plant.state import AgentStates
from mjdmc.run import load_scenario, simulate

ROOT = Path(__file__).resolve().parents[1]
ALL = ["q1", "q2", "q3", "q4"]
PHYSICAL = ("position", "velocity", "euler", "inputs", "rotor_forces")
TELEMETRY = ("desired", "constraint_active")  # what only our DMC agents report

SOLO = """
name = "solo"
duration = {duration}
start_jitter = 0.05
{extra}
[formation]
shape = "ring"
radius = 2.0
altitude = 3.0

[topology]
adjacency = [{adjacency}]
{agents}
"""


def scenario_file(tmp_path, starts, duration=2.0, extra=""):
    """A scenario of len(starts) agents wired as a chain (agent i receives from i - 1; the first is the root)."""
    n = len(starts)
    rows = [[1 if j == i - 1 else 0 for j in range(n)] for i in range(n)]
    text = SOLO.format(duration=duration, extra=extra, adjacency=", ".join(str(r) for r in rows),
                       agents="".join(f"\n[[agents]]\nstart = {list(s)}\n" for s in starts))
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return load_scenario(path)


@pytest.fixture(scope="module")
def case2():
    """Case 2 for 4 s (its output constraints switch on from 0.2 s) and its run by `simulate`."""
    scenario = load_scenario("thesis/case2", ["duration=4"])
    return scenario, simulate(scenario).trajectory


def fly(env, policy=None):
    observations, _ = env.reset()
    while True:
        actions = {a: policy[a](observations[a]) for a in env.agents} if policy else {}
        observations, rewards, terminations, truncations, infos = env.step(actions)
        if env.steps == len(env.trajectory()["time"]) or any(terminations.values()):
            return env.trajectory(), infos


def deviation(traj, ref, keys=PHYSICAL):
    """The largest difference between two runs' time series `keys`."""
    return max(float(np.max(np.abs(traj[k].astype(float) - ref[k].astype(float)))) for k in keys)


def test_parallel_env_passes_pettingzoo_api_test():
    scenario = load_scenario("thesis/case2", ["duration=2", "start_jitter=0.01"])
    parallel_api_test(parallel_env(scenario), num_cycles=40)
    parallel_api_test(parallel_env(scenario, action="rotor", dmc_agents=["q2"]), num_cycles=40)


@pytest.mark.parametrize("action", ["axis", "rotor"])
def test_gym_env_of_a_one_agent_scenario_passes_check_env(tmp_path, action):
    env = gym_env(scenario_file(tmp_path, [(1.0, -1.0, 0.0, 0.2)]), action=action)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its advice: normalised action spaces, finite observation bounds
        check_env(env)
    assert env.observation_space.shape == (12,) and env.action_space.shape == (4,)


def test_gym_env_among_dmc_agents_passes_check_env():
    env = gym_env(load_scenario("thesis/case2", ["duration=2"]), dmc_agents=["q2", "q3", "q4"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env)
    assert env.agent == "q1"


def test_all_four_agents_by_dmc_agents_fly_case2_as_simulate(case2):
    scenario, ref = case2
    env = parallel_env(scenario, dmc_agents=ALL)
    assert env.possible_agents == [] and env.dmc_agents == ALL
    traj, _ = fly(env)
    assert ref["constraint_active"].any()  # the avoidance rule read the messages
    assert len(traj["time"]) == len(ref["time"]) == 80
    assert deviation(traj, ref, PHYSICAL + TELEMETRY) <= 1e-9
    assert env.metrics()["final_formation_error_m"] == pytest.approx(simulate(scenario).metrics[
        "final_formation_error_m"], abs=1e-9)
    with pytest.raises(MjdmcError, match="episode is over"):
        env.step({})


def test_four_dmc_policies_fly_case2_as_simulate(case2):
    """Our DMC as policy objects, fed nothing but each agent's observation, fly as `simulate`'s team started
    at the poses measured at t = 0: a policy's start pose is its first observation, whose yaw MuJoCo's
    quaternion gives back to rounding (0.39999999999999997 rad for the file's 0.4), and Case 2's switching
    rows carry a start 6e-17 rad apart to 5 N within 2 s."""
    from mjdmc.control.multiagent.team import build_team
    from mjdmc.plant.scene import SceneConfig, build_scene
    from mjdmc.plant.state import StateReader

    scenario, _ = case2
    scene = build_scene(SceneConfig(starts=scenario.flown_starts(), obstacles=scenario.obstacles))
    measured = StateReader(scene).read()
    starts = np.column_stack([measured.position, measured.euler[:, 2]])
    assert np.abs(starts - np.array(scenario.flown_starts())).max() < 1e-15
    team = build_team(starts, np.array(scenario.adjacency), scenario.formation, scenario.control, scene.quad,
                      scenario.avoidance)
    ref = simulate(scenario, controller=team).trajectory
    env = parallel_env(scenario)
    traj, _ = fly(env, {a: DmcPolicy(scenario, a) for a in ALL})
    assert deviation(traj, ref) <= 1e-8


def test_a_caller_agent_among_dmc_agents_is_heard_and_flown(case2):
    """q1 flown by the caller (here: by a DmcPolicy) among three DMC agents: the same run again, so the
    DMC agents received q1's messages and q1's actions went to q1."""
    scenario, ref = case2
    env = parallel_env(scenario, dmc_agents=["q2", "q3", "q4"])
    assert env.agents == [] and env.possible_agents == ["q1"]
    traj, infos = fly(env, {"q1": DmcPolicy(scenario, "q1")})
    assert deviation(traj, ref) <= 1e-8
    metrics = infos["q1"]["metrics"]
    assert metrics["dmc_agents"] == ["q2", "q3", "q4"] and metrics["caller_agents"] == ["q1"]
    assert np.isnan(traj["solve_time"][:, 0]).all() and not np.isnan(traj["solve_time"][:, 1:]).any()


def test_rotor_actions_fly_as_axis_actions():
    """Rotor forces made by our mixer from the DMC's axis inputs fly the same run, to rounding (the
    policy's body rates come from the observed Euler rates; on Case 2 the avoidance rule amplifies
    that rounding to about 0.6 mm in 4 s, so the baseline is flown)."""
    scenario = load_scenario("thesis/baseline", ["duration=4"])
    ref = simulate(scenario).trajectory
    env = parallel_env(scenario, action="rotor")
    traj, _ = fly(env, {a: DmcPolicy(scenario, a, action="rotor") for a in ALL})
    assert deviation(traj, ref) <= 1e-9


def test_axis_inputs_of_forces_inverts_the_actuation():
    quad = load_quad_params()
    rng = np.random.default_rng(3)
    n = 50
    euler = rng.uniform(-0.5, 0.5, (n, 3)) * [1, 1, 6]
    rates = rng.uniform(-1, 1, (n, 3))
    from mjdmc.plant.actuation import euler_to_body

    states = AgentStates(np.zeros((n, 3)), np.zeros((n, 3)), euler, rates, euler_to_body(euler, rates))
    u = rng.uniform(-1, 1, (n, 4)) * [3, 3, 5, 3]
    mix = Actuation(quad).rotor_forces(u, states)
    assert not mix.saturated.any()
    assert np.allclose(axis_inputs_of_forces(mix.forces, states, quad), u, atol=1e-9)


def test_observations_hold_the_own_state_and_the_neighbours_messages():
    env = parallel_env(load_scenario("thesis/case2", ["duration=1"]))
    observations, _ = env.reset()
    obs = observations["q2"]
    starts = np.array(env.scenario.starts)
    assert env.layout.slots == 2 and obs.shape == (12 + 5 * 2,)
    assert np.allclose(obs[0:3], starts[1, :3]) and np.isclose(obs[8], starts[1, 3])
    assert env.message_senders("q2") == ["q1", "q3"]  # a_21 = a_23 = 1
    assert np.allclose(obs[12:16], [*starts[0, :3], starts[0, 3]])
    assert np.allclose(obs[16:20], [*starts[2, :3], starts[2, 3]])
    assert np.array_equal(obs[20:22], [1, 1])
    assert obs in env.observation_space("q2")


def test_padding_slots_are_masked(tmp_path):
    scenario = scenario_file(tmp_path, [(0, 0, 0, 0), (3, 0, 0, 0), (0, 3, 0, 0)])
    text = (tmp_path / "scenario.toml").read_text().replace("[[0, 0, 0], [1, 0, 0], [0, 1, 0]]",
                                                            "[[0, 0, 0], [1, 0, 0], [1, 1, 0]]")
    (tmp_path / "scenario.toml").write_text(text)
    env = parallel_env(load_scenario(tmp_path / "scenario.toml"))
    observations, _ = env.reset()
    assert env.layout.slots == 2
    assert np.array_equal(observations["q1"][-2:], [0, 0]) and not observations["q1"][12:20].any()
    assert np.array_equal(observations["q2"][-2:], [1, 0]) and not observations["q2"][16:20].any()
    assert np.array_equal(observations["q3"][-2:], [1, 1])


def test_reset_is_seeded_and_the_first_episode_flies_the_scenarios_seed(tmp_path):
    scenario = scenario_file(tmp_path, [(1.0, -1.0, 0.0, 0.2), (4.0, 1.0, 0.0, 0.0)], extra="seed = 7")
    env = parallel_env(scenario)
    first, _ = env.reset()
    assert np.allclose(first["q1"][:2], np.array(scenario.flown_starts())[0, :2])  # seed 7
    a, _ = env.reset(seed=3)
    b, _ = env.reset(seed=3)
    c, _ = env.reset(seed=4)
    assert np.array_equal(a["q2"], b["q2"]) and not np.array_equal(a["q2"], c["q2"])
    env.reset(seed=3)
    after_3, _ = env.reset()
    env.reset(seed=3)
    assert np.array_equal(env.reset()[0]["q1"], after_3["q1"])  # unseeded resets follow the last seed


def test_truncated_at_the_scenarios_duration_with_the_metrics(tmp_path):
    env = parallel_env(scenario_file(tmp_path, [(0.0, 0.0, 0.0, 0.0), (3.0, 0.0, 0.0, 0.0)], duration=0.5))
    env.reset()
    for k in range(10):
        assert env.agents == ["q1", "q2"]
        _, rewards, terminations, truncations, infos = env.step({a: np.zeros(4) for a in env.agents})
        assert truncations["q1"] == (k == 9) and not any(terminations.values())
    assert env.agents == [] and env.time == pytest.approx(0.5)
    assert infos["q2"]["metrics"]["duration_s"] == pytest.approx(0.5)
    assert "metrics" not in env.reset()[1]["q1"]


def test_a_contact_terminates_the_episode(tmp_path):
    """q1 climbs at full thrust into a sphere 2.5 m above it."""
    env = parallel_env(scenario_file(tmp_path, [(0.0, 0.0, 0.0, 0.0), (4.0, 0.0, 0.0, 0.0)], duration=5.0,
                                     extra="[[obstacles]]\ncenter = [0.0, 0.0, 3.5]\nradius = 1.0\n"))
    env.reset()
    up = {"q1": np.array([0.0, 0.0, 20.0, 0.0]), "q2": np.zeros(4)}
    for _ in range(100):
        _, rewards, terminations, truncations, infos = env.step(up)
        if terminations["q1"]:
            break
    assert terminations == {"q1": True, "q2": True} and not truncations["q1"] and env.agents == []
    assert infos["q1"]["obstacle_contacts"] > 0 and env.time < 2.0
    steps_left = env.steps - round(env.time / 0.05)
    error = infos["q1"]["formation_error_m"]
    assert rewards["q1"] == pytest.approx(-error - steps_left * (error + SAFETY_PENALTY))


def test_a_flip_terminates_the_episode(tmp_path):
    env = parallel_env(scenario_file(tmp_path, [(0.0, 0.0, 0.0, 0.0)], duration=5.0))
    env.reset()
    for _ in range(100):
        _, _, terminations, _, infos = env.step({"q1": np.array([0.0, 12.0, 20.0, 0.0])})
        if terminations["q1"]:
            break
    assert terminations["q1"] and infos["q1"]["flipped_agents"] == [1]


def test_the_default_reward_charges_the_error_and_pairs_inside_2_rs(tmp_path):
    env = parallel_env(scenario_file(tmp_path, [(0.0, 0.0, 0.0, 0.0), (1.2, 0.0, 0.0, 0.0), (6.0, 0.0, 0.0, 0.0)]))
    env.reset()
    _, rewards, _, _, infos = env.step({a: np.zeros(4) for a in env.agents})
    error = infos["q1"]["formation_error_m"]
    assert error > 1
    assert rewards == pytest.approx({"q1": -error - SAFETY_PENALTY, "q2": -error - SAFETY_PENALTY, "q3": -error})


def test_a_reward_callable_replaces_the_default(tmp_path):
    seen = []

    def reward(outcome):
        seen.append(outcome)
        return {name: float(outcome.states.position[i, 2]) for i, name in enumerate(outcome.agents)}

    env = parallel_env(scenario_file(tmp_path, [(0.0, 0.0, 0.0, 0.0), (3.0, 0.0, 0.0, 0.0)]), reward=reward)
    env.reset()
    _, rewards, _, _, _ = env.step({"q1": np.array([0.0, 0.0, 20.0, 0.0]), "q2": np.zeros(4)})
    assert rewards["q1"] > 0.005 and abs(rewards["q2"]) < 1e-3
    assert seen[0].time == pytest.approx(0.05) and seen[0].agents == ("q1", "q2")


def test_bad_input_is_one_line_naming_the_key():
    case2 = load_scenario("thesis/case2", ["duration=1"])
    cases = [(lambda: parallel_env(case2, action="torque"), "action:"),
             (lambda: parallel_env(case2, dmc_agents=["q5"]), "dmc_agents:"),
             (lambda: parallel_env(case2, dmc_agents="q1"), "dmc_agents:"),
             (lambda: parallel_env(case2, dmc_agents=["q1", "q1"]), "dmc_agents:"),
             (lambda: parallel_env(case2, reward=3), "reward:"),
             (lambda: parallel_env(load_scenario("thesis/case2", ["plant=linear"]), action="rotor"), "action:"),
             (lambda: gym_env(case2), "dmc_agents:"),
             (lambda: parallel_env(case2).reset(seed=-1), "seed:")]
    for make, key in cases:
        with pytest.raises(ConfigError) as err:
            make()
        assert str(err.value).startswith(key) and "\n" not in str(err.value)
    env = parallel_env(case2, dmc_agents=["q3", "q4"])
    with pytest.raises(MjdmcError, match="reset"):
        env.step({})
    env.reset()
    for actions, key in [({"q1": np.zeros(4)}, "actions.q2: missing"),
                         ({"q1": np.zeros(4), "q2": np.zeros(4), "q3": np.zeros(4)}, "actions.q3: not a live agent"),
                         ({"q1": np.zeros(3), "q2": np.zeros(4)}, "actions.q1: expected 4 finite"),
                         ({"q1": np.full(4, np.nan), "q2": np.zeros(4)}, "actions.q1: expected 4 finite")]:
        with pytest.raises(ConfigError, match=key):
            env.step(actions)


def test_actions_outside_the_box_are_clipped_to_it(tmp_path):
    scenario = scenario_file(tmp_path, [(0.0, 0.0, 0.0, 0.0)])
    env = parallel_env(scenario)
    env.reset()
    env.step({"q1": np.array([0.0, 0.0, 1000.0, 0.0])})
    assert env.trajectory()["inputs"][0, 0, 2] == scenario.control.limits.thrust
    rotor = parallel_env(scenario, action="rotor")
    rotor.reset()
    rotor.step({"q1": np.array([-3.0, 1.0, 99.0, 1.0])})
    assert np.array_equal(rotor.trajectory()["rotor_forces"][0, 0], [0.0, 1.0, load_quad_params().max_rotor_force, 1.0])
    assert rotor.metrics()["saturated_rotor_commands"] == 2


def test_pd_example_flies_among_dmc_agents(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "pd_among_dmc.py"), "3"], capture_output=True,
                          text=True, cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "q1 flown by PD among DMC agents ['q2', 'q3', 'q4'], 3 s: final formation error" in proc.stdout
    assert "truncated at 3 s" in proc.stdout


# -- Gymnasium IDs, rendering, the global state --------------------------------------------------------------

def test_every_shipped_scenario_is_a_gymnasium_id_and_makes_its_environment():
    import gymnasium

    from mjdmc.envs.registration import env_id, shipped_names

    names = shipped_names()
    assert "thesis/case2" in names and "swarm/circle16" in names
    ids = {env_id(name) for name in names}
    assert {"mjdmc/thesis-case2-v0", "mjdmc/swarm-circle16-v0"} <= ids <= set(gymnasium.registry)
    env = gymnasium.make("mjdmc/thesis-case2-v0")
    assert env.unwrapped.agent == "q1" and env.unwrapped.parallel.dmc_agents == ["q2", "q3", "q4"]
    observation, _ = env.reset(seed=0)
    assert env.observation_space.contains(observation)
    env.close()
    mine = gymnasium.make("mjdmc/thesis-case2-v0", dmc_agents=["q1", "q2", "q3"])
    assert mine.unwrapped.agent == "q4"


def test_rgb_array_frames_of_both_envs_leave_the_episode_alone_and_human_needs_a_display(monkeypatch):
    scenario = load_scenario("thesis/case2", ["duration=0.5"])
    drawn = gym_env(scenario, dmc_agents=["q2", "q3", "q4"], render_mode="rgb_array")
    plain = gym_env(scenario, dmc_agents=["q2", "q3", "q4"])
    assert "rgb_array" in drawn.metadata["render_modes"] and drawn.metadata["render_fps"] == 20.0
    for env in (drawn, plain):
        env.reset(seed=0)
    frames = [drawn.render()]
    for _ in range(5):
        for env in (drawn, plain):
            env.step(np.zeros(4))
        frames.append(drawn.render())
    assert plain.render() is None
    assert all(f.shape == (480, 640, 3) and f.dtype == np.uint8 for f in frames) and frames[0].std() > 5
    assert not np.array_equal(frames[0], frames[-1])  # the agents moved, their trails grew
    for key in PHYSICAL:
        np.testing.assert_array_equal(drawn.parallel.trajectory()[key], plain.parallel.trajectory()[key])
    drawn.close()  # frees the renderer and its GL context
    team = parallel_env(scenario, render_mode="rgb_array")
    team.reset(seed=0)
    assert team.render().shape == (480, 640, 3)
    team.close()
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ConfigError, match="render_mode='human': no display"):
        parallel_env(scenario, render_mode="human")
    with pytest.raises(ConfigError, match="render_mode: expected None or one of"):
        gym_env(scenario, dmc_agents=["q2", "q3", "q4"], render_mode="ansi")


def test_state_is_every_agents_own_state_in_team_order():
    env = parallel_env(load_scenario("thesis/case2", ["duration=0.5"]), dmc_agents=["q2", "q3"])
    observations, _ = env.reset(seed=0)
    observations, *_ = env.step({a: np.zeros(4) for a in env.agents})
    state = env.state()
    assert env.state_space.contains(state) and state.shape == (4 * 12,)
    rows = state.reshape(4, 12)
    for agent in env.agents:  # a caller agent's observation starts with its own 12 numbers
        np.testing.assert_array_equal(rows[env.team_agents.index(agent)], observations[agent][:12])
