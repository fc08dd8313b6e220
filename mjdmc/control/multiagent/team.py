"""A team of distributed DMC agents (Algorithm 1, with the avoidance rule of Algorithms 1-4).

The team does what involves more than one agent: the messages (`broadcasts`, the network or the
channels), consensus, what each agent knows of the others and of the moving spheres, and how the
agents are batched.  Each agent's DMC step is `mjdmc.control.dmc.agents.DmcAgents`.  Per control
step, each agent i, from its own state and its inbox only (`mjdmc.control.multiagent.network`):

1. desired position by consensus (4.3) over the received messages, in the
   reading of `DmcConfig.consensus` (`consensus`); z_d is preassigned; an
   agent with no in-neighbour (a root) holds its start (x, y, psi); with
   absolute goals (`formation.shape = "goals"`, ours) no consensus: a point
   at most `formation.lead` ahead on the line to the goal, psi_d = 0;
2. its DMC corrects its prediction (4.14) (`DmcAgents.predict`); the
   avoidance rule poses its rows on what the agent knows and its free
   response; its DMC optimises and applies the first moves (`DmcAgents.step`).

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
(t + delta .. t + n_p delta) (`DmcAgents.plans`).

Two engines, the same computation (`DmcConfig.engine`): "per_agent" steps
each agent alone (a batch of one agent: its own inbox, its own problems);
"batched" steps all agents at once (every message delivered at once, the
problems of one shape in one kernel call).  Every operation is per agent
or per problem, so both give identical trajectories (test).

Computation time per agent and axis: the team's part of a step (delivery,
consensus, prediction, the rule's rows) divided over the stepped agents'
axes, plus the DMC's (`mjdmc.control.dmc.agents`).
"""

from __future__ import annotations

import numpy as np

from mjdmc.control.avoidance import AvoidanceConfig, AvoidanceRule, Knowledge, RuleContext, avoidance_rule
from mjdmc.control.avoidance.rules import MovingSpheres, OutputRows
from mjdmc.control.dmc.agents import SOLVER_COUNTERS, TILT_STIFFNESS, DmcAgents, ProblemHook, timer
from mjdmc.control.dmc.config import DmcConfig
from mjdmc.control.dmc.design import DmcDesign
from mjdmc.control.feedback.state_feedback import StateFeedback, design_feedback
from mjdmc.control.messages import Broadcasts, Inbox
from mjdmc.control.multiagent.consensus import consensus_update, validate_adjacency
from mjdmc.control.multiagent.formation import FormationConfig
from mjdmc.control.multiagent.network import Network
from mjdmc.control.protocol import ControllerSpec, StepTelemetry, TeamLinks
from mjdmc.plant.quad import QuadParams
from mjdmc.plant.state import AgentStates


class DmcTeam:
    """N distributed DMC agents behind the loop's `TeamController` interface."""

    def __init__(self, design: DmcDesign, network: Network, starts: np.ndarray, offsets: np.ndarray,
                 altitudes: np.ndarray, rule: AvoidanceRule | None = None,
                 obstacle_centers: np.ndarray | None = None, obstacle_radii: np.ndarray | None = None,
                 sensing_range: float | None = None, goals: np.ndarray | None = None, lead: float = 3.0,
                 moving: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None, obstacle_range: float = np.inf,
                 bound: str = "prediction", links: TeamLinks = TeamLinks(), problem_hook: ProblemHook | None = None):
        """`sensing_range` [m]: the rule knows every agent within it (None: its in-neighbours);
        `goals` (N, 3) [m]: absolute goals instead of consensus (None: consensus over the graph), each
        approached with a desired position at most `lead` [m] ahead (`FormationConfig`); `moving`:
        (centres at t = 0 (K, 3) [m], velocities (K, 3) [m/s], radii (K,) [m]) of the spheres that move,
        known within `obstacle_range` [m] of their surface; `bound`: what the rule's rows bound
        (`AvoidanceConfig.bound`): "prediction", y_hat = free + G du, or "moves", the moves' own effect
        from the measured output, y_m + G du; `links`: the message channels and the moving spheres' sensor
        (`TeamLinks`; default: every message at once, exact spheres); `problem_hook`: called with each group
        of constrained problems before it is solved (`ProblemHook`)."""
        self.design = design
        self.config = design.config
        self.network = network
        self.rule = rule
        self.n = n = len(starts)
        self.start = np.asarray(starts, dtype=float)
        self.offsets = np.asarray(offsets, dtype=float)
        self.altitudes = np.asarray(altitudes, dtype=float)
        self.obstacle_centers = np.zeros((0, 3)) if obstacle_centers is None else np.asarray(obstacle_centers, float)
        self.obstacle_radii = np.zeros(0) if obstacle_radii is None else np.asarray(obstacle_radii, float)
        self._sends_prediction = rule is not None and rule.wants_predictions
        #: each agent's DMC: predictions, inputs, setpoints, planned moves, solvers
        self.dmc = DmcAgents(design, self.start, sends_plans=self._sends_prediction,
                             coupled_rows=rule is not None and getattr(rule, "couples_axes", True), bound=bound,
                             tilt_stiffness=getattr(rule, "tilt_stiffness", TILT_STIFFNESS),
                             problem_hook=problem_hook)
        #: information state (x, y, psi) of the "information_state" reading of (4.3)
        self.information = self.start[:, [0, 1, 3]].copy()
        self.desired = self.start.copy()
        self.desired[:, 2] = self.altitudes
        self.sensing_range = sensing_range
        self.goals = None if goals is None else np.asarray(goals, dtype=float)
        self.lead = lead
        self._moving = moving
        self._obstacle_range = obstacle_range
        #: reads the moving spheres (`TeamLinks.obstacle_sensor`); None: exact
        self.obstacle_sensor = links.obstacle_sensor
        self._moving_now: MovingSpheres | None = None
        #: what carries the messages from `broadcasts` to the inboxes (`TeamLinks.channel`): None, the
        #: network delivers every message at once; a channel delays, loses and drops them
        self.channel = links.channel
        #: with range sensing: the channel of the range-sensed avoidance messages over every pair of agents
        #: (`TeamLinks.range_channel`); None, they come at once from what is sent
        self.range_channel = links.range_channel
        self._solve_time = np.zeros((n, 4))
        self._active = np.zeros((n, 3), dtype=bool)
        #: the counters of `mjdmc.control.protocol.COUNTERS` per agent: the solver's, and "deadlocks" once the
        #: rule reports some (None in the metrics for rules that detect none)
        self._counters = {name: np.zeros(n, dtype=int) for name in SOLVER_COUNTERS}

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
                             predictions=self.dmc.predictions.values[:, :3, 1:], counters=self._counters)

    # -- one step of the agents `agents` -----------------------------------------------
    def broadcasts(self, time_now: float, states: AgentStates) -> Broadcasts:
        """What every agent sends at the start of this step (before any agent steps)."""
        information = self.information.copy() if self.config.consensus == "information_state" else None
        prediction = self.dmc.plans(states.position) if self._sends_prediction else None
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

    def _step(self, agents: np.ndarray, time_now: float, own: AgentStates, sent: Broadcasts) -> np.ndarray:
        """(A, 4) axis inputs of the agents `agents` (team indices), their states `own` (A rows)."""
        self._solve_time[agents] = 0.0
        with timer(self._solve_time, agents, parts=4 * len(agents)):
            inbox = self.network.deliver(agents, sent) if self.channel is None else self.channel.deliver(agents)
            desired = self._desired_positions(agents, own, inbox)
            free = self.dmc.predict(agents, own)
            rows = self._rows(agents, time_now, own, free, inbox, sent)
        command = self.dmc.step(agents, own, desired, free, rows, self._solve_time, self._counters)
        with timer(self._solve_time, agents, parts=4 * len(agents)):
            self.desired[agents] = desired
            self._active[agents] = False
            if rows is not None and len(rows):
                for axis in range(3):  # (an agent is active on an axis when any of its rows weighs it)
                    self._active[agents, axis] = np.bincount(rows.agent[rows.weights[:, axis] != 0],
                                                             minlength=len(agents)) > 0
        return command

    def _rows(self, agents: np.ndarray, time_now: float, own: AgentStates, free: np.ndarray, inbox: Inbox,
              sent: Broadcasts) -> OutputRows | None:
        """The avoidance rule's rows for the agents `agents` on their free responses `free` (A, 4, n_p),
        from what each knows: the messages it senses, the obstacles, its plan (None: no rule)."""
        if self.rule is None:
            return None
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
            np.add.at(self._counters.setdefault("deadlocks", np.zeros(self.n, dtype=int)), agents, rows.deadlocks)
        return rows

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


def build_team(starts: np.ndarray, adjacency, formation: FormationConfig, config: DmcConfig, quad: QuadParams,
               avoidance: AvoidanceConfig = AvoidanceConfig(), obstacle_centers: np.ndarray | None = None,
               obstacle_radii: np.ndarray | None = None, obstacle_velocities: np.ndarray | None = None,
               links: TeamLinks = TeamLinks(), problem_hook: ProblemHook | None = None) -> DmcTeam:
    """One DMC agent per start pose (x, y, z, psi), wired by `adjacency` (a_ij = 1: i receives from j).

    With avoidance, each agent applies the rule `avoidance.method` to what it knows: its
    in-neighbours' messages (Cases 1-3; with `avoidance.neighbours = "range"` every agent within
    `avoidance.sensing_range`), the static obstacles, which every agent knows (Case 4), and the
    obstacles that move (`obstacle_velocities` (M, 3) [m/s], nonzero rows; centres at t = 0) within
    `avoidance.sensing_range`; `links` and `problem_hook` as `DmcTeam` takes them."""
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
                   moving=moving, obstacle_range=avoidance.sensing_range, bound=avoidance.bound, links=links,
                   problem_hook=problem_hook)


def dmc_controller(scenario, scene, links: TeamLinks = TeamLinks(), problem_hook: ProblemHook | None = None) -> DmcTeam:
    """The thesis' distributed DMC team for a scenario flown in `scene`, its messages carried by `links`."""
    return build_team(scene.starts, np.array(scenario.adjacency), scenario.formation, scenario.control, scene.quad,
                      scenario.avoidance, scene.obstacle_centers, scene.obstacle_radii, scene.obstacle_velocities,
                      links=links, problem_hook=problem_hook)


#: the built-in controller "dmc" (`mjdmc.control.protocol.BUILT_IN_CONTROLLERS`): no parameters of its own
DMC_CONTROLLER = ControllerSpec("dmc", dmc_controller)
