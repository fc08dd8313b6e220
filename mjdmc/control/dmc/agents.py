"""The DMC of N agents: each agent's control step from its own measurement, desired position and rows.

`DmcAgents` holds what each agent's DMC carries from one step to the next: its free responses
(`mjdmc.control.dmc.prediction`), its input u_mpc, its setpoint (4.4) for the current instant, the
later moves of its last solution and the persistent solvers of its problems.  A step of any subset of
the agents (`agents`, team indices, increasing) is two calls:

1. `predict(agents, own)`: correct each agent's prediction with its measured outputs (4.14) and
   return its free response (4.5), (4.12), on which an avoidance rule poses its rows;
2. `step(agents, own, desired, free, rows, seconds, counters)`: per axis, the setpoint trajectory
   (4.4) and the error (4.5), the rate bounds (5.7)-(5.8) that keep u_f + u^- + du within the limits,
   the rule's rows on the predicted outputs (5.4)-(5.5) and, with `control.tilt_limit`, the tilt rows
   (`mjdmc.control.dmc.problems`); optimise (5.9)/(5.10) (`mjdmc.control.optimization.kernel`, or the
   compiled kernel); apply the first move (4.10), update the prediction (4.13) and shift it; return
   u = u_f + u_mpc per axis, u_f = -K s (4.1).

Every operation is per agent or per problem: an agent's inputs are the same whether it is stepped
alone or with others (the team's engines "per_agent" and "batched").

Start (docs/dmc.md, `control.initial_input`): u_mpc starts at the hold input K[0] y(0) ("hold"), so
an agent at rest at its start pose is at equilibrium and the constant initial free response y(0) is
exact, or at zero ("zero"); the initial free response is y(0) either way.

Computation time per agent and axis (Table 6.2's "formulate the optimisation function, formulate the
constraints, solve"), added to the caller's record by `step`: the work shared by the agents being
stepped (setpoints, constraint generation, unconstrained problems, the update) divided over their 4
axes, plus, for a constrained problem, its share of its kernel call (a coupled x-y-z problem's share
split over its three axes).  The caller times its own part of the step (consensus, prediction, the
rule's rows) into the same record with `timer`.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from mjdmc.control.avoidance.rules import OutputRows, sampled_steps
from mjdmc.control.dmc.design import DmcDesign
from mjdmc.control.dmc.prediction import FreeResponses
from mjdmc.control.dmc.problems import COUPLED, ProblemGroup, TiltRows, coupled_groups, move_problems
from mjdmc.control.feedback.state_feedback import axis_states
from mjdmc.control.optimization.kernel import COMPILED, ProblemSlot, solve_moves
from mjdmc.errors import ConfigError
from mjdmc.plant.state import AgentStates

#: the tilt rows bound the predicted tilt at the horizon steps `sampled_steps(n_p, TILT_STEP_GROWTH)`
#: (27 of 180: every step of the first 0.5 s, then at growing spacing; docs/avoidance.md)
TILT_STEP_GROWTH = 0.2
#: the tilt rows' scale, unless the rule declares its own (`AvoidanceRule.tilt_stiffness`): where a
#: problem's rows conflict, the kernel's least uniform relaxation s relaxes them by s / 1000 [rad] only, so
#: that the tilt bound holds while the rule's rows give (docs/avoidance.md, "Tilt rows")
TILT_STIFFNESS = 1000.0
#: the solver counters `step` adds to, per agent (`mjdmc.control.protocol.COUNTERS`)
SOLVER_COUNTERS = ("constrained", "softened", "inexact", "qp_calls", "newton_iterations")
#: called with each group of constrained problems before it is solved, and the team indices of the
#: agents being stepped (a hook for recording problems, e.g. `mjdmc bench`)
ProblemHook = Callable[[ProblemGroup, np.ndarray], None]


class timer:
    """`with timer(record, index, parts):` adds the wall-clock time the block takes [s], divided by
    `parts`, to `record[index]` (also when the block raises)."""

    __slots__ = ("record", "index", "parts", "start")

    def __init__(self, record: np.ndarray, index=(), parts: float = 1.0):
        self.record, self.index, self.parts = record, index, parts

    def __enter__(self) -> None:
        self.start = time.perf_counter()

    def __exit__(self, *exc) -> None:
        self.record[self.index] += (time.perf_counter() - self.start) / self.parts


def measured_outputs(own: AgentStates) -> np.ndarray:
    """(A, 4) the measured outputs y_m per axis: x, y, z [m], psi [rad]."""
    return np.column_stack([own.position, own.euler[:, 2]])


class DmcAgents:
    """The DMC of N agents sharing one `DmcDesign`, stepped in any subsets (module docstring)."""

    def __init__(self, design: DmcDesign, starts: np.ndarray, *, sends_plans: bool = False,
                 coupled_rows: bool = False, bound: str = "prediction", problem_hook: ProblemHook | None = None,
                 tilt_stiffness: float = TILT_STIFFNESS):
        """`starts` (N, 4): start poses (x, y, z, psi); `sends_plans`: the agents broadcast their plans
        (`plans`; a rule that wants predictions); `coupled_rows`: the rows may couple x, y and z (then
        the compiled kernel, where a route uses it, is loaded here, not in the first step); `bound`:
        what the rows bound (`AvoidanceConfig.bound`): "prediction", y_hat = free + G du, or "moves",
        the moves' own effect from the measured output, y_m + G du; `problem_hook`: called with each group
        of constrained problems before it is solved (`ProblemHook`); `tilt_stiffness`: the tilt rows'
        scale (`TILT_STIFFNESS`, or the rule's own)."""
        self.design = design
        self.config = config = design.config
        self.kernel = config.kernel
        starts = np.asarray(starts, dtype=float)
        n = len(starts)
        #: the tilt model at the steps the tilt rows bound (`TILT_STEP_GROWTH`)
        self._tilt = design.tilt.at(sampled_steps(design.n_p, TILT_STEP_GROWTH))
        self.predictions = FreeResponses(design.step, starts)
        if config.initial_input == "hold":
            self.u_mpc = design.feedback.output_gain * starts
        else:
            self.u_mpc = np.zeros_like(starts)
        if config.rate_bounds == "cumulative" and sends_plans:
            raise ConfigError("control.rate_bounds: 'cumulative' poses the per-axis problems in the inputs' "
                              "cumulative changes; it cannot be combined with a rule that broadcasts plans "
                              "(avoidance.method; set control.rate_bounds = \"command\")")
        self.bound = bound
        self.tilt_stiffness = float(tilt_stiffness)
        #: each agent's setpoint (4.4) for the current instant (the reading setpoint_start = "previous")
        self._setpoint_now = starts.copy()
        #: the later moves du_2 .. du_nu of each agent's and axis' last solution (N, 4, n_u - 1)
        self._planned = np.zeros((n, 4, design.n_u - 1))
        #: the problems are posed around the shifted previous plan with tilt rows or broadcast plans, and
        #: around du = 0 otherwise (the thesis' cases)
        self._around_plan = config.tilt_limit is not None or sends_plans
        self._slots: dict[tuple[int, int], ProblemSlot] = {}
        #: the coupled problems' assembly: in compiled code for the compiled kernel (one group; imports
        #: Numba, and loads or compiles its functions here, not in the first control step)
        self._coupled_builder = coupled_groups
        #: the compiled kernel, where a route uses it (None: neither does; Numba is not imported)
        self._solve_compiled = None
        if COMPILED in (config.coupled_route, config.axis_route):
            if config.axis_route == COMPILED or coupled_rows:
                self._load_compiled()
            else:  # rows that weigh one axis each: Numba is loaded only if coupled rows come all the same
                self._coupled_builder = self._load_compiled_then_build
        self.problem_hook = problem_hook

    def predict(self, agents: np.ndarray, own: AgentStates) -> np.ndarray:
        """(A, 4, n_p) the free responses of the agents `agents` after correcting their predictions with
        their measured outputs (4.14); `own`: their states (A rows).  Call once per step, before `step`."""
        ahead = int(self.config.correction == "printed")
        self.predictions.correct(agents, measured_outputs(own), ahead=ahead)  # (4.14)
        return self.predictions.free(agents)

    def step(self, agents: np.ndarray, own: AgentStates, desired: np.ndarray, free: np.ndarray,
             rows: OutputRows | None, seconds: np.ndarray, counters: dict[str, np.ndarray]) -> np.ndarray:
        """(A, 4) axis inputs u = u_f + u_mpc of the agents `agents` (team indices), each from its own
        state `own` (A rows), desired position `desired` (A, 4), free response `free` (A, 4, n_p) from
        `predict`, and the rule's `rows` (or None), which index the agents 0..A-1.  Advances their DMC
        state; adds their computation time [s] per axis to `seconds` (N, 4) and their solver counts to
        `counters[name]` (N,) for the names `SOLVER_COUNTERS`."""
        A = len(agents)
        shared = np.zeros(1)
        with timer(shared, 0):
            design, cfg = self.design, self.config
            outputs = measured_outputs(own)  # y per axis (A, 4)
            u_f = design.feedback.feedback(own)
            start = outputs if cfg.setpoint_start == "measured" else self._setpoint_now[agents]
            error = start[:, :, None] + (desired - start)[:, :, None] * design.approach - free  # (4.4)-(4.5)
            self._setpoint_now[agents] = start + (desired - start) * design.approach[0]  # (4.4) at k = 1
            lower, upper = self.rate_bounds(agents, u_f)  # (5.7)-(5.8), in the decision variable's unit
            tilt = None
            if cfg.tilt_limit is not None:
                s = axis_states(own)
                tilt = TiltRows(self._tilt.G, self._tilt.free_response((s["x"], s["y"]), self.u_mpc[agents, :2]),
                                cfg.tilt_limit, self.tilt_stiffness)
            planned = None
            if self._around_plan:
                planned = np.concatenate([self._planned[agents], np.zeros((A, 4, 1))], axis=2)
            reference = free if self.bound == "prediction" else np.broadcast_to(outputs[:, :, None], free.shape)
            groups = move_problems(design.G_problem, design.hessian, error, reference, lower, upper, rows, tilt,
                                   planned, self._coupled_builder)
        moves = np.zeros((A, 4))
        for group in groups:
            constrained = group.batch.rows is not None
            if not constrained:
                record, index, parts = shared, 0, 1.0
            elif group.coupled:
                record, index, parts = seconds, (agents[group.agent], slice(0, 3)), 3 * group.batch.size
            else:
                record, index, parts = seconds, (agents[group.agent], group.slot), group.batch.size
            with timer(record, index, parts):
                self._solve(agents, group, moves, counters)
        with timer(shared, 0):
            moves *= design.scale  # the input moves du = scale w
            self.u_mpc[agents] += moves  # (4.10)
            self.predictions.apply(agents, moves)  # (4.13)
            self.predictions.shift(agents)
            command = u_f + self.u_mpc[agents]
        seconds[agents] += shared[0] / (A * 4)
        return command

    def _solve(self, agents: np.ndarray, group: ProblemGroup, moves: np.ndarray,
               counters: dict[str, np.ndarray]) -> None:
        """Solve one group of problems; its first moves into `moves` (A, 4), its later ones kept."""
        design = self.design
        if self.problem_hook is not None and group.batch.rows is not None:
            self.problem_hook(group, agents)
        if (self.config.coupled_route if group.coupled else self.config.axis_route) == COMPILED:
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
            np.add.at(counters["constrained"], team_index, 1)
        for name, values in (("softened", solution.count("softened")), ("inexact", solution.failed.astype(int)),
                             ("qp_calls", solution.qp_calls), ("newton_iterations", solution.newton_iterations)):
            np.add.at(counters[name], team_index, values)

    def plans(self, position: np.ndarray) -> np.ndarray:
        """(N, 3, n_p) every agent's plan: its free response of x, y, z corrected with the measured
        `position` (N, 3) as (4.14) corrects it, plus G's first n_u - 1 columns times its planned later
        moves (elementwise, so an agent's plan is the same computed alone or with the team)."""
        values = self.predictions.values
        plan = values[:, :3, 1:] + (position - values[:, :3, 0])[:, :, None]
        G = self.design.G_decision  # the planned moves are in the decision variable's unit
        for q in range(self._planned.shape[2]):
            plan = plan + G[None, :3, :, q] * self._planned[:, :3, q, None]
        return plan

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

    def slot(self, agent: int, slot: int) -> ProblemSlot:
        """The persistent solvers of agent `agent`'s problem slot `slot` (made when first needed)."""
        key = (agent, slot)
        found = self._slots.get(key)
        if found is None:
            solver = self.config.coupled_route if slot == COUPLED else self.config.axis_route
            found = self._slots[key] = ProblemSlot(solver)
        return found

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


class _Slots:
    """The problem slots of a kernel call, looked up only for the problems that need a solver."""

    def __init__(self, dmc: DmcAgents, agents: np.ndarray, slots: np.ndarray):
        self.dmc, self.agents, self.slots = dmc, agents, slots

    def __len__(self) -> int:
        return len(self.agents)

    def __getitem__(self, p: int) -> ProblemSlot:
        return self.dmc.slot(int(self.agents[p]), int(self.slots[p]))
