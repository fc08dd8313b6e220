"""The fast control path gives the results of the code before it.

- every thesis scenario, flown 1 s, matches the pinned numbers
  (`tests/data/pinned_1s.json`, made by `tools/pin_metrics.py`) to 1e-4 m /
  rad, and exactly in its counts: the remaining differences are QP solver
  tolerance, amplified by the flight.  Pinned first from the code before
  the fast path (commit 4db4007), which the fast path and the one-kernel
  refactor matched; re-pinned on purpose when the default reading of (4.4)
  became `setpoint_start = "previous"` (docs/readings.md: at 1 s the final
  positions moved by at most 3 cm, no count changed).  The file is the
  code's own output, no independent reference: it detects a change of the
  flown trajectories, and says nothing of whether they are right (the DMC
  step is judged against a hand computation in `test_dmc_reference.py`,
  the kernels against DAQP, HiGHS and the barrier's stopping test, the
  monitors against brute force); a change in it is explained, not re-pinned
  by itself;
- the batched engine equals the per-agent engine exactly (two ways of
  batching the same kernel), a batch of problems equals each problem alone;
- each fast component equals the plain computation it replaces.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

from mjdmc.control.avoidance import AvoidanceConfig, Knowledge, RuleContext, avoidance_rule
from mjdmc.control.messages import Broadcasts
from mjdmc.control.multiagent.network import Network
from mjdmc.control.optimization.kernel import KernelSettings, ProblemSlot, solve_moves
from mjdmc.control.optimization.problem import MoveBatch, Rows
from mjdmc.control.optimization.qp_backend import ProxqpBackend
from mjdmc.control.optimization.relaxation import RelaxationLp
from mjdmc.run import load_scenario, simulate
from tests.package_readings import PACKAGE_READINGS

ROOT = Path(__file__).resolve().parents[1]
PINNED = json.loads((ROOT / "tests" / "data" / "pinned_1s.json").read_text())
TOLERANCE = 1e-4  # [m], [rad]


@pytest.mark.parametrize("name", sorted(PINNED))
def test_thesis_scenarios_match_the_code_before_the_fast_path(name):
    pinned = PINNED[name]
    # the pinned numbers were flown under the package's readings (the thesis files now write the sweep's)
    result = simulate(load_scenario(ROOT / "scenarios" / "thesis" / f"{name}.toml",
                                    ["duration=1", *PACKAGE_READINGS]))
    m = result.metrics
    np.testing.assert_allclose(result.trajectory["position"][-1], pinned["final_position"], rtol=0, atol=TOLERANCE)
    for key in ("min_pair_distance_m", "min_obstacle_clearance_m", "max_abs_roll_rad", "max_abs_pitch_rad"):
        if pinned[key] is None:
            assert m[key] is None
        else:
            assert m[key] == pytest.approx(pinned[key], abs=TOLERANCE), key
    for key in ("softened_problems", "quad_contacts", "obstacle_contacts"):
        assert m[key] == pinned[key], key


@pytest.mark.parametrize("name", ["baseline", "case1", "case2", "case3", "case4"])
def test_batched_engine_equals_the_per_agent_engine(name):
    """Both engines batch the same per-agent, per-problem computation: identical trajectories."""
    path = ROOT / "scenarios" / "thesis" / f"{name}.toml"
    reference = simulate(load_scenario(path, ["duration=1", "control.engine=per_agent"]))
    batched = simulate(load_scenario(path, ["duration=1", "control.engine=batched"]))
    for key in ("position", "euler", "inputs", "constraint_active", "desired"):
        np.testing.assert_array_equal(batched.trajectory[key], reference.trajectory[key], err_msg=key)
    for key in ("softened_problems", "qp_failures", "quad_contacts", "obstacle_contacts"):
        assert batched.metrics[key] == reference.metrics[key], key


@pytest.mark.parametrize("method", ["case1", "case2", "case3", "case4"])
@pytest.mark.parametrize("rule", ["shape", "side"])
def test_a_rule_gives_each_agent_the_same_rows_alone_as_in_the_team(method, rule):
    if rule == "side" and method not in ("case2", "case4"):
        pytest.skip("the side variant is for Cases 2 and 4")
    rng = np.random.default_rng(len(method) + len(rule))
    n, n_p = 5, 30
    centers, radii = np.array([[0.0, 0.0, 5.0], [4.0, 1.0, 8.0]]), np.array([2.0, 1.5])
    config = AvoidanceConfig(method, distance=7.0, directions=("x", "y", "z", "z", "x"), evasion=(1, -1, 1, -1, 1),
                             rule=rule)
    context = RuleContext(n, n_p, 0.05, centers, radii)
    team_rule, own_rules = (avoidance_rule(method).factory(config, context) for _ in range(2))
    network = Network(np.array([[0, 1, 0, 0, 1], [1, 0, 1, 0, 0], [0, 1, 0, 1, 0], [0, 0, 1, 0, 1], [1, 0, 0, 1, 0]]))
    everyone = np.arange(n)
    for _ in range(20):
        positions = rng.uniform(-6, 6, (n, 3)) + [0, 0, 6]
        free = positions[:, :, None] + np.cumsum(rng.normal(0, 0.3, (n, 3, n_p)), axis=2)
        sent = Broadcasts(positions, np.zeros(n), 0.0)

        def knowledge(agents):
            return Knowledge(agents, 0.0, positions[agents], np.zeros((len(agents), 3)), free[agents],
                             network.deliver(agents, sent), centers, radii)

        together = team_rule.rows(knowledge(everyone))
        for i in range(n):
            alone = own_rules.rows(knowledge(np.array([i])))
            mine = together.agent == i
            for field in ("weights", "first", "last", "lower", "upper"):
                np.testing.assert_array_equal(getattr(alone, field), getattr(together, field)[mine], err_msg=field)


def _constrained_batch(rng, P, n_p=60):
    g = 1 - np.exp(-np.arange(1, n_p + 1) / 10)
    G = np.column_stack([g, np.r_[0, g[:-1]]])
    H = G.T @ G * 1.001
    error = rng.normal(0, 3, (P, n_p)).cumsum(axis=1) / 10
    lower, upper = -rng.uniform(1, 12, P), rng.uniform(1, 12, P)
    cap = rng.uniform(-0.5, 2.0, (P, 1))  # an upper bound on the predicted output, some infeasible
    high = np.broadcast_to(cap - rng.normal(0, 1, (P, 1)), (P, n_p)).copy()
    low = np.where(rng.random((P, n_p)) < 0.1, high - 3.0, -np.inf)
    one = np.ones((P, 2))
    return MoveBatch(np.broadcast_to(H, (P, 2, 2)).copy(), -error @ G, lower[:, None] * one, upper[:, None] * one,
                     Rows(np.broadcast_to(G, (P, n_p, 2)).copy(), low, high))


@pytest.mark.parametrize("mode", ["barrier", "hard"])
def test_a_batch_of_problems_equals_each_problem_solved_alone(mode):
    rng = np.random.default_rng(11)
    P = 40
    batch = _constrained_batch(rng, P)
    settings = KernelSettings(mode=mode)
    together = solve_moves(batch, [ProblemSlot() for _ in range(P)], settings)
    for p in range(P):
        alone = solve_moves(batch.take([p]), [ProblemSlot()], settings)
        assert together.status[p] == alone.status[0]
        np.testing.assert_array_equal(together.moves[p], alone.moves[0])
        assert together.newton_iterations[p] == alone.newton_iterations[0]
    assert {"optimal", "softened"} <= set(together.status)  # both kinds were exercised
    # every solution is inside the box and meets the (relaxed) rows
    C = batch.rows.matrix
    r = np.einsum("pki,pi->pk", C, together.moves)
    s = together.relaxation[:, None]
    assert np.all(r <= batch.rows.high + s + 1e-6) and np.all(r >= batch.rows.low - s - 1e-6)
    assert np.all(together.moves >= batch.lower - 1e-12) and np.all(together.moves <= batch.upper + 1e-12)


def _axis_problem(rng, n_p=60):
    g = 1 - np.exp(-np.arange(1, n_p + 1) / 10)
    G = np.column_stack([g, np.r_[0, g[:-1]]])
    H = G.T @ G * 1.001
    free = rng.normal(0, 1, n_p)
    high = np.where(rng.random(n_p) < 0.5, 0.8 - free, np.inf)
    low = np.where(rng.random(n_p) < 0.5, -0.8 - free, -np.inf)
    return G, H, rng.normal(0, 5, 2), low, high


def test_relaxation_lp_equals_scipy_linprog():
    rng = np.random.default_rng(7)
    for _ in range(30):
        G, _, _, low, high = _axis_problem(rng)
        lp = RelaxationLp()
        s, x = lp.solve(G, low, high, np.full(2, -0.5), np.full(2, 0.5))
        up, lo = np.isfinite(high), np.isfinite(low)
        A = np.vstack([np.hstack([G[up], -np.ones((up.sum(), 1))]), np.hstack([-G[lo], -np.ones((lo.sum(), 1))])])
        ref = linprog([0, 0, 1.0], A_ub=A, b_ub=np.r_[high[up], -low[lo]], bounds=[(-0.5, 0.5)] * 2 + [(0, None)],
                      method="highs")
        assert s == pytest.approx(ref.x[-1], abs=1e-9)
        r = G @ x
        assert np.all(r <= high + s + 1e-9) and np.all(r >= low - s - 1e-9)


def test_working_set_qp_equals_the_full_qp():
    rng = np.random.default_rng(3)
    for _ in range(40):
        G, H, g, low, high = _axis_problem(rng)
        low, high = np.minimum(low, -0.1), np.maximum(high, 0.1)  # feasible at du = 0
        full = ProxqpBackend(working_set=False).solve(H, g, G, low, high)
        reduced = ProxqpBackend(working_set=True).solve(H, g, G, low, high)
        cost = lambda x: 0.5 * x @ H @ x + g @ x  # noqa: E731
        assert cost(reduced) == pytest.approx(cost(full), rel=1e-6, abs=1e-8)
        r = G @ reduced
        assert np.all(r <= high + 1e-6) and np.all(r >= low - 1e-6)


def test_the_compiled_pair_minima_equal_the_plain_computation_bit_for_bit():
    """`mjdmc.sim.pair_minima` (skipping the pairs no sample can bring closer) against every pair's distance at
    every sample in NumPy: the same per-pair minima and times, closest pair, its time, and the time below
    the safety distance, exactly; on 40 quads whose pairs approach, cross and recede over 30 periods."""
    from mjdmc.plant.scene import SceneConfig, build_scene
    from mjdmc.sim.distances import DistanceMonitor, pair_distances

    n, S = 40, 12
    rng = np.random.default_rng(5)
    angles = 2 * np.pi * np.arange(n) / n
    start = np.column_stack([12 * np.cos(angles), 12 * np.sin(angles), np.full(n, 5.0)])
    scene = build_scene(SceneConfig(starts=tuple((x, y, z, 0.0) for x, y, z in start)))
    monitor = DistanceMonitor(scene, 1.5)
    first, second = np.triu_indices(n, k=1)
    pair_min, pair_time = np.full(len(first), np.inf), np.full(len(first), np.nan)
    best, violation, skipped_somewhere = (np.inf, None, None), 0.0, False
    dt = float(scene.model.opt.timestep)
    for period in range(30):  # an antipodal swap through the centre, with a jitter
        times = period * S * dt + dt * np.arange(1, S + 1)
        share = np.clip(times / (30 * S * dt), 0, 1)[:, None, None]
        positions = start * (1 - 2 * share) + rng.normal(0, 0.05, (S, n, 3)) + np.array([0, 0, 10.0]) * share
        before = monitor.pair_minimum.copy()
        monitor.update_batch(times, positions)
        d = pair_distances(positions, first, second)  # (S, P): the plain computation
        closer = d.min(axis=0) < pair_min
        pair_time[closer] = times[d[:, closer].argmin(axis=0)]
        np.minimum(pair_min, d.min(axis=0), out=pair_min)
        closest = d.min(axis=1)
        s = int(np.argmin(closest))
        if closest[s] < best[0]:
            k = int(np.argmin(d[s]))
            best = (float(d[s, k]), (int(first[k]) + 1, int(second[k]) + 1), float(times[s]))
        violation += dt * int(np.count_nonzero(closest < 1.5))
        skipped_somewhere |= bool(np.any((d.min(axis=0) >= before) & np.isfinite(before)))
        np.testing.assert_array_equal(monitor.pair_minimum, pair_min)
        np.testing.assert_array_equal(monitor.pair_minimum_time, pair_time)
        assert (monitor.min_pair_distance, monitor.min_pair, monitor.min_pair_time) == best
        assert monitor.safety_violation_time == violation
    assert violation > 0 and skipped_somewhere  # both branches were exercised
