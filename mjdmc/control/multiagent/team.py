"""A team of distributed DMC agents (Algorithm 1, with the avoidance rule of Algorithms 1-4).

Per control step, each agent i, from its own state and its inbox only
(`mjdmc.control.multiagent.network`):

1. desired position by consensus (4.3) over the received messages, in the
   reading of `DmcConfig.consensus` (`consensus`); z_d is preassigned; an
   agent with no in-neighbour (a root) holds its start (x, y, psi); with
   absolute goals (`formation.shape = "goals"`, ours) no consensus: a point
   at most `formation.lead` ahead on the line to the goal, psi_d = 0;
2. per axis: correct the prediction with the measurement (4.14), build the
   setpoint trajectory (4.4) starting at the measured output and the error
   (4.5), the rate bounds (5.7)-(5.8) that keep u_f + u^- + du within the
   limits; the avoidance rule's rows on the predicted outputs (5.4)-(5.5)
   and, with `control.tilt_limit`, the tilt rows (`mjdmc.control.dmc.problems`);
   optimise (5.9)/(5.10) (`mjdmc.control.optimization.kernel`); apply the
   first move (4.10), update the prediction (4.13) and shift it;
3. output u = u_f + u_mpc per axis, u_f = -K s (4.1).

What the rule knows of others (`avoidance.neighbours`): the consensus
in-neighbours' messages ("graph", the thesis), or every agent within
`avoidance.sensing_range` ("range", `Network.deliver_within`); consensus
always uses the graph.  Spheres that move (`[[obstacles]] velocity`) are
known to an agent within `avoidance.sensing_range` of their surface, as
`obstacle_sensor` reads them at each control instant (once for the whole
team, so both engines see the same readings; default: exact).  For a rule
that wants predictions, each agent broadcasts its plan: its corrected free
response (4.14) plus the effect of the later moves of its previous solution
(du_2 .. du_nu, to be applied from now on), i.e. its previous plan shifted
to this step, in the same time alignment as its own free response
(t + delta .. t + n_p delta).

Two engines, the same computation (`DmcConfig.engine`): "per_agent" steps
each agent alone (a batch of one agent: its own inbox, its own problems);
"batched" steps all agents at once (every message delivered at once, the
problems of one shape in one kernel call).  Every operation is per agent
or per problem, so both give identical trajectories (test).

Start (docs/dmc.md, `control.initial_input`): u_mpc starts at the hold
input K[0] y(0) ("hold"), so an agent at rest at its start pose is at
equilibrium and the constant initial free response y(0) is exact, or at
zero ("zero"); the initial free response is y(0) either way.

Computation time per agent and axis (Table 6.2's "formulate the
optimisation function, formulate the constraints, solve"): the step's work
shared by the agents being stepped (consensus, prediction, setpoints,
constraint generation, unconstrained problems) divided over their 4 axes,
plus, for a constrained problem, its share of its kernel call (a coupled
x-y-z problem's share split over its three axes).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from mjdmc.control.avoidance import AvoidanceConfig, AvoidanceRule, Knowledge, RuleContext, avoidance_rule
from mjdmc.control.avoidance.rules import MovingSpheres, sampled_steps
from mjdmc.control.dmc.config import DmcConfig
from mjdmc.control.dmc.design import DmcDesign
from mjdmc.control.dmc.prediction import FreeResponses
from mjdmc.control.dmc.problems import COUPLED, ProblemGroup, TiltRows, coupled_groups, move_problems
from mjdmc.control.feedback.state_feedback import StateFeedback, axis_states, design_feedback
from mjdmc.control.messages import Broadcasts, Inbox
from mjdmc.control.multiagent.consensus import consensus_update, validate_adjacency
from mjdmc.control.multiagent.formation import FormationConfig
from mjdmc.control.multiagent.network import Network
from mjdmc.control.optimization.kernel import COMPILED, ProblemSlot, solve_moves
from mjdmc.control.protocol import COUNTERS, StepTelemetry
from mjdmc.errors import ConfigError
from mjdmc.plant.quad import QuadParams
from mjdmc.plant.state import AgentStates

#: the tilt rows bound the predicted tilt at the horizon steps `sampled_steps(n_p, TILT_STEP_GROWTH)`
#: (27 of 180: every step of the first 0.5 s, then at growing spacing; docs/avoidance.md)
TILT_STEP_GROWTH = 0.2
#: the tilt rows' scale: where a problem's rows conflict, the kernel's least uniform relaxation s relaxes
#: them by s / 1000 [rad] only (the separating rule's first rows by s / 100 [m], its last by s / 10), so
#: that the tilt bound holds while the plane rows give (docs/avoidance.md, "What the method sets")
TILT_STIFFNESS = 1000.0
#: called with each group of constrained problems before it is solved, and the team indices of the
#: agents being stepped (a hook for recording problems, e.g. `mjdmc bench`)
ProblemHook = Callable[[ProblemGroup, np.ndarray], None]


class DmcTeam:
    """N distributed DMC agents behind the loop's `TeamController` interface."""

    def __init__(self, design: DmcDesign, network: Network, starts: np.ndarray, offsets: np.ndarray,
                 altitudes: np.ndarray, rule: AvoidanceRule | None = None,
                 obstacle_centers: np.ndarray | None = None, obstacle_radii: np.ndarray | None = None,
                 sensing_range: float | None = None, goals: np.ndarray | None = None, lead: float = 3.0,
                 moving: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None, obstacle_range: float = np.inf,
                 bound: str = "prediction"):
        """`sensing_range` [m]: the rule knows every agent within it (None: its in-neighbours);
        `goals` (N, 3) [m]: absolute goals instead of consensus (None: consensus over the graph), each
        approached with a desired position at most `lead` [m] ahead (`FormationConfig`); `moving`:
        (centres at t = 0 (K, 3) [m], velocities (K, 3) [m/s], radii (K,) [m]) of the spheres that move,
        known within `obstacle_range` [m] of their surface; `bound`: what the rule's rows bound
        (`AvoidanceConfig.bound`): "prediction", y_hat = free + G du, or "moves", the moves' own effect
        from the measured output, y_m + G du."""
        self.design = design
        self.config = config = design.config
        self.network = network
        self.rule = rule
        self.n = n = len(starts)
        self.start = np.asarray(starts, dtype=float)
        self.offsets = np.asarray(offsets, dtype=float)
        self.altitudes = np.asarray(altitudes, dtype=float)
        self.obstacle_centers = np.zeros((0, 3)) if obstacle_centers is None else np.asarray(obstacle_centers, float)
        self.obstacle_radii = np.zeros(0) if obstacle_radii is None else np.asarray(obstacle_radii, float)
        self.kernel = config.kernel
        #: the tilt model at the steps the tilt rows bound (`TILT_STEP_GROWTH`)
        self._tilt = design.tilt.at(sampled_steps(design.n_p, TILT_STEP_GROWTH))
        self.predictions = FreeResponses(design.step, self.start)
        if config.initial_input == "hold":
            self.u_mpc = design.feedback.output_gain * self.start
        else:
            self.u_mpc = np.zeros_like(self.start)
        if config.rate_bounds == "cumulative" and rule is not None and rule.wants_predictions:
            raise ConfigError("control.rate_bounds: 'cumulative' poses the per-axis problems in the inputs' "
                              "cumulative changes; it cannot be combined with a rule that broadcasts plans "
                              "(avoidance.method; set control.rate_bounds = \"command\")")
        self.bound = bound
        if bound == "moves" and config.solver == COMPILED:
            raise ConfigError("avoidance.bound: 'moves' poses per-axis rows the compiled kernel's relaxation LP "
                              "does not solve (it fails to converge on them); use avoidance.bound = \"prediction\" "
                              "or a qpsolvers backend (control.solver)")
        #: information state (x, y, psi) of the "information_state" reading of (4.3)
        self.information = self.start[:, [0, 1, 3]].copy()
        self.desired = self.start.copy()
        self.desired[:, 2] = self.altitudes
        self.sensing_range = sensing_range
        self.goals = None if goals is None else np.asarray(goals, dtype=float)
        self.lead = lead
        #: each agent's setpoint (4.4) for the current instant (the reading setpoint_start = "previous")
        self._setpoint_now = self.start.copy()
        self._sends_prediction = rule is not None and rule.wants_predictions
        #: the later moves du_2 .. du_nu of each agent's and axis' last solution (N, 4, n_u - 1)
        self._planned = np.zeros((n, 4, design.n_u - 1))
        #: our rules and the tilt rows pose their problems around the shifted previous plan (the thesis'
        #: cases without tilt rows keep posing them around du = 0, as before)
        self._around_plan = config.tilt_limit is not None or self._sends_prediction
        self._slots: dict[tuple[int, int], ProblemSlot] = {}
        #: the coupled problems' assembly: in compiled code for the compiled kernel (one group; imports
        #: Numba, and loads or compiles its functions here, not in the first control step)
        self._coupled_builder = coupled_groups
        #: the compiled kernel, where a route uses it (None: neither does; Numba is not imported)
        self._solve_compiled = None
        if COMPILED in (config.coupled_route, config.solver):
            if config.solver == COMPILED or (rule is not None and getattr(rule, "couples_axes", True)):
                self._load_compiled()
            else:  # a rule whose rows weigh one axis each: Numba is loaded only if coupled rows come all the same
                self._coupled_builder = self._load_compiled_then_build
        self.problem_hook: ProblemHook | None = None
        self._moving = moving
        self._obstacle_range = obstacle_range
        #: reads the moving spheres: `read(time, positions (N, 3))` -> (centres, velocities) (N, K, 3) per agent
        #: (set by `mjdmc.realism` under `[sensing]`); None: exact
        self.obstacle_sensor = None
        self._moving_now: MovingSpheres | None = None
        #: what carries the messages from `broadcasts` to the inboxes: None, the network delivers every
        #: message at once; a `mjdmc.control.multiagent.channel.Channel` delays, loses and drops them
        self.channel = None
        #: with range sensing and a channel: the channel of the range-sensed avoidance messages, over every
        #: pair of agents (set by `mjdmc.realism`); None, they come at once from what is sent
        self.range_channel = None
        self._solve_time = np.zeros((n, 4))
        self._active = np.zeros((n, 3), dtype=bool)
        # "deadlocks" only once the rule reports some (None in the metrics for rules that detect none)
        self._counters = {name: np.zeros(n, dtype=int) for name in COUNTERS if name != "deadlocks"}

    # -- the TeamController interface ---------------------------------------------------
    def transmit(self, sent: Broadcasts) -> None:
        """Hand this step's messages to the channels (none: they are delivered from `sent` at once)."""
        for channel in (self.channel, self.range_channel):
            if channel is not None:
                channel.transmit(sent)

    def compute(self, time_now: float, states: AgentStates) -> np.ndarray:
        """(N, 4) axis inputs u = u_f + u_mpc; every agent from its own state and inbox."""
        sent = self.broadcasts(time_now, states)
        self.transmit(sent)
        self._moving_now = self._sense_moving(time_now, states.position)
        for counter in self._counters.values():
            counter[:] = 0
        command = np.empty((self.n, 4))
        if self.config.engine == "batched":
            everyone = np.arange(self.n)
            command[:] = self._step(everyone, time_now, states.take(everyone), sent)
        else:
            for i in range(self.n):
                command[i] = self._step(np.array([i]), time_now, states.take(slice(i, i + 1)), sent)[0]
        return command

    def step_agents(self, time_now: float, states: AgentStates, agents, sent: Broadcasts | None = None) -> np.ndarray:
        """(A, 4) axis inputs of the agents `agents` only (team indices, increasing), each from its
        own state and inbox, as `compute` computes them for the whole team.

        `states` holds every agent's state (N rows); `sent` what every agent sends this step
        (default `broadcasts(time_now, states)`: a caller that flies some agents by other means
        puts their messages in it).  The other agents' DMC state does not advance, and their
        rows of `telemetry()` keep their last values."""
        agents = np.asarray(agents, dtype=int).reshape(-1)
        if sent is None:
            sent = self.broadcasts(time_now, states)
        self.transmit(sent)
        self._moving_now = self._sense_moving(time_now, states.position)
        for counter in self._counters.values():
            counter[:] = 0
        if self.config.engine == "batched":
            return self._step(agents, time_now, states.take(agents), sent)
        command = np.empty((len(agents), 4))
        for k, i in enumerate(agents):
            command[k] = self._step(agents[k:k + 1], time_now, states.take(slice(i, i + 1)), sent)[0]
        return command

    def telemetry(self) -> StepTelemetry:
        """The last step's telemetry (arrays valid until the next `compute`)."""
        return StepTelemetry(solve_time=self._solve_time, constraint_active=self._active, desired=self.desired,
                             predictions=self.predictions.values[:, :3, 1:], counters=self._counters)

    # -- one step of the agents `agents` -----------------------------------------------
    def broadcasts(self, time_now: float, states: AgentStates) -> Broadcasts:
        """What every agent sends at the start of this step (before any agent steps)."""
        information = self.information.copy() if self.config.consensus == "information_state" else None
        prediction = self._plans(states.position) if self._sends_prediction else None
        return Broadcasts(position=states.position.copy(), yaw=states.euler[:, 2].copy(), stamp=time_now,
                          information=information, prediction=prediction)

    def _sense_moving(self, time_now: float, position: np.ndarray) -> MovingSpheres | None:
        """What every agent knows of the moving spheres now (None: there are none)."""
        if self._moving is None:
            return None
        centers, velocities, radii = self._moving
        if self.obstacle_sensor is None:
            n = len(position)
            seen = np.broadcast_to(centers + velocities * time_now, (n, *centers.shape))
            speed = np.broadcast_to(velocities, (n, *velocities.shape))
        else:
            seen, speed = self.obstacle_sensor.read(time_now, position)
        clearance = np.sqrt(np.sum((position[:, None] - seen) ** 2, axis=2)) - radii
        return MovingSpheres(seen, speed, radii, clearance <= self._obstacle_range)

    def _plans(self, position: np.ndarray) -> np.ndarray:
        """(N, 3, n_p) every agent's plan: its free response of x, y, z corrected with the measured
        `position` (N, 3) as (4.14) corrects it, plus G's first n_u - 1 columns times its planned later
        moves (elementwise, so an agent's plan is the same computed alone or with the team)."""
        values = self.predictions.values
        plan = values[:, :3, 1:] + (position - values[:, :3, 0])[:, :, None]
        G = self.design.G_decision  # the planned moves are in the decision variable's unit
        for q in range(self._planned.shape[2]):
            plan = plan + G[None, :3, :, q] * self._planned[:, :3, q, None]
        return plan

    def _step(self, agents: np.ndarray, time_now: float, own: AgentStates, sent: Broadcasts) -> np.ndarray:
        tic = time.perf_counter()
        design = self.design
        inbox = self.network.deliver(agents, sent) if self.channel is None else self.channel.deliver(agents)
        desired = self._desired_positions(agents, own, inbox)
        cfg = self.config
        outputs = np.column_stack([own.position, own.euler[:, 2]])  # y per axis (A, 4)
        self.predictions.correct(agents, outputs, ahead=int(cfg.correction == "printed"))  # (4.14)
        free = self.predictions.free(agents)
        u_f = design.feedback.feedback(own)
        start = outputs if cfg.setpoint_start == "measured" else self._setpoint_now[agents]
        error = start[:, :, None] + (desired - start)[:, :, None] * design.approach - free  # (4.4)-(4.5)
        self._setpoint_now[agents] = start + (desired - start) * design.approach[0]  # (4.4) at k = 1
        lower, upper = self.rate_bounds(agents, u_f)  # (5.7)-(5.8), in the decision variable's unit
        rows = None
        if self.rule is not None:
            if self.sensing_range is None:
                sensed = inbox
            elif self.range_channel is None:
                sensed = self.network.deliver_within(agents, sent, self.sensing_range)
            else:
                sensed = self.range_channel.deliver(agents).within(own.position, self.sensing_range)
            plan = None if sent.prediction is None else sent.prediction[agents]
            moving = None if self._moving_now is None else self._moving_now.take(agents)
            rows = self.rule.rows(Knowledge(agents, time_now, own.position, own.velocity, free[:, :3], sensed,
                                            self.obstacle_centers, self.obstacle_radii, plan, moving))
            if rows.deadlocks is not None:
                np.add.at(self._counters.setdefault("deadlocks", np.zeros(self.n, dtype=int)), agents,
                          rows.deadlocks)
        tilt = None
        if self.config.tilt_limit is not None:
            s = axis_states(own)
            tilt = TiltRows(self._tilt.G, self._tilt.free_response((s["x"], s["y"]), self.u_mpc[agents, :2]),
                            self.config.tilt_limit, TILT_STIFFNESS)
        planned = None
        if self._around_plan:
            planned = np.concatenate([self._planned[agents], np.zeros((len(agents), 4, 1))], axis=2)
        reference = free if self.bound == "prediction" else np.broadcast_to(outputs[:, :, None], free.shape)
        groups = move_problems(design.G_problem, design.hessian, error, reference, lower, upper, rows, tilt,
                               planned, self._coupled_builder)
        A = len(agents)
        moves = np.zeros((A, 4))
        own_time = np.zeros((A, 4))
        shared = time.perf_counter() - tic
        for group in groups:
            t0 = time.perf_counter()
            if self.problem_hook is not None and group.batch.rows is not None:
                self.problem_hook(group, agents)
            if (self.config.coupled_route if group.coupled else self.config.solver) == COMPILED:
                solution = self._solve_compiled(group.batch, self.kernel)
            else:
                solution = solve_moves(group.batch, _Slots(self, agents[group.agent], group.slot), self.kernel)
            a, k, planned = group.axis_moves(solution.moves)
            if design.G_problem is not design.G_decision:
                planned = planned @ design.to_moves.T
            moves[a, k] = planned[:, 0]
            self._planned[agents[a], k] = planned[:, 1:]
            team_index = agents[group.agent]
            if group.batch.rows is not None:
                np.add.at(self._counters["constrained"], team_index, 1)
            for name, values in (("softened", solution.count("softened")), ("inexact", solution.count("inexact")),
                                 ("qp_calls", solution.qp_calls), ("newton_iterations", solution.newton_iterations)):
                np.add.at(self._counters[name], team_index, values)
            spent = time.perf_counter() - t0
            if group.batch.rows is None:
                shared += spent
            elif group.coupled:
                own_time[group.agent, :3] += spent / (3 * group.batch.size)
            else:
                own_time[group.agent, group.slot] += spent / group.batch.size
        t0 = time.perf_counter()
        moves *= design.scale  # the input moves du = scale w
        self.u_mpc[agents] += moves  # (4.10)
        self.predictions.apply(agents, moves)  # (4.13)
        self.predictions.shift(agents)
        command = u_f + self.u_mpc[agents]
        self.desired[agents] = desired
        self._active[agents] = False
        if rows is not None and len(rows):
            for axis in range(3):  # (an agent is active on an axis when any of its rows weighs it)
                self._active[agents, axis] = np.bincount(rows.agent[rows.weights[:, axis] != 0], minlength=A) > 0
        shared += time.perf_counter() - t0
        self._solve_time[agents] = shared / (A * 4) + own_time
        return command

    def _load_compiled(self) -> None:
        """Import the compiled kernel (and, for the coupled problems, its assembly) and load or compile it."""
        from mjdmc.control.dmc.coupled_assembly import compiled_coupled_groups, warm_up
        from mjdmc.control.optimization.compiled import solve_moves_compiled

        if self.config.coupled_route == COMPILED:
            self._coupled_builder = compiled_coupled_groups
        self._solve_compiled = solve_moves_compiled
        warm_up()

    def _load_compiled_then_build(self, *args) -> list[ProblemGroup]:
        self._load_compiled()
        return self._coupled_builder(*args)

    def rate_bounds(self, agents: np.ndarray, u_f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(5.7)-(5.8) per agent and axis (A, 4), in the unit of the decision variable w (du = scale w)."""
        limits, mode, scale = self.design.limits, self.config.rate_bounds, self.design.scale
        feedback = 0.0 if mode == "mpc" else u_f  # "cumulative": the "command" bounds on the cumulative sums
        lower = -limits - self.u_mpc[agents] - feedback
        upper = limits - self.u_mpc[agents] - feedback
        if mode == "mixed_units" or np.all(scale == 1.0):
            return lower, upper
        lower, upper = lower / scale, upper / scale
        return np.minimum(lower, upper), np.maximum(lower, upper)

    def _desired_positions(self, agents: np.ndarray, own: AgentStates, inbox: Inbox) -> np.ndarray:
        """(A, 4) desired (x, y, z, psi) by consensus (4.3); roots hold their start."""
        cfg = self.config
        desired = np.empty((len(agents), 4))
        if self.goals is not None:  # a point at most `lead` ahead on the line to the goal
            gap = self.goals[agents] - own.position
            distance = np.sqrt(gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1] + gap[:, 2] * gap[:, 2])
            scale = np.minimum(1.0, self.lead / np.maximum(distance, 1e-12))
            desired[:, :3], desired[:, 3] = own.position + gap * scale[:, None], 0.0
            return desired
        desired[:, 2] = self.altitudes[agents]
        receiver = inbox.receiver
        relative = np.zeros((len(receiver), 3))
        relative[:, :2] = self.offsets[inbox.sender] - self.offsets[agents[receiver]]  # x_r,ij = o_j - o_i (2.12)
        degree = np.bincount(receiver, minlength=len(agents))  # d_i: the messages i holds (its in-degree)
        if cfg.consensus == "information_state":
            xi = consensus_update(cfg.consensus, self.information[agents], inbox.information, receiver, relative,
                                  degree, cfg.sample_time)
            self.information[agents] = xi
            desired[:, [0, 1, 3]] = xi
        else:
            mine = np.column_stack([own.position[:, :2], own.euler[:, 2]])
            theirs = np.column_stack([inbox.position[:, :2], inbox.yaw])
            desired[:, [0, 1, 3]] = consensus_update(cfg.consensus, mine, theirs, receiver, relative, degree,
                                                     cfg.sample_time)
        roots = degree == 0
        if roots.any():
            desired[np.ix_(roots, [0, 1, 3])] = self.start[np.ix_(agents[roots], [0, 1, 3])]
        return desired

    def slot(self, agent: int, slot: int) -> ProblemSlot:
        """The persistent solvers of agent `agent`'s problem slot `slot` (made when first needed)."""
        key = (agent, slot)
        found = self._slots.get(key)
        if found is None:
            solver = self.config.coupled_route if slot == COUPLED else self.config.solver
            found = self._slots[key] = ProblemSlot(solver)
        return found


class _Slots:
    """The problem slots of a kernel call, looked up only for the problems that need a solver."""

    def __init__(self, team: DmcTeam, agents: np.ndarray, slots: np.ndarray):
        self.team, self.agents, self.slots = team, agents, slots

    def __len__(self) -> int:
        return len(self.agents)

    def __getitem__(self, p: int) -> ProblemSlot:
        return self.team.slot(int(self.agents[p]), int(self.slots[p]))


def build_team(starts: np.ndarray, adjacency, formation: FormationConfig, config: DmcConfig, quad: QuadParams,
               avoidance: AvoidanceConfig = AvoidanceConfig(), obstacle_centers: np.ndarray | None = None,
               obstacle_radii: np.ndarray | None = None, obstacle_velocities: np.ndarray | None = None) -> DmcTeam:
    """One DMC agent per start pose (x, y, z, psi), wired by `adjacency` (a_ij = 1: i receives from j).

    With avoidance, each agent applies the rule `avoidance.method` to what it knows: its
    in-neighbours' messages (Cases 1-3; with `avoidance.neighbours = "range"` every agent within
    `avoidance.sensing_range`), the static obstacles, which every agent knows (Case 4), and the
    obstacles that move (`obstacle_velocities` (M, 3) [m/s], nonzero rows; centres at t = 0) within
    `avoidance.sensing_range`."""
    starts = np.asarray(starts, dtype=float)
    n = len(starts)
    adjacency = validate_adjacency(adjacency, n)
    avoidance.validate(n)
    centers = np.zeros((0, 3)) if obstacle_centers is None else np.asarray(obstacle_centers, float).reshape(-1, 3)
    radii = np.zeros(0) if obstacle_radii is None else np.asarray(obstacle_radii, float).reshape(-1)
    moving = None
    if obstacle_velocities is not None:
        velocities = np.asarray(obstacle_velocities, float).reshape(-1, 3)
        moves = np.any(velocities != 0, axis=1)
        if moves.any():
            moving = (centers[moves], velocities[moves], radii[moves])
            centers, radii = centers[~moves], radii[~moves]
    design = DmcDesign.build(config, StateFeedback(design_feedback(quad.mass, quad.gravity)))
    rule = None
    if avoidance.enabled:
        rule = avoidance_rule(avoidance.method).factory(
            avoidance, RuleContext(n, config.prediction_horizon, config.sample_time, centers, radii))
    return DmcTeam(design, Network(adjacency), starts, formation.slot_offsets(n), formation.altitudes(n), rule,
                   centers, radii, sensing_range=avoidance.sensing_range if avoidance.neighbours == "range" else None,
                   goals=formation.goal_positions(n) if formation.absolute else None, lead=formation.lead,
                   moving=moving, obstacle_range=avoidance.sensing_range, bound=avoidance.bound)


def dmc_controller(scenario, scene) -> DmcTeam:
    """The thesis' distributed DMC team for a scenario flown in `scene`."""
    return build_team(scene.starts, np.array(scenario.adjacency), scenario.formation, scenario.control, scene.quad,
                      scenario.avoidance, scene.obstacle_centers, scene.obstacle_radii, scene.obstacle_velocities)
