"""Every option flown: each consensus reading x input-constraint mode x QP solver route x engine.

A short formation flight on the thesis' linear plant (`tests/data/formation.toml`:
the thesis' four agents and ring, started at the formation's altitude, 3 s),
with Case 2 on so that the move problems carry output rows and the QP
backend is called in both input-constraint modes (the barrier's Newton
steps, the hard-bounds QP).  Each flight must bring the formation error
down, keep the commands within the limits and really call its backend; both
engines must fly it identically; and the desired positions the team reports
must be the reading's (4.3) of the positions the agents broadcast.
"""

from __future__ import annotations

from contextlib import contextmanager
from functools import lru_cache
from itertools import product
from pathlib import Path
from collections.abc import Iterator

import numpy as np
import pytest
import qpsolvers

import mjdmc.control.optimization.qp_backend as qp_backend
from mjdmc.control.dmc.config import CONSENSUS_READINGS
from mjdmc.control.optimization.kernel import INPUT_CONSTRAINT_MODES
from mjdmc.run import RunResult, load_scenario, simulate
from mjdmc.sim.metrics import formation_error

FORMATION = Path(__file__).resolve().parent / "data" / "formation.toml"
#: the default route (persistent ProxSuite) and the generic qpsolvers route with another backend
SOLVERS = ["proxqp"] + [s for s in ("highs", "daqp", "osqp", "clarabel", "piqp", "quadprog")
                        if s in qpsolvers.available_solvers][:1]
RULE = ("avoidance.method=case2", 'avoidance.directions=["x", "z", "y", "z"]', "avoidance.distance=6.0")
OPTIONS = list(product(CONSENSUS_READINGS, INPUT_CONSTRAINT_MODES, SOLVERS))


def test_a_second_qp_backend_is_installed():
    assert len(SOLVERS) == 2, qpsolvers.available_solvers


@contextmanager
def counting_backend_calls() -> Iterator[list[int]]:
    """Count the QP backends' `solve` calls (every route) while the block runs."""
    calls = [0]
    saved = {cls: cls.solve for cls in (qp_backend.ProxqpBackend, qp_backend.DaqpBackend, qp_backend.QpsolversBackend)}

    def spy(original):
        def solve(self, *args, **kwargs):
            calls[0] += 1
            return original(self, *args, **kwargs)
        return solve

    try:
        for cls, original in saved.items():
            cls.solve = spy(original)
        yield calls
    finally:
        for cls, original in saved.items():
            cls.solve = original


@lru_cache(maxsize=None)
def fly(consensus: str, mode: str, solver: str, engine: str) -> tuple[RunResult, int]:
    """The formation flight with these options; (result, number of QP backend calls)."""
    scenario = load_scenario(FORMATION, [f"control.consensus={consensus}", f"control.input_constraint={mode}",
                                         f"control.solver={solver}", f"control.engine={engine}", *RULE])
    with counting_backend_calls() as calls:
        result = simulate(scenario)
    return result, calls[0]


def error_of(result: RunResult) -> np.ndarray:
    n = len(result.scenario.starts)
    formation = result.scenario.formation
    return formation_error(result.trajectory["position"], formation.slot_offsets(n), formation.altitudes(n))


@pytest.mark.parametrize("engine", ["batched", "per_agent"])
@pytest.mark.parametrize("consensus, mode, solver", OPTIONS)
def test_every_option_flies_the_formation_closer(consensus, mode, solver, engine):
    result, calls = fly(consensus, mode, solver, engine)
    error = error_of(result)
    assert error[-1] < 0.95 * error[0], (error[0], error[-1])
    assert result.trajectory["constraint_active"].any() and calls > 0  # the solver route was really taken
    limits = result.scenario.control.limits.per_axis
    assert np.all(np.abs(result.trajectory["inputs"]) <= limits + 1e-9)


@pytest.mark.parametrize("consensus, mode, solver", OPTIONS)
def test_both_engines_fly_every_option_identically(consensus, mode, solver):
    batched, _ = fly(consensus, mode, solver, "batched")
    per_agent, _ = fly(consensus, mode, solver, "per_agent")
    for key in ("position", "euler", "inputs", "constraint_active", "desired"):
        np.testing.assert_array_equal(batched.trajectory[key], per_agent.trajectory[key], err_msg=key)


@pytest.mark.parametrize("engine", ["batched", "per_agent"])
@pytest.mark.parametrize("consensus", CONSENSUS_READINGS)
def test_desired_positions_are_the_readings_consensus(consensus, engine):
    """(4.3) recomputed from the flight's own samples: the positions and yaws the agents measured
    (and broadcast) at each step, the ring's slot offsets, a_ij and d_i of the topology."""
    result, _ = fly(consensus, "barrier", "proxqp", engine)
    traj, scenario = result.trajectory, result.scenario
    a = np.array(scenario.adjacency, dtype=float)
    degree = a.sum(axis=1)
    n = len(a)
    offsets = scenario.formation.slot_offsets(n)
    relative = np.zeros((n, n, 3))
    relative[:, :, :2] = offsets[None, :, :] - offsets[:, None, :]  # x_r,ij = o_j - o_i (2.12)
    dt = scenario.control.sample_time
    desired = traj["desired"][:, :, [0, 1, 3]]
    own = np.concatenate([traj["position"][:, :, :2], traj["euler"][:, :, 2:]], axis=2)  # (T, N, 3) x, y, psi
    if consensus == "information_state":
        # xi(0) = the start; each step xi_i += delta sum_j a_ij (xi_j - xi_i - r_ij) on the broadcast xi
        xi = np.array(scenario.starts, dtype=float)[:, [0, 1, 3]]
        expected = []
        for _ in range(len(desired)):
            xi = xi + dt * np.einsum("ij,ijk->ik", a, xi[None, :, :] - xi[:, None, :] - relative)
            expected.append(xi)
        expected = np.array(expected)
    else:
        disagreement = np.einsum("ij,tijk->tik", a, own[:, None, :, :] - own[:, :, None, :] - relative)
        gain = dt if consensus == "euler_step" else 1.0 / degree[None, :, None]
        expected = own + gain * disagreement
    np.testing.assert_allclose(desired, expected, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(traj["desired"][:, :, 2], np.broadcast_to(scenario.formation.altitudes(n),
                                                                             (len(desired), n)))
