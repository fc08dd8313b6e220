"""Sensors and estimation, the message channel, faults and the air (issue 14; docs/robustness.md).

Every key is validated in one line naming it; at their defaults nothing changes (also
`tests/test_fast_path.py`); each effect is measured on a small flight against the same flight
without it.
"""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjdmc import OutputRows, register_avoidance_rule
from mjdmc.apps.cli import main
from mjdmc.control.estimation import rotation_matrices
from mjdmc.control.feedback.hold import PositionHold
from mjdmc.control.messages import Broadcasts
from mjdmc.control.multiagent.channel import CHANNEL_STREAM, Channel, CommunicationConfig
from mjdmc.control.multiagent.network import Network
from mjdmc.errors import ConfigError
from mjdmc.faults import Fault
from mjdmc.plant.state import quat_to_euler
from mjdmc.run import load_scenario, simulate
from mjdmc.sim.aerodynamics import downwash_forces, quat_matrices
from mjdmc.sim.contacts import ContactCounts
from mjdmc.sim.flying import FlyingDistances, flying_contacts
from tests.package_readings import PACKAGE_READINGS

ROOT = Path(__file__).resolve().parents[1]
CASE2 = str(ROOT / "scenarios" / "thesis" / "case2.toml")
NOISE = ["sensing.position_noise=0.05", "sensing.velocity_noise=0.05", "sensing.attitude_noise=0.01",
         "sensing.rate_noise=0.01", "sensing.rate=10"]
HOVER = """name = "hover"
duration = 10.0
[formation]
shape = "ring"
radius = 1.0
altitude = 5.0
[topology]
adjacency = [[0]]
[[agents]]
start = [1.0, 2.0, 5.0, 0.2]
"""
# a quad 2 m above another, and one 10 m to the side of the lower one, all hovering (not at the origin)
STACK = """name = "stack"
duration = 8.0
[formation]
shape = "ring"
radius = 1.0
altitude = 5.0
[topology]
adjacency = [[0, 1, 1], [1, 0, 1], [1, 1, 0]]
[[agents]]
start = [3.0, 4.0, 7.0, 0.0]
[[agents]]
start = [3.0, 4.0, 5.0, 0.0]
[[agents]]
start = [13.0, 4.0, 5.0, 0.0]
"""


@pytest.fixture
def hover_file(tmp_path):
    path = tmp_path / "hover.toml"
    path.write_text(HOVER)
    return str(path)


@pytest.fixture
def stack_file(tmp_path):
    path = tmp_path / "stack.toml"
    path.write_text(STACK)
    return str(path)


def hold(feedback, targets):
    return PositionHold(feedback, np.asarray(targets, dtype=float))


# -- validation ---------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("override, message", [
    ("sensing.position_noise=-0.1", "sensing.position_noise: expected a number of metres >= 0, got -0.1"),
    ("sensing.velocity_noise=-1", "sensing.velocity_noise: expected a number >= 0 [m/s]"),
    ("sensing.attitude_noise=-1", "sensing.attitude_noise: expected a number of radians >= 0"),
    ("sensing.rate_noise=-1", "sensing.rate_noise: expected a number >= 0 [rad/s]"),
    ("sensing.acceleration_noise=-1", "sensing.acceleration_noise: expected a number >= 0"),
    ("sensing.position_noise=loud", "sensing.position_noise: expected a number, got 'loud'"),
    ("sensing.rate=0", "sensing.rate: expected a rate"),
    ("sensing.rate=7", "sensing.rate: expected a rate .* got 7"),
    ("sensing.rate=40", "sensing.rate: expected a rate .* got 40"),
    ("sensing.estimator=ekf", "sensing.estimator: expected one of ['none', 'kalman'], got 'ekf'"),
    ("sensing.lag=1", "sensing.lag: unknown key"),
    ("communication.delay=-0.1", "communication.delay: expected a number of seconds >= 0"),
    ("communication.delay=0.07", "communication.delay: expected a whole number of control periods"),
    ("communication.loss=1.5", "communication.loss: expected a number in [0, 1], got 1.5"),
    ("communication.loss=-0.1", "communication.loss: expected a number in [0, 1]"),
    ("communication.burst=0", "communication.burst: expected an integer >= 1"),
    ("communication.burst=1.5", "communication.burst: expected an integer, got 1.5"),
    ("communication.range=0", "communication.range: expected a positive number of metres, got 0"),
    ("communication.jitter=1", "communication.jitter: unknown key"),
    ("faults=[{agent = 0, time = 1.0, kind = \"silent\"}]", "faults.1.agent: expected an agent number 1..4, got 0"),
    ("faults=[{agent = 5, time = 1.0, kind = \"silent\"}]", "faults.1.agent: expected an agent number 1..4, got 5"),
    ("faults=[{agent = 1, time = -1.0, kind = \"silent\"}]", "faults.1.time: expected a number of seconds >= 0"),
    ("faults=[{agent = 1, time = 1.0, kind = \"crash\"}]", "faults.1.kind: expected one of"),
    ("faults=[{agent = 1, time = 1.0}]", "faults.1.kind: missing"),
    ("faults=[{agent = 1.5, time = 1.0, kind = \"silent\"}]", "faults.1.agent: expected an integer"),
    ("faults=[{agent = 2, time = 1.0, kind = \"hover\"}, {agent = 2, time = 3.0, kind = \"hover\"}]",
     "faults.2: agent 2 already has a 'hover' fault"),
    ("faults=[{agent = 1, time = 1.0, kind = \"silent\", why = 1}]", "faults.1.why: unknown key"),
    ("physics.wind=[1.0, 2.0]", "physics.wind: expected a list of 3 numbers, got 2"),
    ("physics.gust=-1", "physics.gust: expected a number >= 0"),
    ("physics.gust_time=0", "physics.gust_time: expected a positive number of seconds"),
    ("physics.drag=1", "physics.drag: expected true or false, got 1"),
    ("physics.ground_effect=yes", "physics.ground_effect: expected true or false"),
    ("physics.downwash=0", "physics.downwash: expected true or false"),
])
def test_every_key_is_checked_in_one_line_naming_it(capsys, override, message):
    assert main(["run", CASE2, "--set", override, "--duration", "0.1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert all(part in err for part in message.split(" .* ")), err  # " .* ": parts in this order


@pytest.mark.parametrize("override, message", [
    ("faults=[{agent = 1, time = 1.0, kind = \"motor_out\"}]", "faults.1.kind: \"motor_out\" needs plant = \"mujoco\""),
    ("physics.wind=[3.0, 0.0, 0.0]", "physics.wind: needs plant = \"mujoco\""),
    ("physics.downwash=true", "physics.downwash: needs plant = \"mujoco\""),
])
def test_what_the_thesis_models_cannot_fly_is_refused(capsys, override, message):
    assert main(["run", CASE2, "--set", "plant=linear", "--set", override, "--duration", "0.1", "--quiet"]) == 2
    assert message in capsys.readouterr().err


def test_a_controller_without_messages_cannot_have_a_channel(feedback):
    scenario = load_scenario(CASE2, ["duration=0.1", "communication.delay=0.05"])
    with pytest.raises(ConfigError, match="communication: the controller .dmc. as flown has no message channel"):
        simulate(scenario, controller=hold(feedback, np.array(scenario.starts)))
    silent = load_scenario(CASE2, ["duration=0.1", 'faults=[{agent = 2, time = 0.0, kind = "silent"}]'])
    with pytest.raises(ConfigError, match="faults.1.kind: the controller"):
        simulate(silent, controller=hold(feedback, np.array(silent.starts)))


def test_keys_reach_the_scenario():
    s = load_scenario(CASE2, [*NOISE, "sensing.estimator=kalman", "communication.delay=0.1", "communication.loss=0.2",
                              "communication.burst=3", "communication.range=25", "physics.wind=[3.0, 0.0, 0.5]",
                              "physics.gust=1.0", "physics.drag=true", "physics.downwash=true",
                              'faults=[{agent = 1, time = 5.0, kind = "motor_out"}]'])
    assert s.sensing.position_noise == 0.05 and s.sensing.rate == 10 and s.sensing.estimator == "kalman"
    assert s.communication == CommunicationConfig(0.1, 0.2, 3, 25.0)
    assert s.aero.wind == (3.0, 0.0, 0.5) and s.aero.gust == 1.0 and s.aero.drag and s.aero.downwash
    assert not s.aero.ground_effect
    assert s.faults == (Fault(1, 5.0, "motor_out"),)
    assert load_scenario(CASE2).sensing is None


# -- defaults and the identity of the layers ----------------------------------------------------------------------

def test_noise_free_sensors_without_estimator_fly_the_exact_state():
    """[sensing] at zero noise reads MuJoCo's sensors (after mj_forward) instead of qpos: the same flight."""
    plain = simulate(load_scenario(CASE2, ["duration=1.5"]))
    sensed = simulate(load_scenario(CASE2, ["duration=1.5", "sensing.estimator=none"]))
    for key in ("position", "euler", "inputs"):
        np.testing.assert_allclose(sensed.trajectory[key], plain.trajectory[key], rtol=0, atol=1e-8, err_msg=key)
    np.testing.assert_allclose(sensed.trajectory["estimated_position"], plain.trajectory["position"], atol=1e-9)
    assert sensed.metrics["estimation_error"]["position_max_m"] < 1e-9


def test_an_ideal_channel_delivers_what_the_network_delivers():
    plain = simulate(load_scenario(CASE2, ["duration=1"]))
    # a range no pair reaches and a fault after the end: the channel is there, nothing is held back
    channel = simulate(load_scenario(CASE2, ["duration=1", "communication.range=1000",
                                             'faults=[{agent = 2, time = 50.0, kind = "frozen"}]']))
    for key in ("position", "euler", "inputs", "desired"):
        np.testing.assert_array_equal(channel.trajectory[key], plain.trajectory[key], err_msg=key)
    assert channel.metrics["messages"]["delivered"] == plain.metrics["messages"]["delivered"] == 20 * 8
    assert channel.metrics["messages"]["age_max_s"] == 0.0


@pytest.mark.parametrize("overrides", [
    [*NOISE, "sensing.estimator=kalman"],
    ["communication.delay=0.1", "communication.loss=0.3", "communication.burst=2"],
    ["avoidance.method=separating", *PACKAGE_READINGS, "communication.delay=0.1"],  # late messages meet their stamps' plans
    ["physics.wind=[2.0, 1.0, 0.0]", "physics.gust=0.5", "physics.drag=true", "physics.ground_effect=true",
     "physics.downwash=true"],
    ['faults=[{agent = 1, time = 0.5, kind = "hover"}, {agent = 2, time = 0.3, kind = "silent"}, '
     '{agent = 3, time = 0.4, kind = "frozen"}, {agent = 4, time = 0.6, kind = "motor_out"}]'],
])
def test_both_engines_stay_identical_and_runs_repeat(overrides):
    runs = [simulate(load_scenario(CASE2, ["duration=1.5", f"control.engine={engine}", *overrides]))
            for engine in ("per_agent", "batched", "batched")]
    for run in runs[1:]:
        for key in ("position", "euler", "inputs", "desired"):
            np.testing.assert_array_equal(run.trajectory[key], runs[0].trajectory[key], err_msg=key)
    other_seed = simulate(load_scenario(CASE2, ["duration=1.5", "seed=7", *overrides]))
    random = any(o.startswith(("sensing", "communication.loss", "physics.gust")) for o in overrides)
    assert random == (not np.array_equal(other_seed.trajectory["position"], runs[0].trajectory["position"]))


# -- sensing and estimation ---------------------------------------------------------------------------------------

def test_the_rotation_of_the_estimator_is_mujocos():
    rng = np.random.default_rng(3)
    quat = rng.normal(size=(20, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    expected = np.empty((20, 9))
    for k, q in enumerate(quat):
        mujoco.mju_quat2Mat(expected[k], q)
    np.testing.assert_allclose(rotation_matrices(quat_to_euler(quat)).reshape(20, 9), expected, atol=1e-12)
    np.testing.assert_allclose(quat_matrices(quat).reshape(20, 9), expected, atol=1e-12)


def test_the_kalman_filter_converges_on_a_hovering_quad_with_noise(hover_file):
    """5 cm position fixes at 10 Hz, 5 cm/s velocity, 0.01 rad attitude, 0.01 rad/s gyro noise on a quad
    hovering at 5 m: after 2 s the filter's position error is below 3 cm RMS and 8 cm at worst (the raw
    fix: 8.7 cm RMS in 3-D), its velocity error below 3 cm/s RMS."""
    errors = {}
    for estimator in ("none", "kalman"):
        run = simulate(load_scenario(hover_file, [*NOISE, f"sensing.estimator={estimator}"]))
        tr = run.trajectory
        late = tr["time"] >= 2.0
        position = np.linalg.norm(tr["estimated_position"] - tr["position"], axis=-1)[late]
        velocity = np.linalg.norm(tr["estimated_velocity"] - tr["velocity"], axis=-1)[late]
        errors[estimator] = (np.sqrt(np.mean(position ** 2)), position.max(), np.sqrt(np.mean(velocity ** 2)))
        assert np.abs(tr["position"][:, 0] - [1.0, 2.0, 5.0]).max() < 0.3  # it hovers
    rms, worst, velocity = errors["kalman"]
    assert rms < 0.03 and worst < 0.08 and velocity < 0.03, errors
    assert 0.07 < errors["none"][0] < 0.10  # the raw fix: sqrt(3) x 5 cm
    assert rms < 0.4 * errors["none"][0]


def test_the_noise_is_the_configured_one(hover_file):
    run = simulate(load_scenario(hover_file, ["duration=4", "sensing.position_noise=0.05", "sensing.attitude_noise=0.02",
                                              "sensing.estimator=none"]))
    tr = run.trajectory
    error = tr["estimated_position"] - tr["position"]
    assert np.std(error) == pytest.approx(0.05, rel=0.15)  # one fix per control period (default rate)
    assert np.std(tr["estimated_euler"] - tr["euler"]) == pytest.approx(0.02, rel=0.15)
    held = simulate(load_scenario(hover_file, ["duration=4", "sensing.position_noise=0.05", "sensing.rate=5"]))
    fixes = held.trajectory["estimated_position"][:, 0, 0]
    assert np.all(fixes[1:4] == fixes[0]) and fixes[4] != fixes[0]  # a fix every 4 periods, held between


# -- the channel ----------------------------------------------------------------------------------------------------

def _messages(n, k, dt=0.05):
    """What n agents send at step k: agent j at (100 j + k, 0, 0), so a message names its step."""
    return Broadcasts(position=np.column_stack([100.0 * np.arange(n) + k, np.zeros(n), np.zeros(n)]),
                      yaw=np.zeros(n), stamp=k * dt)


def test_a_delayed_message_is_used_exactly_delay_later():
    network = Network(np.array([[0, 1], [1, 0]]))
    channel = Channel(network, CommunicationConfig(delay=0.15), 0.05, seed=0)
    for k in range(10):
        channel.transmit(_messages(2, k))
        inbox = channel.deliver(np.array([0, 1]))
        if k < 3:
            assert len(inbox) == 0  # nothing has arrived yet
        else:
            np.testing.assert_array_equal(inbox.stamp, [(k - 3) * 0.05] * 2)
            np.testing.assert_array_equal(inbox.position[:, 0], [100 + k - 3, k - 3])
            np.testing.assert_array_equal(inbox.sender, [1, 0])
    assert channel.stats.age_max == pytest.approx(0.15)
    assert channel.stats.summary()["age_mean_s"] == pytest.approx(0.15)  # every message in use is 0.15 s old


def _inbox_spy(name: str) -> list:
    """Register the avoidance rule `name` that poses no rows and records (time, agents, senders, stamps) of
    every inbox it is given; returns that record."""
    seen = []

    class Spy:
        wants_predictions = False

        def __init__(self, config, context):
            pass

        def rows(self, knowledge):
            seen.append((knowledge.time, knowledge.agents.tolist(), knowledge.inbox.sender.copy(),
                         knowledge.inbox.stamp.copy()))
            return OutputRows.none()

    register_avoidance_rule(name, Spy, replace=True)
    return seen


def test_the_team_uses_the_delayed_messages():
    """End to end: what the avoidance rule sees has the stamps of `delay` ago, in both engines."""
    seen = _inbox_spy("stamp_spy")
    for engine in ("per_agent", "batched"):
        seen.clear()
        simulate(load_scenario(CASE2, ["duration=0.5", "avoidance.method=stamp_spy", "communication.delay=0.1",
                                       f"control.engine={engine}"]))
        for time, agents, _, stamps in seen:
            expected = 2 * len(agents) if time > 0.09 else 0  # every agent has two in-neighbours
            assert len(stamps) == expected
            assert np.allclose(stamps, time - 0.1)


def test_range_sensed_messages_go_through_a_channel_of_their_own():
    """avoidance.neighbours = "range" with a channel: every other agent's message, delayed like the graph's."""
    seen = _inbox_spy("sender_spy")
    common = ["duration=0.5", "avoidance.method=sender_spy", "avoidance.neighbours=range",
              "avoidance.sensing_range=1000"]
    for engine in ("per_agent", "batched"):
        for delay in (0.0, 0.1):
            seen.clear()
            run = simulate(load_scenario(CASE2, [*common, f"communication.delay={delay}", f"control.engine={engine}",
                                                 "communication.range=1000"]))
            for time, agents, senders, stamps in seen:
                expected = 3 * len(agents) if time > delay - 1e-9 else 0  # all three others, beyond the graph
                assert len(senders) == expected
                assert np.allclose(stamps, time - delay)
            sensed = run.metrics["messages"]["range_sensed"]
            assert sensed["sent"] == 12 * 10 and sensed["age_max_s"] == pytest.approx(delay)


def test_an_ideal_range_channel_flies_the_separating_rule_as_without_channel():
    plain = simulate(load_scenario("swarm/box8", ["duration=2"]))
    channel = simulate(load_scenario("swarm/box8", ["duration=2", "communication.range=1000"]))
    assert plain.metrics["last_constraint_active_s"] is not None  # the rule poses rows: not vacuous
    for key in ("position", "euler", "inputs", "desired"):
        np.testing.assert_array_equal(channel.trajectory[key], plain.trajectory[key], err_msg=key)


def test_the_separating_rule_waits_for_the_first_delayed_plans():
    """Before a delaying channel delivers anything the rule has no plans to separate from (no crash), then rows."""
    run = simulate(load_scenario("swarm/box8", ["duration=1", "communication.delay=0.25"]))
    assert run.metrics["messages"]["range_sensed"]["age_max_s"] == pytest.approx(0.25)
    assert run.metrics["last_constraint_active_s"] is not None and run.metrics["last_constraint_active_s"] >= 0.25


def test_a_lost_message_is_not_used():
    """Replaying the channel's seeded draws: the inbox always holds the newest message that was not lost."""
    network = Network(np.array([[0, 1, 1], [1, 0, 0], [1, 1, 0]]))
    config = CommunicationConfig(loss=0.4)
    channel = Channel(network, config, 0.05, seed=11)
    draws = np.random.default_rng([11, CHANNEL_STREAM])
    newest = np.full(5, np.nan)
    lost_total = 0
    for k in range(400):
        channel.transmit(_messages(3, k))
        lost = draws.random(5) < 0.4
        lost_total += lost.sum()
        newest[~lost] = k * 0.05
        inbox = channel.deliver(np.arange(3))
        np.testing.assert_array_equal(inbox.stamp, newest[~np.isnan(newest)])
    assert channel.stats.lost == lost_total
    assert lost_total / 2000 == pytest.approx(0.4, abs=0.03)


def test_losses_come_in_bursts_of_the_configured_length():
    network = Network(np.array([[0, 1], [0, 0]]))
    channel = Channel(network, CommunicationConfig(loss=0.2, burst=4), 0.05, seed=5)
    delivered = []
    for k in range(4000):
        channel.transmit(_messages(2, k))
        delivered.append(channel.deliver(np.array([0])).stamp[0] == k * 0.05 if channel.has[0] else False)
    lost = ~np.array(delivered)
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, lost.astype(int), 0])))[::2]
    if lost[-1]:
        runs = runs[:-1]  # the run still going at the end
    assert lost.mean() == pytest.approx(0.2, abs=0.03)
    assert runs.min() >= 4 and np.all(runs % 4 == 0)  # bursts of 4, back to back at most


def test_messages_beyond_the_range_are_not_delivered():
    network = Network(np.array([[0, 1, 1], [1, 0, 0], [1, 0, 0]]))
    channel = Channel(network, CommunicationConfig(range=150.0), 0.05, seed=0)
    channel.transmit(_messages(3, 0))  # agents at x = 0, 100, 200: 0 and 2 are 200 m apart
    inbox = channel.deliver(np.arange(3))
    assert inbox.receiver.tolist() == [0, 1] and inbox.sender.tolist() == [1, 0]
    assert channel.stats.out_of_range == 2


def test_silent_and_frozen_senders():
    network = Network(np.array([[0, 1, 1], [1, 0, 1], [1, 1, 0]]))
    faults = (Fault(2, 0.2, "silent"), Fault(3, 0.2, "frozen"))
    channel = Channel(network, CommunicationConfig(), 0.05, seed=0, faults=faults)
    for k in range(10):
        channel.transmit(_messages(3, k))
    inbox = channel.deliver(np.array([0]))
    from_silent, from_frozen = inbox.sender == 1, inbox.sender == 2
    assert inbox.stamp[from_silent] == pytest.approx(0.15)  # its last message before going silent
    assert inbox.stamp[from_frozen] == pytest.approx(0.15)  # the same old message, sent again and again
    assert inbox.position[from_frozen, 0] == 200 + 3
    assert channel.stats.silenced == 2 * 6  # two edges out of agent 2, six steps from t = 0.2 s


def test_a_frozen_sender_keeps_every_field_of_its_last_message_and_the_others_send_their_own():
    """Messages with a yaw, an information state and a plan that name their step k and sender j: from agent 3's
    "frozen" fault at 0.2 s its messages are those of step 3 in every field, agent 1's and 2's those of step 9."""
    def full(k):
        j = np.arange(3.0)
        return Broadcasts(position=np.column_stack([100 * j + k, j, j]), yaw=10 * j + k, stamp=k * 0.05,
                          information=np.column_stack([1000 * j + k, j, j]),
                          prediction=np.broadcast_to((10000 * j + k)[:, None, None], (3, 3, 4)).copy())

    network = Network(np.array([[0, 1, 1], [1, 0, 1], [1, 1, 0]]))
    channel = Channel(network, CommunicationConfig(), 0.05, seed=0, faults=(Fault(3, 0.2, "frozen"),))
    for k in range(10):
        channel.transmit(full(k))
    inbox = channel.deliver(np.array([0]))
    assert inbox.sender.tolist() == [1, 2]
    step = np.array([9, 3])  # the step each sender's delivered message is from
    np.testing.assert_array_equal(inbox.stamp, step * 0.05)
    np.testing.assert_array_equal(inbox.position[:, 0], 100 * inbox.sender + step)
    np.testing.assert_array_equal(inbox.yaw, 10 * inbox.sender + step)
    np.testing.assert_array_equal(inbox.information[:, 0], 1000 * inbox.sender + step)
    plans = inbox.prediction[inbox.plan_index(np.arange(len(inbox)))]
    np.testing.assert_array_equal(plans[:, 0, 0], 10000 * inbox.sender + step)


# -- faults ---------------------------------------------------------------------------------------------------------

def test_motor_out_makes_the_agent_fall_and_mujoco_records_its_ground_contact(hover_file):
    two = HOVER.replace("adjacency = [[0]]", "adjacency = [[0, 1], [1, 0]]") + \
        "[[agents]]\nstart = [6.0, 2.0, 5.0, 0.0]\n"
    path = Path(hover_file).with_name("two.toml")
    path.write_text(two)
    faulty = simulate(load_scenario(str(path), ["duration=6", 'faults=[{agent = 1, time = 1.0, kind = "motor_out"}]']))
    m, tr = faulty.metrics, faulty.trajectory
    assert m["fallen_agents"] == [1] and m["ground_contacts"] > 0
    assert min(faulty.simulation.contacts.counts.ground_first.values()) > 1.5  # 5 m of fall takes about 1 s
    assert tr["position"][-1, 0, 2] < 0.5 and m["min_altitude_m"] < 0.3  # on the ground
    assert np.all(tr["rotor_forces"][:, 0, 0] >= 0)  # the command is the controller's; the rotor gives none
    assert abs(tr["position"][-1, 1, 2] - 5.0) < 0.5  # the other one flies on
    assert m["faults"] == [{"agent": 1, "time_s": 1.0, "kind": "motor_out", "applied": True}]
    assert m["safe_among_flying"]
    healthy = simulate(load_scenario(str(path), ["duration=6"]))
    assert healthy.metrics["fallen_agents"] == [] and healthy.metrics["ground_contacts"] == 0


def test_a_hovering_agent_holds_its_place_and_keeps_sending():
    run = simulate(load_scenario(CASE2, ["duration=12", *PACKAGE_READINGS,
                                         'faults=[{agent = 2, time = 4.0, kind = "hover"}]']))
    tr = run.trajectory
    at_fault = np.searchsorted(tr["time"], 4.0 - 1e-9)
    held = tr["position"][at_fault:, 1]
    # it was climbing at 2.9 m/s: it stops within about a metre and comes back to where it was
    assert np.abs(held - held[0]).max() < 1.5 and np.abs(held[-1] - held[0]).max() < 0.2
    assert np.linalg.norm(tr["velocity"][-1, 1]) < 0.2
    plain = simulate(load_scenario(CASE2, ["duration=12", *PACKAGE_READINGS]))
    assert np.abs(plain.trajectory["position"][at_fault:, 1] - held).max() > 3.0  # it would have flown on
    np.testing.assert_allclose(tr["desired"][-1, 1, :3], held[0], atol=1e-12)
    assert run.metrics["messages"]["silenced"] == 0


def test_the_flying_verdict_leaves_out_stopped_agents(make_sim):
    sim = make_sim([(0.0, 0.0, 0.0, 0.0), (5.0, 0.0, 0.0, 0.0), (10.0, 0.0, 0.0, 0.0)])
    flying = FlyingDistances(sim.scene, 1.5, np.array([np.inf, 1.0, np.inf]))
    times = np.array([0.5, 1.5])
    positions = np.array([[[0, 0, 5.0], [1.0, 0, 5.0], [10, 0, 5.0]],    # 1 and 2 too close, before 2 stopped
                          [[0, 0, 5.0], [0.5, 0, 5.0], [10, 0, 5.0]]])   # after: not counted
    flying.update_batch(times, positions)
    assert flying.monitor.min_pair_distance == pytest.approx(1.0)
    assert flying.monitor.safety_violation_time == pytest.approx(sim.scene.model.opt.timestep)
    counts = ContactCounts(quad_first={(1, 2): 1.2, (1, 3): 0.4}, obstacle_first={(2, 1): 2.0})
    assert flying_contacts(counts, np.array([np.inf, 1.0, np.inf])) == (1, 0)


# -- the air --------------------------------------------------------------------------------------------------------

def test_downwash_pushes_the_quad_2_m_below_down_and_not_the_one_10_m_aside(stack_file, feedback):
    """Measured: the lower quad, held by state feedback at 5 m, settles 0.46 m lower (1.40 N at first,
    0.93 N at 2.46 m below); the quad 10 m to its side and the one above fly exactly as without it."""
    targets = [[3, 4, 7, 0], [3, 4, 5, 0], [13, 4, 5, 0]]
    runs = {on: simulate(load_scenario(stack_file, [f"physics.downwash={on}"]), controller=hold(feedback, targets))
            for on in ("false", "true")}
    drop = runs["false"].trajectory["position"] - runs["true"].trajectory["position"]
    assert drop[-1, 1, 2] == pytest.approx(0.46, abs=0.03)
    assert np.abs(drop[:, 1, :2]).max() < 1e-9  # straight down, no torque
    assert np.all(drop[:, [0, 2]] == 0)
    assert runs["true"].metrics["largest_downwash_n"] == pytest.approx(1.404, abs=0.002)
    dz = np.array([[0, 0, 7.0], [0, 0, 5.0], [10, 0, 5.0], [0.21, 0, 5.0]])
    force = downwash_forces(dz, np.ones(4), 2.0)
    assert force[0] == 0 and force[2] == 0 and force[1] == pytest.approx(1.404, abs=0.002)
    assert force[3] == pytest.approx(force[1] * np.exp(-0.5), rel=1e-6)  # one width beta = 0.21 m aside


def test_wind_and_rotor_drag_push_the_quad_downwind(hover_file, feedback):
    """3 m/s wind on a quad held at its place: body drag alone tilts it 0.011 rad into the wind
    (0.22 N), with rotor drag 0.073 rad (1.45 N: + 2 kg x 0.206/s x 3 m/s)."""
    target = [[1.0, 2.0, 5.0, 0.2]]
    pitch = {}
    for label, extra in (("calm", []), ("wind", ["physics.wind=[3.0, 0.0, 0.0]"]),
                         ("drag", ["physics.wind=[3.0, 0.0, 0.0]", "physics.drag=true"])):
        run = simulate(load_scenario(hover_file, ["duration=15", *extra]), controller=hold(feedback, target))
        pitch[label] = run.trajectory["euler"][-1, 0, 1]
        if label != "calm":
            assert run.trajectory["position"][-1, 0, 0] > 1.3  # blown downwind (+x)
    assert pitch["calm"] == pytest.approx(0.0, abs=1e-6)
    assert pitch["wind"] == pytest.approx(-0.011, abs=0.002)
    assert pitch["drag"] == pytest.approx(-0.073, abs=0.005)


def test_the_ground_effect_lifts_a_quad_near_the_ground_only(hover_file, feedback):
    low = ["agents.1.start=[1.0, 2.0, 0.0, 0.2]", "duration=10"]
    target = [[1.0, 2.0, 0.1, 0.2]]
    z = {on: simulate(load_scenario(hover_file, [*low, f"physics.ground_effect={on}"]),
                      controller=hold(feedback, target)).trajectory["position"][-1, 0, 2] for on in ("false", "true")}
    assert z["false"] == pytest.approx(0.1, abs=1e-3) and z["true"] > 0.3
    high = {on: simulate(load_scenario(hover_file, [f"physics.ground_effect={on}"]),
                         controller=hold(feedback, [[1.0, 2.0, 5.0, 0.2]])).trajectory["position"][-1, 0, 2]
            for on in ("false", "true")}
    assert 0 < high["true"] - high["false"] < 0.01  # at 5 m: under 1 cm


def test_gusts_are_seeded_and_have_the_configured_spread(hover_file):
    from mjdmc.plant.scene import SceneConfig, build_scene
    from mjdmc.sim.aerodynamics import AeroConfig, Aerodynamics

    scene = build_scene(SceneConfig(starts=((0.0, 0.0, 5.0, 0.0),)))
    aero = Aerodynamics(scene, AeroConfig(wind=(3.0, 0.0, 0.0), gust=1.0, gust_time=0.02), seed=4)
    samples = []
    for _ in range(50_000):
        aero.before_step()
        samples.append(scene.model.opt.wind.copy())
    samples = np.array(samples)  # 100 s: 5000 correlation times
    assert samples.mean(axis=0) == pytest.approx([3.0, 0.0, 0.0], abs=0.1)  # 5 standard errors
    assert samples.std(axis=0) == pytest.approx([1.0, 1.0, 1.0], rel=0.05)
    gust = samples - samples.mean(axis=0)
    lag = 10  # 10 physics steps of 2 ms: one correlation time
    correlation = np.mean(gust[lag:] * gust[:-lag], axis=0) / gust.var(axis=0)
    assert correlation == pytest.approx(np.full(3, np.exp(-1)), abs=0.05)
    again = Aerodynamics(build_scene(SceneConfig(starts=((0.0, 0.0, 5.0, 0.0),))),
                         AeroConfig(wind=(3.0, 0.0, 0.0), gust=1.0, gust_time=0.02), seed=4)
    again.before_step()
    np.testing.assert_array_equal(again.wind_now, samples[0])


def test_rotor_drag_and_ground_effect_are_the_forces_at_mujocos_rotors():
    """The written-out wrench against the same models evaluated on MuJoCo's own frames: the rotor sites'
    world positions, the body's rotation matrix and centre of mass, for a tilted, moving quad off the origin."""
    from mjdmc.plant.scene import SceneConfig, build_scene
    from mjdmc.sim.aerodynamics import DRAG_PER_MASS, GROUND_EFFECT_COEFF, AeroConfig, Aerodynamics

    scene = build_scene(SceneConfig(starts=((4.0, -3.0, 0.25, 0.7),)))
    model, data = scene.model, scene.data
    adr, dof = scene.qpos_adr[0], scene.qvel_adr[0]
    quat = np.zeros(4)
    mujoco.mju_euler2Quat(quat, np.array([0.2, -0.1, 0.7]), "xyz")
    data.qpos[adr + 3:adr + 7] = quat
    data.qvel[dof:dof + 3] = [1.5, -0.5, 0.3]
    data.ctrl[scene.actuator_ids[0]] = [5.0, 6.0, 4.0, 5.5]
    mujoco.mj_forward(model, data)
    wind = np.array([3.0, 1.0, 0.0])
    aero = Aerodynamics(scene, AeroConfig(wind=tuple(wind), drag=True, ground_effect=True), seed=0)
    aero.before_step()
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "quad_1/body")
    R, com = data.xmat[body].reshape(3, 3), data.xipos[body]
    f = data.ctrl[scene.actuator_ids[0]]
    quad = scene.quad
    speed = np.sqrt(f / (quad.mass * quad.gravity / 4)).sum() / 4
    force = -quad.mass * speed * R @ np.diag(DRAG_PER_MASS) @ R.T @ (data.qvel[dof:dof + 3] - wind)
    torque = np.zeros(3)
    for k in range(4):
        site = data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"quad_1/rotor{k + 1}")]
        height = max(site[2] + quad.rest_height, aero.ground_clip)
        push = f[k] * GROUND_EFFECT_COEFF * (aero.rotor_radius / (4 * height)) ** 2 * R[:, 2]
        force += push
        torque += np.cross(site - com, push)
    np.testing.assert_allclose(data.xfrc_applied[body, :3], force, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(data.xfrc_applied[body, 3:], torque, rtol=1e-9, atol=1e-12)
    assert abs(torque[0]) > 1e-3  # tilted near the ground: the lower rotors push harder


def test_a_team_that_is_not_ours_keeps_its_commands_but_those_of_its_hovering_agents(feedback):
    """A team controller without `step_agents` (not a DMC team): from agent 2's hover fault on, its command
    is the position hold's, the others' are the team's own."""
    from mjdmc.control.fallback import HoverFallback
    from mjdmc.control.feedback.hold import PositionHold
    from mjdmc.control.feedback.limits import ControlLimits
    from mjdmc.faults import Fault
    from mjdmc.plant.state import AgentStates

    class Constant:
        def compute(self, time, states):
            return np.tile([0.1, -0.2, 0.3, 0.05], (states.n_agents, 1))

    z = np.zeros((3, 3))
    position = np.array([[0.0, 0, 1], [2.0, 1, 3], [4.0, 0, 2]])
    states = AgentStates(position=position, velocity=z, euler=z.copy(), euler_rates=z.copy(), body_rates=z.copy())
    limits = ControlLimits()
    fallback = HoverFallback(Constant(), (Fault(agent=2, time=1.0, kind="hover"),), feedback, limits, 3)
    np.testing.assert_array_equal(fallback.compute(0.5, states), Constant().compute(0.5, states))  # before it
    command = fallback.compute(1.0, states)
    np.testing.assert_array_equal(command[[0, 2]], Constant().compute(1.0, states)[[0, 2]])
    hold = PositionHold(feedback, np.array([[2.0, 1, 3, 0]]), limits).compute(1.0, states.take(np.array([1])))
    np.testing.assert_array_equal(command[1], hold[0])
    assert fallback.telemetry().desired is None  # the team reports no desired positions, nor does the fallback


def test_the_others_are_stepped_with_the_hovering_agents_held_messages(feedback):
    """A team with `step_agents`: from agent 2's hover fault on, the others are stepped with what every agent
    sends, agent 2's message being its position, its yaw, (x, y, psi) and its position over the horizon
    (written out here), the others' the team's own."""
    from mjdmc.control.fallback import HoverFallback
    from mjdmc.control.feedback.limits import ControlLimits
    from mjdmc.faults import Fault
    from mjdmc.plant.state import AgentStates

    class Recording:
        stepped = []

        def broadcasts(self, time, states):  # a plan and an information state unlike the held ones
            n = states.n_agents
            return Broadcasts(position=states.position.copy(), yaw=np.full(n, 0.7), stamp=time,
                              information=np.full((n, 3), 9.0), prediction=np.full((n, 3, 4), 8.0))

        def step_agents(self, time, states, agents, sent):
            self.stepped.append((list(agents), sent))
            return np.ones((len(agents), 4))

    z = np.zeros((3, 3))
    position = np.array([[0.0, 0, 1], [2.0, 1, 3], [4.0, 0, 2]])
    euler = np.array([[0.0, 0, 0.1], [0.0, 0, 0.2], [0.0, 0, 0.3]])
    states = AgentStates(position=position, velocity=z, euler=euler, euler_rates=z.copy(), body_rates=z.copy())
    team = Recording()
    command = HoverFallback(team, (Fault(agent=2, time=1.0, kind="hover"),), feedback, ControlLimits(), 3).compute(
        1.0, states)
    assert np.all(command[[0, 2]] == 1.0)
    (agents, sent), = team.stepped
    assert agents == [0, 2] and sent is not None
    np.testing.assert_array_equal(sent.position, position)
    np.testing.assert_array_equal(sent.yaw, [0.7, 0.2, 0.7])
    np.testing.assert_array_equal(sent.information, [[9, 9, 9], [2, 1, 0.2], [9, 9, 9]])
    np.testing.assert_array_equal(sent.prediction[1], [[2.0] * 4, [1.0] * 4, [3.0] * 4])
    assert np.all(sent.prediction[[0, 2]] == 8.0)


def test_held_messages_stand_in_for_what_only_dmc_agents_send():
    from mjdmc.control.multiagent.outsiders import held_messages

    sent = Broadcasts(position=np.zeros((3, 3)), yaw=np.zeros(3), stamp=1.0, information=np.zeros((3, 3)),
                      prediction=np.zeros((3, 3, 5)))
    out = held_messages(sent, np.array([1]), np.array([[1.0, 2.0, 3.0]]), np.array([0.5]))
    assert np.array_equal(out.position[1], [1, 2, 3]) and out.yaw[1] == 0.5
    assert np.array_equal(out.information[1], [1, 2, 0.5])
    assert np.array_equal(out.prediction[1], np.tile([[1.0], [2.0], [3.0]], 5))
    assert not out.position[[0, 2]].any() and not sent.position.any()  # the others, and `sent`, untouched


def test_a_channel_asked_for_no_receivers_delivers_an_empty_inbox():
    channel = Channel(Network(np.array([[0, 1], [1, 0]])), CommunicationConfig(), 0.05, seed=0)
    channel.transmit(_messages(2, 0))
    inbox = channel.deliver(np.array([], dtype=int))
    assert len(inbox) == 0 and inbox.position.shape == (0, 3)
    assert len(channel.deliver(np.array([0, 1]))) == 2


def test_the_other_agents_fly_on_while_one_hovers():
    """A hover fault on agent 2 of Case 2 from 1 s (linear model): agent 2 turns back to the altitude it had then
    (4.92 m) after its overshoot, the others fly on to the formation's 15 m (their commands are the team's, not
    the hold's nor zeros)."""
    result = simulate(load_scenario("thesis/case2", ["duration=6", "plant=linear",
                                                     'faults=[{agent = 2, time = 1.0, kind = "hover"}]']))
    t, z = result.trajectory["time"], result.trajectory["position"][:, :, 2]
    at = {s: int(np.searchsorted(t, s)) for s in (1.0, 3.0)}
    held = z[at[1.0], 1]
    assert abs(z[-1, 1] - held) < abs(z[at[3.0], 1] - held)  # coming back after its overshoot
    assert z[-1, 1] < z[at[3.0], 1] and z[-1, 1] < 6.0
    np.testing.assert_allclose(z[-1, [0, 2]], 15.0, atol=0.5)  # at the formation's altitude, not coasting on


def test_a_failed_rotor_is_commanded_0_n_from_its_fault_time_and_the_others_keep_theirs():
    """`MotorOut.before_step`: agent 2's rotor 1 gets 0 N once MuJoCo's clock reaches the fault's time; its
    other rotors and agent 1's keep what was commanded."""
    from mjdmc.plant.scene import SceneConfig, build_scene
    from mjdmc.sim.motor_out import MotorOut

    scene = build_scene(SceneConfig(starts=((0.0, 0.0, 0.0, 0.0), (3.0, 0.0, 0.0, 0.0))))
    out = MotorOut(scene, (Fault(agent=2, time=0.5, kind="motor_out"),))
    scene.data.ctrl[:] = 4.0
    scene.data.time = 0.25
    out.before_step()
    assert np.all(scene.data.ctrl == 4.0)  # before the fault
    scene.data.time = 0.5
    out.before_step()
    failed = scene.actuator_ids[1, 0]
    assert scene.data.ctrl[failed] == 0.0
    assert np.all(np.delete(scene.data.ctrl, failed) == 4.0)


def test_the_model_sensors_read_the_specific_force_of_a_hover_a_roll_and_an_acceleration():
    """The thesis models' accelerometer: R^T (a - g), g = (0, 0, -9.81): level at rest (0, 0, 9.81); rolled
    by phi at rest (0, 9.81 sin phi, 9.81 cos phi); level, accelerating by 2 m/s^2 along x: (2, 0, 9.81)."""
    from mjdmc.plant.state import AgentStates
    from mjdmc.sim.sensing import ModelSensors

    phi = 0.3
    euler = np.array([[0.0, 0.0, 0.0], [phi, 0.0, 0.0], [0.0, 0.0, 0.0]])
    zeros = np.zeros((3, 3))
    sensors = ModelSensors(period=0.05, gravity=9.81)
    sensors.read(AgentStates(zeros, zeros, euler, zeros, zeros))
    velocity = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.1, 0.0, 0.0]])  # + 2 m/s^2 x 0.05 s
    force = sensors.read(AgentStates(zeros, velocity, euler, zeros, zeros)).specific_force
    np.testing.assert_allclose(force, [[0.0, 0.0, 9.81], [0.0, 9.81 * np.sin(phi), 9.81 * np.cos(phi)],
                                       [2.0, 0.0, 9.81]], rtol=0, atol=1e-12)


def test_the_saturated_rotor_commands_of_a_thesis_model_are_the_requested_forces_outside_0_f_max():
    result = simulate(load_scenario("thesis/case2", ["plant=linear", "duration=5", *PACKAGE_READINGS]))
    forces = result.trajectory["rotor_forces"]  # the thesis models fly what the mixer requests
    f_max = result.simulation.scene.quad.max_rotor_force
    outside = int(np.count_nonzero((forces < 0) | (forces > f_max)))
    assert outside > 0 and result.metrics["saturated_rotor_commands"] == outside


def test_ideal_messaging_reports_every_message_of_every_edge_with_a_channels_fields():
    """With every message arriving at once, `messages` counts the graph's edges times the control steps as
    sent and delivered, under the same fields a channel reports (`ChannelStats.summary`)."""
    from mjdmc.control.multiagent.channel import ChannelStats

    result = simulate(load_scenario("thesis/case2", ["plant=linear", "duration=1", *PACKAGE_READINGS]))
    messages = result.metrics["messages"]
    edges = 8 * len(result.trajectory["time"])  # the thesis' ring: four agents, two neighbours each
    assert messages == {"sent": edges, "delivered": edges, "lost": 0, "out_of_range": 0, "silenced": 0,
                        "age_mean_s": 0.0, "age_max_s": 0.0, "edge_steps_without_message": 0}
    assert set(messages) == set(ChannelStats().summary())


def test_the_estimation_error_is_the_rms_and_max_of_the_error_norms_with_angles_wrapped_by_hand():
    """Two steps of one agent: position errors of norm 3 and 0, velocity 0 and 4, attitude an estimate of
    pi - 0.1 against -pi + 0.1 (0.2 rad apart across +-pi) and 0; the keys of docs/metrics.md."""
    from mjdmc.realism import estimation_error

    z = np.zeros((2, 1, 3))
    trajectory = {"position": z, "velocity": z, "euler": np.array([[[0, 0, -np.pi + 0.1]], [[0, 0, 0.0]]]),
                  "estimated_position": np.array([[[0, 3.0, 0]], [[0, 0, 0]]]),
                  "estimated_velocity": np.array([[[0, 0, 0.0]], [[0, 0, 4.0]]]),
                  "estimated_euler": np.array([[[0, 0, np.pi - 0.1]], [[0, 0, 0.0]]])}
    error = estimation_error(trajectory)
    assert list(error) == ["position_rms_m", "position_max_m", "velocity_rms_mps", "velocity_max_mps",
                           "attitude_rms_rad", "attitude_max_rad"]
    expected = [np.sqrt(9 / 2), 3.0, np.sqrt(16 / 2), 4.0, np.sqrt(0.04 / 2), 0.2]
    np.testing.assert_allclose(list(error.values()), expected, rtol=1e-12)
    exact = estimation_error({"position": z, "velocity": z, "euler": z})  # the controller read the state
    assert exact == dict.fromkeys(error, 0.0)


def test_the_flying_contacts_are_the_pairs_that_touched_while_flying_with_or_without_a_fault():
    """Two agents flown head on into each other touch (MuJoCo: 21 physics steps in contact, one pair); with
    agent 1's rotor failing after the touch (9.5 s) the flying verdict counts that one pair, and without a
    fault the same."""
    data = Path(__file__).parent / "data" / "head_on.toml"
    for fault in ("9.5", None):
        extra = [] if fault is None else [f'faults=[{{agent = 1, time = {fault}, kind = "motor_out"}}]']
        m = simulate(load_scenario(str(data), extra)).metrics
        assert m["quad_contacts"] > 1  # physics steps
        assert m["flying"]["quad_contacts"] == 1 and m["flying"]["obstacle_contacts"] == 0, fault
        assert not m["safe_among_flying"]


def test_the_radio_range_is_judged_on_the_true_positions_while_the_agents_send_their_estimates():
    """Position fixes with 3 m of noise and a 9 m radio range on Case 2: at each step the messages lost to
    the range are those of the edges whose agents' true positions (the plant's) lie over 9 m apart, counted
    by hand, not those of the noisy positions sent, which differ from them."""
    from mjdmc.flight import Flight

    flight = Flight(load_scenario(CASE2, ["communication.range=9.0", "sensing.position_noise=3.0",
                                          "sensing.estimator=none", *PACKAGE_READINGS]))
    flight.reset()
    edges = np.argwhere(np.array(flight.scenario.adjacency) > 0)  # (receiver, sender)
    expected, sent_apart = 0, 0
    for _ in range(10):
        true = flight.plant.observe().position
        expected += int((np.linalg.norm(true[edges[:, 0]] - true[edges[:, 1]], axis=1) > 9.0).sum())
        record = flight.step()
        seen = record.seen.position
        sent_apart += int((np.linalg.norm(seen[edges[:, 0]] - seen[edges[:, 1]], axis=1) > 9.0).sum())
    assert flight.realism.channel.stats.out_of_range == expected > 0
    assert sent_apart != expected
