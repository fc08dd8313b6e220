"""The fast path: every agent's DMC controller stepped together in arrays.

`BatchedTeam` computes exactly what `DistributedTeam` does (the reference:
one `DmcAgent.step` per agent, Algorithm 1), with the per-agent work that
has the same shape for every agent done once for the whole team:

- consensus (4.3) as sums over the rows of the adjacency matrix: agent i's
  desired position uses a_ij, i.e. only its in-neighbours' positions, the
  same numbers its inbox holds (`mjdmc.control.network`);
- prediction correction (4.14), setpoint trajectory (4.4)-(4.5), rate
  bounds (5.7)-(5.8), feedback u_f = -K s and the prediction update
  (4.13) on an (N, 4, n_p + 1) array;
- the barrier problems (5.9) with no active output constraint: the same
  damped Newton iteration as `MoveOptimizer` (same start, fraction-to-boundary
  rule, Armijo backtracking and stopping test), for all of them at once.

Problems with an active output constraint (avoidance) are solved together
by `mjdmc.control.batched_barrier` (the same Newton iteration; its QP
subproblems by verified active-set guesses, the rest by each agent's own
ProxSuite backend) when n_u = 2, else one by one by the agent's own
`MoveOptimizer`, as in the reference.  The agents' `DmcAgent` objects keep their state
as views into the team's arrays, so logs, predictions and avoidance state
read the same as with the reference.  Results agree with the reference to
floating-point rounding (the order of sums differs; test).

Computation time per axis (Table 6.2's quantity) is the team's shared work
divided over the N x 4 axis problems, plus, for a constrained problem, its
share of the constrained batch (or its own solve time).  Only the barrier mode with mu > 0 is batched; the other
modes use the reference path.
"""

from __future__ import annotations

import time

import numpy as np

from mjdmc.control.avoidance import team_bounds
from mjdmc.control.batched_barrier import damped_update, solve_barrier_batch
from mjdmc.control.dmc_agent import DmcAgent, output_rows
from mjdmc.control.network import Network
from mjdmc.control.optimizer import _INTERIOR
from mjdmc.control.team import DistributedTeam
from mjdmc.plant.state import AgentStates


class BatchedTeam(DistributedTeam):
    """All agents of a team stepped together; same interface and results as `DistributedTeam`."""

    def __init__(self, agents: list[DmcAgent], network: Network, offsets: np.ndarray, altitudes: np.ndarray):
        super().__init__(agents, network, offsets, altitudes)
        design = agents[0].design
        cfg = design.config
        self.config = cfg
        n = len(agents)
        self.n = n
        self.adjacency = np.asarray(network.adjacency, dtype=float)
        self.degree = self.adjacency.sum(axis=1)
        self.roots = self.degree == 0
        # sum_j a_ij x_r,ij with x_r,ij = o_j - o_i
        self.relative_sum = self.adjacency @ offsets - self.degree[:, None] * offsets
        self.start = np.array([a.start for a in agents])
        self.altitude = np.array([a.altitude for a in agents])
        self.G = np.array([m.G for m in design.axes])  # (4, n_p, n_u)
        self.H = np.array([m.hessian for m in design.axes])  # (4, n_u, n_u)
        self.approach = agents[0]._approach
        self.limit = cfg.limits.per_axis
        self.mu = cfg.barrier_weight
        self.tolerance = agents[0].optimizers[0].tolerance
        self.max_newton = agents[0].optimizers[0].max_newton
        self.batched = cfg.input_constraint == "barrier" and self.mu > 0
        # state as arrays; the agents see views
        self.values = np.array([[p.values for p in a.predictions] for a in agents])  # (N, 4, n_p + 1)
        self.u_mpc = np.array([a.u_mpc for a in agents])
        self.information = np.array([a.information for a in agents])
        self.step_response = np.array([m.step for m in design.axes])  # (4, n_p)
        for i, a in enumerate(agents):
            a.u_mpc = self.u_mpc[i]
            for k, p in enumerate(a.predictions):
                p.values = self.values[i, k]
        self.desired = np.array([a.desired for a in agents])
        for i, a in enumerate(agents):
            a.information, a.desired = self.information[i], self.desired[i]
        self.in_neighbours = network.in_neighbours
        self.n_u = cfg.control_horizon
        self.avoidances = [a.avoidance for a in agents] if agents[0].avoidance is not None else []

    def desired_positions(self, states: AgentStates) -> np.ndarray:
        """(N, 4) desired (x, y, z, psi) by consensus (4.3) for every agent; roots hold their start."""
        cfg = self.config
        desired = np.empty((self.n, 4))
        desired[:, 2] = self.altitude
        A, deg = self.adjacency, self.degree[:, None]
        if cfg.consensus == "information_state":
            xi = self.information
            rel = np.column_stack([self.relative_sum, np.zeros(self.n)])
            xi = np.where(self.roots[:, None], xi, xi + cfg.sample_time * (A @ xi - deg * xi - rel))
            self.information[:] = xi  # the agents' information states are views of it
            desired[:, [0, 1, 3]] = xi
        else:
            own = np.column_stack([states.position[:, :2], states.euler[:, 2]])
            rel = np.column_stack([self.relative_sum, np.zeros(self.n)])
            disagreement = A @ own - deg * own - rel
            if cfg.consensus == "euler_step":
                d = own + cfg.sample_time * disagreement
            else:  # normalised
                d = own + disagreement / np.maximum(deg, 1)
            desired[:, [0, 1, 3]] = d
        desired[self.roots] = self.start[self.roots]
        desired[self.roots, 2] = self.altitude[self.roots]
        return desired

    def compute(self, time_now: float, states: AgentStates) -> np.ndarray:
        if not self.batched:
            return super().compute(time_now, states)
        tic = time.perf_counter()
        n, values = self.n, self.values
        self.desired[:] = desired = self.desired_positions(states)  # the agents' `desired` are views
        outputs = np.column_stack([states.position, states.euler[:, 2]])  # y per axis (N, 4)
        values += (outputs - values[:, :, 0])[:, :, None]  # (4.14)
        free = values[:, :, 1:]
        u_f = self.agents[0].design.feedback.feedback(states)  # (N, 4)
        error = outputs[:, :, None] + (desired - outputs)[:, :, None] * self.approach - free  # (4.4)-(4.5)
        lower = -self.limit - self.u_mpc - u_f  # (5.7)-(5.8)
        upper = self.limit - self.u_mpc - u_f
        rows = {}
        if self.avoidances:
            bounds = team_bounds(self.avoidances, states.position, free[:, :3], self.in_neighbours)
            if bounds is None:  # cases without a team form: each agent's own
                bounds = [a.avoidance.bounds(states.position[i], free[i, :3],
                                             states.position[self.in_neighbours[i]].reshape(-1, 3))
                          for i, a in enumerate(self.agents)]
                lo = np.array([b[0][:, 0] for b in bounds])
                hi = np.array([b[1][:, 0] for b in bounds])
            else:
                lo, hi = bounds
            for i, k in zip(*np.nonzero(np.isfinite(lo) | np.isfinite(hi))):
                rows[(i, k)] = output_rows(free[i, k], lo[i, k], hi[i, k])
        c = -np.stack([error[:, k] @ self.G[k] for k in range(4)], axis=1)  # (N, 4, n_u)
        moves = np.empty((n, 4))
        plain = np.ones((n, 4), dtype=bool)
        for i, k in rows:
            plain[i, k] = False
        iterations = self._newton(c[plain], np.broadcast_to(self.H, (n, 4) + self.H.shape[1:])[plain],
                                  lower[plain], upper[plain], moves, plain)
        shared = (time.perf_counter() - tic) / (n * 4)
        own = np.zeros((n, 4))
        if rows and self.n_u == 2:  # every constrained problem in one batch
            t0 = time.perf_counter()
            keys = list(rows)
            i_, k_ = np.array(keys).T
            result = solve_barrier_batch([self.agents[i].optimizers[k] for i, k in keys], self.H[k_], self.G[k_],
                                         c[i_, k_], lower[i_, k_], upper[i_, k_],
                                         np.array([rows[key][0] for key in keys]),
                                         np.array([rows[key][1] for key in keys]))
            moves[i_, k_] = result.moves
            for (i, k), status, its, qps in zip(keys, result.status, result.iterations, result.qp_calls):
                log = self.agents[i].log
                log.softened += status == "softened"
                log.inexact += status == "inexact"
                log.qp_calls += int(qps)
                log.newton_iterations += int(its)
            own[i_, k_] = (time.perf_counter() - t0) / len(keys)
            rows = {}
        for (i, k), (low, high) in rows.items():
            t0 = time.perf_counter()
            solution = self.agents[i].optimizers[k].solve(error[i, k], lower[i, k], upper[i, k], low, high)
            moves[i, k] = solution.moves[0]
            log = self.agents[i].log
            log.softened += solution.status == "softened"
            log.inexact += solution.status == "inexact"
            log.qp_calls += solution.qp_calls
            log.newton_iterations += solution.newton_iterations
            own[i, k] = time.perf_counter() - t0
        t0 = time.perf_counter()
        self.u_mpc += moves  # (4.10)
        values[:, :, 1:] += self.step_response[None] * moves[:, :, None]  # (4.13)
        values[:, :, :-1] = values[:, :, 1:]  # shift
        command = u_f + self.u_mpc
        shared += (time.perf_counter() - t0) / (n * 4)
        for i, a in enumerate(self.agents):
            for k in range(4):
                a.log.solve_time[k].append(shared + own[i, k])
        for (i, _), it in zip(np.argwhere(plain), iterations):
            self.agents[i].log.newton_iterations += int(it)
        return command

    def _newton(self, c: np.ndarray, H: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                moves: np.ndarray, where: np.ndarray) -> np.ndarray:
        """`MoveOptimizer._solve_barrier` without output rows, for B problems at once:
        c (B, n_u), H (B, n_u, n_u), bounds (B,).  Writes the first moves into moves[where];
        returns the Newton iterations per problem.  Converged problems are frozen (masks), so
        each problem takes exactly the iterates the scalar optimiser takes.  (It shares the line
        search with `solve_barrier_batch` but not its linear algebra: merging the two changes
        rounding, which the avoidance runs amplify into different outcomes, docs/avoidance.md.)"""
        mu, tol = self.mu, self.tolerance
        margin = _INTERIOR * (upper - lower)
        lo, up = lower[:, None], upper[:, None]
        x = np.clip(_solve(H, -c), (lower + margin)[:, None], (upper - margin)[:, None])

        def cost(z):
            return 0.5 * _quadratic(H, z) + np.sum(c * z, axis=1) - mu * np.sum(np.log(up - z) + np.log(z - lo), axis=1)

        iterations = np.zeros(len(c), dtype=int)
        done = np.zeros(len(c), dtype=bool)
        diagonal = np.arange(c.shape[1])
        with np.errstate(divide="ignore", invalid="ignore"):
            f0 = cost(x)
            for it in range(1, self.max_newton + 1):
                iterations[~done] = it
                to_up, to_low = up - x, x - lo
                inv_up, inv_low = 1.0 / to_up, 1.0 / to_low
                grad = _matvec(H, x) + c + mu * (inv_up - inv_low)
                hess = H.copy()
                hess[:, diagonal, diagonal] += mu * (inv_up * inv_up + inv_low * inv_low)
                step = -_solve(hess, grad)
                decrement = -np.sum(grad * step, axis=1)
                done |= decrement <= 2 * tol * np.maximum(1.0, np.abs(f0))
                if done.all():
                    break
                damped_update(x, f0, step, to_up, to_low, decrement, ~done, cost)
        moves[where] = x[:, 0]
        return iterations


def _matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Batched A x: (B, n, n), (B, n) -> (B, n)."""
    if A.shape[1] == 2:
        return np.column_stack([A[:, 0, 0] * x[:, 0] + A[:, 0, 1] * x[:, 1],
                                A[:, 1, 0] * x[:, 0] + A[:, 1, 1] * x[:, 1]])
    return np.einsum("bij,bj->bi", A, x)


def _quadratic(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Batched x' A x."""
    return np.sum(x * _matvec(A, x), axis=1)


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Batched A^-1 b for symmetric positive definite A (closed form for 2 x 2)."""
    if A.shape[1] == 2:
        a, off, d = A[:, 0, 0], A[:, 0, 1], A[:, 1, 1]
        det = a * d - off * A[:, 1, 0]
        return np.column_stack([(d * b[:, 0] - off * b[:, 1]) / det, (a * b[:, 1] - A[:, 1, 0] * b[:, 0]) / det])
    return np.linalg.solve(A, b[..., None])[..., 0]
