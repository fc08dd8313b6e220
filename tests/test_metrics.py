"""Run metrics that judge a flight."""

import numpy as np

import pytest

from mjdmc.sim.metrics import consensus_time, flipped_agents, formation_error, last_constraint_time, solve_time_stats


def test_flipped_agents_are_reported():
    euler = np.zeros((3, 4, 3))
    euler[1, 2, 0] = 3.0  # agent 3 rolled over
    euler[2, 1, 1] = -1.6  # agent 2 pitched past -pi/2
    euler[0, 0, 2] = 3.0  # yaw does not count
    assert flipped_agents(euler) == [2, 3]


def test_last_constraint_time():
    active = np.zeros((4, 2, 3), dtype=bool)
    traj = {"time": np.array([0.0, 0.05, 0.1, 0.15]), "constraint_active": active}
    assert last_constraint_time(traj) is None
    active[2, 1, 0] = True
    assert last_constraint_time(traj) == 0.1


def test_consensus_time_is_the_start_of_the_last_stay_in_the_band():
    time = np.arange(8) * 0.5
    # leaves the band at t = 1.5 and re-enters at t = 2.5: the consensus time is the re-entry
    error = np.array([0.3, 0.04, 0.05, 0.2, 0.06, 0.01, 0.0, 0.05])
    assert consensus_time(time, error, tolerance=0.05) == 2.5
    assert consensus_time(time, np.full(8, 0.01), tolerance=0.05) == 0.0  # in the band from the start
    ends_outside = error.copy()
    ends_outside[-1] = 0.051
    assert consensus_time(time, ends_outside, tolerance=0.05) is None
    assert consensus_time(time, error, tolerance=0.1) == 2.0  # a wider band is entered earlier


def test_formation_error_is_the_worst_agents_offset_from_its_slot_about_the_team_centre():
    offsets = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]])
    altitudes = np.array([5.0, 5.0, 7.0])
    formed = np.column_stack([offsets + [10.0, -2.0], altitudes])  # the formation, translated
    position = np.stack([formed, formed.copy(), formed.copy()])
    position[1, 1, 0] += 0.3  # agent 2 0.3 m off in x: the centre moves by 0.1, agent 2 is 0.2 off
    position[2, 2, 2] -= 0.5  # agent 3 0.5 m low
    error = formation_error(position, offsets, altitudes)
    np.testing.assert_allclose(error, [0.0, 0.2, 0.5], rtol=0, atol=1e-12)
    rotated = formed.copy()
    rotated[:, :2] = formed[:, :2] @ np.array([[0.0, -1.0], [1.0, 0.0]])  # the shape turned by 90 degrees
    assert formation_error(rotated[None], offsets, altitudes)[0] > 1.0  # slots are not rotation invariant


def test_solve_time_statistics_per_axis_in_milliseconds():
    samples = np.zeros((100, 2, 4))
    samples[:, 0, :] = (np.arange(100) * 1e-3)[:, None]  # agent 1: 0..99 ms
    samples[:, 1, :] = 0.5  # agent 2: 500 ms
    samples[:, :, 3] *= 2  # psi twice as long
    stats = solve_time_stats(samples)
    assert list(stats) == ["x", "y", "z", "psi"]
    assert stats["x"]["mean"] == pytest.approx((49.5 + 500) / 2)
    assert stats["x"]["p50"] == pytest.approx(99.0 + 0.5 * (500 - 99.0))  # between 99 ms and 500 ms
    assert stats["y"]["p99"] == pytest.approx(500.0)
    assert stats["psi"]["mean"] == pytest.approx(549.5)
    assert solve_time_stats(np.full((3, 2, 4), np.nan)) is None


def test_pair_labels_are_unambiguous_at_any_team_size():
    """At N = 128 (8128 pairs) every pair has its own key: `Q1-112` and `Q11-12` are two pairs."""
    from types import SimpleNamespace

    from mjdmc.sim.distances import DistanceMonitor, obstacle_label, pair_label

    n = 128
    positions = np.column_stack([np.arange(n) * 3.0, np.zeros(n), np.full(n, 1.0)])
    scene = SimpleNamespace(data=SimpleNamespace(qpos=positions.reshape(-1)), qpos_adr=np.arange(n) * 3,
                            model=SimpleNamespace(opt=SimpleNamespace(timestep=0.002)), n_agents=n,
                            obstacle_centers=np.zeros((0, 3)), obstacle_radii=np.zeros(0),
                            moving_obstacles=np.zeros(0, dtype=int), obstacle_centers_at=lambda t: np.zeros((0, 3)))
    monitor = DistanceMonitor(scene)
    monitor.update(0.0)
    minima, times = monitor.pair_minima(), monitor.pair_minima_times()
    assert len(minima) == len(times) == n * (n - 1) // 2
    assert minima[pair_label(1, 112)] == pytest.approx(333.0) and minima[pair_label(11, 12)] == pytest.approx(3.0)
    assert pair_label(1, 112) == "Q1-112" and obstacle_label(11, 2) == "Q11-O2"
    parsed = {tuple(int(v) for v in key[1:].split("-")): d for key, d in minima.items()}
    assert all(d == pytest.approx(3.0 * (j - i)) for (i, j), d in parsed.items())


def test_the_completion_report_says_what_kept_each_agent_off_its_slot():
    """200 agents on their slots (a grid at 5 m) over 20 s, but agent 2 stuck 1.5 m short, agent 3 circling
    2 m around its slot, agent 4 still closing in at the end (the run was too short), agent 5 jittering
    0.3 m off its slot at over 1 m/s (disturbances).  (The slots are
    relative to the team's centre: 200 agents keep that centre within 4 cm.)"""
    from mjdmc.sim.metrics import completion_report

    time = np.arange(0, 20, 0.05)
    slots = np.array([[4.0 * (k % 20), 4.0 * (k // 20)] for k in range(200)])
    position = np.zeros((len(time), 200, 3))
    position[:, :, :2], position[:, :, 2] = slots, 5.0
    position[:, 1, 0] -= 1.5  # stuck: still, 1.5 m short
    angle = 0.5 * time
    position[:, 2, 0] += 2.0 * np.cos(angle)  # circling at 1 m/s around its slot
    position[:, 2, 1] += 2.0 * np.sin(angle)
    position[:, 3, 0] -= 4.0 - 0.15 * time  # approaching at 0.15 m/s: 1 m short at the end
    position[:, 4, 1] += 0.3 + 0.05 * np.sin(40 * time)  # jitter about a point 0.3 m off its slot
    velocity = np.gradient(position, time, axis=0)
    report = completion_report(time, position, velocity, slots, np.full(200, 5.0), np.array([[8.0, 3.0, 5.0]]),
                               np.array([0.5]))
    verdicts = {a["agent"]: a["verdict"] for a in report["agents"]}
    assert verdicts == {2: "stuck", 3: "circling", 4: "approaching", 5: "near"}
    assert [report[k] for k in ("agents_off_slot", "stuck", "circling", "approaching", "near")] == [4, 1, 1, 1, 1]
    circling = next(a for a in report["agents"] if a["agent"] == 3)
    assert circling["mean_speed_mps"] == pytest.approx(1.0, rel=0.02)
    assert circling["nearest_obstacle"] == 1 and circling["window_s"] == pytest.approx(10.0, abs=0.05)
    stuck = next(a for a in report["agents"] if a["agent"] == 2)
    assert stuck["slot_error_m"] == pytest.approx(1.5, abs=0.05) and stuck["nearest_agent"] == 1
    still = np.repeat(position[:1], len(time), axis=0)
    done = completion_report(time, still, np.zeros_like(still), slots, np.full(200, 5.0), np.zeros((0, 3)),
                             np.zeros(0))
    assert [done[k] for k in ("agents_off_slot", "stuck", "near")] == [4, 3, 1]  # the same places, held still
    at_slots = completion_report(time, still[:, 5:], np.zeros_like(still[:, 5:]), slots[5:], np.full(195, 5.0),
                                 np.zeros((0, 3)), np.zeros(0))
    assert at_slots == {"agents_off_slot": 0, "near": 0, "approaching": 0, "stuck": 0, "circling": 0, "agents": []}


def test_softened_problems_and_qp_failures_are_the_controllers_two_counters():
    """`softened_problems` counts the problems whose rows were relaxed, `qp_failures` only those the solver failed on."""
    from mjdmc.control.protocol import StepTelemetry
    from mjdmc.run import load_scenario, simulate

    class Counting:
        def compute(self, time, states):
            return np.zeros((len(states.position), 4))

        def telemetry(self):
            return StepTelemetry(counters={"softened": np.array([2, 0, 0, 1]), "inexact": np.array([0, 1, 0, 0])})

    metrics = simulate(load_scenario("thesis/case2", ["duration=0.25", "plant=linear"]), controller=Counting()).metrics
    assert metrics["softened_problems"] == 5 * 3 and metrics["qp_failures"] == 5 * 1
    assert "qp_inexact" not in metrics


def test_the_completion_report_of_an_agent_stuck_off_its_slot_by_hand():
    """Two agents 2 m apart whose slots are 4 m apart along x: each 1 m off its slot, at rest over the
    report's last 10 s, so both are "stuck"; every documented field of an entry (docs/metrics.md), by hand."""
    from mjdmc.sim.metrics import completion_report

    time = np.linspace(0.0, 20.0, 201)
    position = np.zeros((201, 2, 3))
    position[:, 0] = [-2.0, 0.0, 5.0]
    position[:, 1] = [0.0, 0.0, 5.0]
    offsets, altitudes = np.array([[-2.0, 0.0], [2.0, 0.0]]), np.array([5.0, 5.0])
    report = completion_report(time, position, np.zeros_like(position), offsets, altitudes,
                               np.array([[0.0, 3.0, 5.0]]), np.array([1.0]))
    assert report["agents_off_slot"] == 2 and report["stuck"] == 2 and report["near"] == 0
    second = report["agents"][1]
    assert second == {"agent": 2, "verdict": "stuck", "slot_error_m": pytest.approx(1.0),
                      "slot_error_before_m": pytest.approx(1.0), "window_s": pytest.approx(10.0),
                      "mean_speed_mps": 0.0, "nearest_agent": 1, "nearest_agent_m": pytest.approx(2.0),
                      "nearest_obstacle": 1, "nearest_obstacle_m": pytest.approx(2.0)}


def test_the_completion_report_of_a_lone_agent_names_no_nearest_agent_or_obstacle():
    """One agent 2 m below its altitude, at rest, no obstacles: "stuck", no nearest agent (None, not an
    infinite distance) and no nearest obstacle (None as well)."""
    from mjdmc.sim.metrics import completion_report

    time = np.linspace(0.0, 20.0, 201)
    position = np.tile([1.0, 2.0, 3.0], (201, 1, 1))
    report = completion_report(time, position, np.zeros_like(position), np.zeros((1, 2)), np.array([5.0]),
                               np.zeros((0, 3)), np.zeros(0))
    (entry,) = report["agents"]
    assert entry["verdict"] == "stuck" and entry["slot_error_m"] == pytest.approx(2.0)
    assert entry["nearest_agent"] is None and entry["nearest_agent_m"] is None
    assert entry["nearest_obstacle"] is None and entry["nearest_obstacle_m"] is None


def test_the_completion_report_names_the_nearest_of_several_obstacles_by_its_clearance():
    """A lone agent at (1, 2, 3) off its slot; spheres at 10 m (radius 1) and 4 m (radius 0.5) from it: the
    nearest is sphere 2, 3.5 m from its surface."""
    from mjdmc.sim.metrics import completion_report

    time = np.linspace(0.0, 20.0, 201)
    position = np.tile([1.0, 2.0, 3.0], (201, 1, 1))
    centers = np.array([[11.0, 2.0, 3.0], [1.0, 6.0, 3.0]])
    report = completion_report(time, position, np.zeros_like(position), np.zeros((1, 2)), np.array([5.0]),
                               centers, np.array([1.0, 0.5]))
    (entry,) = report["agents"]
    assert entry["nearest_obstacle"] == 2 and entry["nearest_obstacle_m"] == pytest.approx(3.5)
