"""The fast control path gives the results of the code before it (issue 6).

- every thesis scenario, flown 1 s, matches the numbers the pre-optimisation
  code (commit 4db4007) produced (`tests/data/pinned_1s.json`, made by
  `tools/pin_metrics.py`) to 1e-4 m / rad, and exactly in its counts: the
  remaining differences are QP solver tolerance, amplified by the flight;
- the batched team equals the per-agent reference (to rounding where no QP is
  solved, to the QP solver's tolerance where one is);
- each fast component equals the code it replaces.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

from mjdmc.control.avoidance import AgentAvoidance, AvoidanceConfig, team_bounds
from mjdmc.control.qp_backend import ProxqpBackend
from mjdmc.control.relaxation import RelaxationLp
from mjdmc.run import load_scenario, simulate

ROOT = Path(__file__).resolve().parents[1]
PINNED = json.loads((ROOT / "tests" / "data" / "pinned_1s.json").read_text())
TOLERANCE = 1e-4  # [m], [rad]


@pytest.mark.parametrize("name", sorted(PINNED))
def test_thesis_scenarios_match_the_code_before_the_fast_path(name):
    pinned = PINNED[name]
    result = simulate(load_scenario(ROOT / "scenarios" / "thesis" / f"{name}.toml", ["duration=1"]))
    m = result.metrics
    np.testing.assert_allclose(result.trajectory["position"][-1], pinned["final_position"], rtol=0, atol=TOLERANCE)
    for key in ("min_pair_distance_m", "min_obstacle_clearance_m", "max_abs_roll_rad", "max_abs_pitch_rad"):
        if pinned[key] is None:
            assert m[key] is None
        else:
            assert m[key] == pytest.approx(pinned[key], abs=TOLERANCE), key
    for key in ("qp_failures", "quad_contacts", "obstacle_contacts"):
        assert m[key] == pinned[key], key


@pytest.mark.parametrize("name", ["baseline", "case1", "case2", "case3", "case4"])
def test_batched_team_equals_the_per_agent_reference(name):
    path = ROOT / "scenarios" / "thesis" / f"{name}.toml"
    reference = simulate(load_scenario(path, ["duration=1", "control.engine=per_agent"]))
    batched = simulate(load_scenario(path, ["duration=1", "control.engine=batched"]))
    # rounding-level differences in the QPs' data, amplified by the solver's tolerance (1e-7) on these
    # ill-conditioned problems (case4: one thrust command differs by 2.6e-4 N of 19.8 N) and by the flight
    for key, atol in (("position", TOLERANCE), ("euler", TOLERANCE), ("inputs", 1e-3), ("constraint_active", 0)):
        np.testing.assert_allclose(batched.trajectory[key], reference.trajectory[key], rtol=0, atol=atol, err_msg=key)
    for key in ("qp_failures", "qp_inexact", "quad_contacts", "obstacle_contacts"):
        assert batched.metrics[key] == reference.metrics[key], key
    # the same Newton iterations (one more or less where a QP's tolerance decides the stopping test)
    a = np.array([x.log.newton_iterations for x in reference.team.agents])
    b = np.array([x.log.newton_iterations for x in batched.team.agents])
    assert np.all(np.abs(a - b) <= 0.01 * a + 1)


@pytest.mark.parametrize("case", [2, 4])
def test_team_bounds_equal_each_agents_bounds(case):
    rng = np.random.default_rng(case)
    n, n_p = 5, 30
    centers, radii = np.array([[0.0, 0.0, 5.0], [4.0, 1.0, 8.0]]), np.array([2.0, 1.5])
    config = AvoidanceConfig(case=case, distance=7.0, directions=("x", "y", "z", "z", "x"))
    agents = [AgentAvoidance(config, i, n_p, centers, radii) for i in range(n)]
    twins = [AgentAvoidance(config, i, n_p, centers, radii) for i in range(n)]
    neighbours = [[1, 4], [0, 2], [1, 3], [2, 4], [3, 0]]
    for _ in range(20):
        positions = rng.uniform(-6, 6, (n, 3)) + [0, 0, 6]
        free = positions[:, :, None] + np.cumsum(rng.normal(0, 0.3, (n, 3, n_p)), axis=2)
        lo, hi = team_bounds(agents, positions, free, neighbours)
        for i, twin in enumerate(twins):
            low, high = twin.bounds(positions[i], free[i], positions[neighbours[i]])
            np.testing.assert_array_equal(lo[i], low[:, 0])
            np.testing.assert_array_equal(hi[i], high[:, 0])
            np.testing.assert_array_equal(agents[i].active, twin.active)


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
        lp = RelaxationLp(G)
        s, x = lp.solve(low, high, -0.5, 0.5)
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
        full = ProxqpBackend(G, working_set=False).solve(H, g, low, high)
        reduced = ProxqpBackend(G, working_set=True).solve(H, g, low, high)
        cost = lambda x: 0.5 * x @ H @ x + g @ x  # noqa: E731
        assert cost(reduced) == pytest.approx(cost(full), rel=1e-6, abs=1e-8)
        r = G @ reduced
        assert np.all(r <= high + 1e-6) and np.all(r >= low - 1e-6)


def test_distance_monitor_batch_equals_step_by_step():
    from mjdmc.plant.scene import Obstacle, SceneConfig, build_scene
    from mjdmc.sim.distances import DistanceMonitor

    scene = build_scene(SceneConfig(starts=((0, 0, 0, 0), (3, 0, 0, 0), (0, 3, 0, 0)),
                                    obstacles=(Obstacle((10.0, 10.0, 5.0), 2.0),)))
    one, batch = DistanceMonitor(scene, 1.5), DistanceMonitor(scene, 1.5)
    rng = np.random.default_rng(0)
    for period in range(10):
        times = period * 0.05 + 0.002 * np.arange(1, 26)
        positions = rng.uniform(-3, 8, (25, 3, 3))
        for t, p in zip(times, positions):
            scene.data.qpos[scene.qpos_adr[:, None] + np.arange(3)] = p
            one.update(t)
        batch.update_batch(times, positions)
    for key in ("min_pair_distance", "min_pair", "min_pair_time", "safety_violation_time", "min_obstacle_clearance",
                "min_obstacle_pair", "min_obstacle_time"):
        assert getattr(one, key) == getattr(batch, key), key
    np.testing.assert_array_equal(one.pair_minimum, batch.pair_minimum)


def test_batched_barrier_equals_move_optimizer_on_constrained_problems():
    from mjdmc.control.batched_barrier import solve_barrier_batch
    from mjdmc.control.dmc_agent import DmcDesign
    from mjdmc.control.dmc_config import DmcConfig
    from mjdmc.control.optimizer import MoveOptimizer
    from mjdmc.control.state_feedback import StateFeedback, design_feedback

    design = DmcDesign.build(DmcConfig(), StateFeedback(design_feedback(2.0, 9.81)))
    rng = np.random.default_rng(11)
    model = design.axes[0]
    n_p = model.n_p
    P = 40
    batch = [MoveOptimizer(model) for _ in range(P)]
    single = [MoveOptimizer(model) for _ in range(P)]
    error = rng.normal(0, 3, (P, n_p)).cumsum(axis=1) / 10
    lower, upper = -rng.uniform(1, 12, P), rng.uniform(1, 12, P)
    free = rng.normal(0, 1, (P, 1))
    cap = rng.uniform(0.0, 2.0, (P, 1))  # an upper bound on the predicted output, some infeasible
    high = np.broadcast_to(cap - free, (P, n_p)).copy()
    low = np.full((P, n_p), -np.inf)
    c = -error @ model.G
    result = solve_barrier_batch(batch, np.broadcast_to(model.hessian, (P, 2, 2)), np.broadcast_to(model.G, (P, n_p, 2)),
                                 c, lower, upper, low, high)
    for p in range(P):
        ref = single[p].solve(error[p], lower[p], upper[p], low[p], high[p])
        assert result.status[p] == ref.status
        assert result.moves[p] == pytest.approx(ref.moves[0], abs=1e-6)
    assert {"optimal", "softened"} <= set(result.status)  # both kinds were exercised

