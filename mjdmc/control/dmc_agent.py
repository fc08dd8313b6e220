"""One agent's DMC controller: consensus setpoints, prediction, per-axis optimisation.

Per control step (Algorithm 1 without avoidance, Fig. 5.5):
1. desired positions by consensus over the received messages (4.3), in the
   reading chosen in `DmcConfig.consensus` (`mjdmc.control.consensus`);
   z_d is preassigned;
2. per axis: correct the prediction with the measurement (4.14), build the
   setpoint trajectory (4.4) starting at the measured output, the error
   (4.5), and the rate bounds (5.7)-(5.8) that keep u_f + u^- + du within
   the limits; optimise (5.9)/(5.10); apply the first move (4.10), update
   the prediction (4.13) and shift it;
3. output u = u_f + u_mpc per axis, u_f = -K s from (4.1).

With avoidance (`mjdmc.control.avoidance`), step 2 first corrects every
axis' prediction, then turns the x, y, z predictions and the neighbours'
positions into output bounds, which become rows of G (5.4)-(5.5).

Computation time per axis (Table 6.2's "formulate the optimisation
function, formulate the constraints, solve"): the axis' own work plus the
shared consensus and constraint generation, counted on every axis.

Start (our choice, documented in docs/dmc.md): u_mpc starts at the hold
input K[0] y(0), so an agent at rest at its start pose is at equilibrium
and the constant initial free response y(0) is exact.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from mjdmc.control.avoidance import AgentAvoidance
from mjdmc.control.consensus import desired_from_neighbours
from mjdmc.control.dmc_config import DmcConfig
from mjdmc.control.dynamic_matrix import AxisDmcModel
from mjdmc.control.linear_model import AXES
from mjdmc.control.network import Message
from mjdmc.control.optimizer import MoveOptimizer
from mjdmc.control.prediction import FreeResponse
from mjdmc.control.state_feedback import StateFeedback, axis_states
from mjdmc.control.step_response import step_response
from mjdmc.errors import SimulationError
from mjdmc.plant.state import AgentStates


@dataclass(frozen=True)
class DmcDesign:
    """What every agent shares: the feedback law and the four axis models."""

    config: DmcConfig
    feedback: StateFeedback
    axes: tuple[AxisDmcModel, ...]

    @classmethod
    def build(cls, config: DmcConfig, feedback: StateFeedback) -> "DmcDesign":
        design = feedback.design
        axes = tuple(
            AxisDmcModel.build(step_response(design.models[a], design.gains[a], config.sample_time,
                                             config.prediction_horizon),
                               config.control_horizon, config.move_suppression[a])
            for a in AXES)
        return cls(config=config, feedback=feedback, axes=axes)


@dataclass
class AgentLog:
    """Per-step records of one agent: solve time per axis [s] and solver counts."""

    solve_time: list[list[float]] = field(default_factory=lambda: [[] for _ in AXES])
    softened: int = 0
    inexact: int = 0
    qp_calls: int = 0
    newton_iterations: int = 0


class DmcAgent:
    """The DMC controller of agent `index` (0-based)."""

    def __init__(self, index: int, design: DmcDesign, start: np.ndarray, relative: np.ndarray,
                 altitude: float, avoidance: AgentAvoidance | None = None):
        """`start` (x, y, z, psi); `relative` (d, 2): x_r,ij = o_j - o_i for each in-neighbour j in order."""
        self.index = index
        self.design = design
        cfg = design.config
        self.start = np.asarray(start, dtype=float)
        self.relative = np.asarray(relative, dtype=float).reshape(-1, 2)
        self.altitude = float(altitude)
        self.avoidance = avoidance
        self._gains = [design.feedback.design.gains[a] for a in AXES]
        outputs = self.start.copy()
        self.u_mpc = design.feedback.output_gain * outputs
        self.predictions = [FreeResponse(m.step, y) for m, y in zip(design.axes, outputs)]
        self.optimizers = [MoveOptimizer(m, cfg.input_constraint, cfg.barrier_weight, cfg.solver)
                           for m in design.axes]
        self._approach = 1.0 - cfg.setpoint_filter ** np.arange(1, cfg.prediction_horizon + 1)
        self._upper = cfg.limits.per_axis
        self.desired = self.start.copy()
        self.desired[2] = self.altitude
        #: information state (x, y, psi) of the "information_state" reading of (4.3)
        self.information = self.start[[0, 1, 3]].copy()
        self.log = AgentLog()

    def desired_positions(self, own: AgentStates, inbox: list[Message]) -> np.ndarray:
        """(x_d, y_d, z_d, psi_d) by consensus (4.3); a root holds its start."""
        desired = np.empty(4)
        desired[2] = self.altitude
        if not inbox:
            desired[[0, 1, 3]] = self.start[[0, 1, 3]]
            return desired
        if len(inbox) != len(self.relative):
            raise SimulationError(f"agent {self.index + 1}: expected {len(self.relative)} messages, got {len(inbox)}")
        cfg = self.design.config
        if cfg.consensus == "information_state":
            theirs = np.array([m.information for m in inbox])
            relative = np.column_stack([self.relative, np.zeros(len(inbox))])
            self.information = desired_from_neighbours(self.information, theirs, relative, cfg.consensus,
                                                       cfg.sample_time)
            desired[[0, 1, 3]] = self.information
            return desired
        xy = np.array([m.position[:2] for m in inbox])
        desired[:2] = desired_from_neighbours(own.position[0, :2], xy, self.relative, cfg.consensus,
                                              cfg.sample_time)
        yaws = np.array([[m.yaw] for m in inbox])
        desired[3] = desired_from_neighbours(own.euler[0, 2:3], yaws, np.zeros_like(yaws), cfg.consensus,
                                             cfg.sample_time)[0]
        return desired

    def step(self, own: AgentStates, inbox: list[Message]) -> np.ndarray:
        """Axis inputs (4,) u = u_f + u_mpc for this control step."""
        tic = time.perf_counter()
        self.desired = desired = self.desired_positions(own, inbox)
        s = axis_states(own)
        states = [s[axis][0] for axis in AXES]
        for prediction, state in zip(self.predictions, states):
            prediction.correct(state[0])  # (4.14)
        lower = upper = None
        if self.avoidance is not None:
            neighbours = np.array([m.position for m in inbox]).reshape(-1, 3)
            free_xyz = np.array([p.free() for p in self.predictions[:3]])
            lower, upper = self.avoidance.bounds(own.position[0], free_xyz, neighbours)
        shared = time.perf_counter() - tic  # consensus and constraint generation, counted on every axis
        command = np.empty(4)
        for k in range(4):
            tic = time.perf_counter()
            state, prediction = states[k], self.predictions[k]
            u_f = -(state @ self._gains[k])
            y = state[0]
            free = prediction.free()
            error = y + (desired[k] - y) * self._approach - free  # (4.4)-(4.5)
            lower_rate = -self._upper[k] - self.u_mpc[k] - u_f  # (5.7)-(5.8)
            upper_rate = self._upper[k] - self.u_mpc[k] - u_f
            rows = (None, None)
            if lower is not None and k < 3:
                rows = output_rows(free, lower[k], upper[k])
            solution = self.optimizers[k].solve(error, lower_rate, upper_rate, *rows)
            move = solution.moves[0]
            self.u_mpc[k] += move  # (4.10)
            prediction.apply(move)  # (4.13)
            prediction.shift()
            command[k] = u_f + self.u_mpc[k]
            self.log.solve_time[k].append(time.perf_counter() - tic + shared)
            self.log.softened += solution.status == "softened"
            self.log.inexact += solution.status == "inexact"
            self.log.qp_calls += solution.qp_calls
            self.log.newton_iterations += solution.newton_iterations
        return command


def output_rows(free: np.ndarray, lower: np.ndarray, upper: np.ndarray):
    """(5.4)-(5.5): x_min <= free + G du <= x_max as bounds on G du, (x_min - free, x_max - free)."""
    return lower - free, upper - free
