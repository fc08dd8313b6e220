"""Configuration of the DMC controllers (Table 6.1 defaults)."""

from __future__ import annotations

from dataclasses import dataclass

from mjdmc.control.feedback.limits import ControlLimits
from mjdmc.control.optimization.kernel import COMPILED, INPUT_CONSTRAINT_MODES, KernelSettings, check_route
from mjdmc.errors import ConfigError
from mjdmc.plant.linear_model import AXES
from mjdmc.settings import INTEGER, LAMBDA, NUMBER, STRING, check_fields, setting, table


ENGINES = ("batched", "per_agent")
#: the readings of (4.3), `control.consensus` (`mjdmc.control.multiagent.consensus` flies them)
CONSENSUS_READINGS = ("euler_step", "normalised", "information_state")


# Bounds that keep a run within about 1.5 GB of memory (measured: docs/cli.md), and quadcopter control.
MAX_SAMPLE_TIME = 1.0  # [s] control period delta (the thesis: 0.05 s)
MAX_PREDICTION_HORIZON = 2000  # n_p [steps]: 100 s of prediction at delta = 0.05 s
MAX_CONTROL_HORIZON = 50  # n_u [moves]
MEMORY = "the limit keeps the dynamic matrices in memory"
#: readings of passages the thesis leaves open (docs/readings.md measures every combination)
READINGS = {
    # R of (4.6)/(4.9): "diagonal": the diagonal of G'G multiplied by lambda (the text after (4.9)),
    # R = (lambda - 1) diag(G'G); "identity": R = lambda I ((4.6), R = diag(lambda, ...));
    # "diagonal_added": R = lambda diag(G'G)
    "move_suppression_form": ("diagonal", "identity", "diagonal_added"),
    # the DMC's step response and decision variable: "input": G from the reference input v, moves in
    # the input's unit; "normalised": Fig. 6.1's normalised step response (steady-state gain 1), moves
    # of a position reference r in the output's unit, applied as v = K[0] r
    "step_response": ("input", "normalised"),
    # (5.7)-(5.8): "command": u_f + u^- + du(q) within the limits for each move q (the sent command);
    # "mpc": u^- + du(q) within the limits (u_f left out); "mixed_units": the "command" bounds, in the
    # input's unit, applied to the moves as they are (with "normalised": moves in metres bounded by
    # N m); "cumulative": u_f + u^- + du(1) + .. + du(q) within the limits for each q (the input the
    # q-th move leaves), the barrier (5.6) on those sums
    "rate_bounds": ("command", "mpc", "mixed_units", "cumulative"),
    # where the setpoint trajectory (4.4) starts: "previous" (the default; docs/readings.md): where the
    # previous step's trajectory had it for this instant, a first-order filter of the desired position over
    # time; "measured": at the measured output
    "setpoint_start": ("previous", "measured"),
    # (4.14): "current": Phi = y_m(t) - y_hat(t), the prediction made for this instant; "printed":
    # Phi = y_m(t) - y_hat(t + 1), as (4.14) prints it
    "correction": ("current", "printed"),
    # u^- of (4.10) at t = 0, which (4.10) does not give: "hold": the input that holds each agent at rest
    # at its start pose (u_mpc = K[0] y(0), so the constant initial prediction y(0) is exact); "zero":
    # u_mpc = 0, the feedback alone at the first step (the initial prediction is still y(0))
    "initial_input": ("hold", "zero"),
}


@dataclass(frozen=True)
class DmcConfig:
    """DMC parameters, shared by every agent.

    Attributes:
        sample_time: delta [s].
        prediction_horizon: n_p [steps].
        control_horizon: n_u [moves].
        move_suppression: lambda per axis (x, y, z, psi) (>= 1).
        setpoint_filter: alpha of (4.4), in [0, 1).
        barrier_weight: mu of (5.6).
        limits: whole-command bounds (Table 6.1).
        solver: how the per-axis problems (x, y, z, psi) are solved: a qpsolvers backend name for the
            NumPy kernel's QPs (proxqp: our persistent ProxSuite QP), or "compiled" (the kernel compiled
            with Numba, its own QP and LP solvers: `mjdmc.control.optimization.compiled`, ours).  By
            default (None) "compiled" in the barrier mode with mu > 0, the only mode it solves, and
            proxqp otherwise: both reach the same optima to the kernel's tolerance, the compiled one in
            a quarter of the time (docs/routes.md, BENCHMARKS.md).
        coupled_solver: the same for the coupled x-y-z problems (a rule that couples the axes: the
            separating rule, ours).  By default "compiled" (ours) in the barrier mode with mu > 0, the
            only mode it solves, and DAQP otherwise: on these problems (6 variables, a
            few hundred nearly parallel rows) it returns the NumPy kernel's optimum to the solver
            tolerance.  Of the qpsolvers backends DAQP, not ProxSuite: ProxSuite's answer depends in
            its last bits on where its buffers lie in memory, so the same run flown in two processes
            may part (docs/avoidance.md, "Determinism"; the speeds: BENCHMARKS.md).
        input_constraint: "barrier" (5.6) or "hard" (plain-QP bounds).
        consensus: reading of (4.3), see `mjdmc.control.multiagent.consensus`.
        engine: "batched" (all agents stepped together, one kernel call per
            problem shape) or "per_agent" (each agent stepped alone on its own
            inbox); two ways of batching the same computation
            (`mjdmc.control.multiagent.team`), with identical results.
        tilt_limit: [rad] None (the thesis: no bound on the tilt), or a bound on the predicted
            world-aligned tilt: rows |theta_hat(k)|, |phi_hat(k)| <= tilt_limit over the horizon in
            every agent's x and y problems, predicted by the DMC's own closed-loop model
            (`mjdmc.control.dmc.design.TiltModel`), so that the linear model stays valid in flight.
        move_suppression_form, step_response, rate_bounds, setpoint_start,
            correction, initial_input: readings of the thesis' open passages (`READINGS`,
            docs/readings.md); the defaults are the combination that reproduces
            the most of what the thesis reports on its own models.
    """

    sample_time: float = setting(0.05, NUMBER, "delta, the control period", unit="s",
                                 range=f"(0, {MAX_SAMPLE_TIME:g}]")
    prediction_horizon: int = setting(180, INTEGER, "n_p, the prediction horizon in control periods",
                                      range=f"[1, {MAX_PREDICTION_HORIZON}]", why=MEMORY)
    control_horizon: int = setting(2, INTEGER, "n_u, the moves per axis", range=f"[1, {MAX_CONTROL_HORIZON}]",
                                   why=MEMORY, rule="at most control.prediction_horizon")
    move_suppression: dict[str, float] = setting(
        kind=LAMBDA, doc="lambda of (4.6)/(4.9), one for every axis or a table {x, y, z, psi}", range="[1, inf)",
        why="the thesis uses 1.001", shown="`1.001`", default_factory=lambda: {a: 1.001 for a in AXES})
    setpoint_filter: float = setting(0.6, NUMBER, "alpha of the setpoint trajectory (4.4)", range="[0, 1)")
    barrier_weight: float = setting(1.0, NUMBER, "mu of the log barrier on the input rates (5.6)", range="[0, inf)")
    limits: ControlLimits = table(None, ControlLimits, ControlLimits())
    solver: str | None = setting(None, STRING, "how the per-axis problems are solved: a qpsolvers backend, or "
                                 "\"compiled\" (ours)", shown="`\"compiled\"` (barrier, mu > 0), else `\"proxqp\"`",
                                 rule="installed")
    coupled_solver: str | None = setting(None, STRING, "the same for the coupled x-y-z problems of the separating "
                                         "rule", shown="`\"compiled\"` (barrier, mu > 0), else `\"daqp\"`",
                                         rule="installed")
    input_constraint: str = setting("barrier", STRING, "the input rate bounds: the barrier (5.6) or hard bounds",
                                    choices=INPUT_CONSTRAINT_MODES)
    consensus: str = setting("euler_step", STRING, "the reading of the consensus (4.3)", choices=CONSENSUS_READINGS)
    engine: str = setting("batched", STRING, "all agents stepped together, or each alone (identical results)",
                          choices=ENGINES)
    tilt_limit: float | None = setting(None, NUMBER, "rows |theta_hat|, |phi_hat| <= tilt_limit on the predicted "
                                       "world-aligned tilt (ours)", unit="rad", range="(0, pi/2)",
                                       rule="not with rate_bounds = \"cumulative\"")
    move_suppression_form: str = setting("diagonal", STRING, "a reading: R of (4.6)/(4.9) (docs/readings.md)",
                                         choices=READINGS["move_suppression_form"])
    step_response: str = setting("input", STRING, "a reading: the DMC's step response and decision variable",
                                 choices=READINGS["step_response"])
    rate_bounds: str = setting("command", STRING, "a reading of the rate bounds (5.7)-(5.8)",
                               choices=READINGS["rate_bounds"])
    setpoint_start: str = setting("previous", STRING, "a reading: where the setpoint trajectory (4.4) starts",
                                  choices=READINGS["setpoint_start"])
    correction: str = setting("current", STRING, "a reading of the prediction correction (4.14)",
                              choices=READINGS["correction"])
    initial_input: str = setting("hold", STRING, "a reading: u^- of (4.10) at t = 0", choices=READINGS["initial_input"])

    def __post_init__(self) -> None:
        lam = self.move_suppression
        if not isinstance(lam, (int, float)) and set(lam) != set(AXES):
            raise ConfigError(f"control.move_suppression: expected a number or a table with keys {list(AXES)}, "
                              f"got keys {sorted(lam)}")
        check_fields(self, "control")
        if isinstance(lam, (int, float)):
            object.__setattr__(self, "move_suppression", {a: float(lam) for a in AXES})
        if self.control_horizon > self.prediction_horizon:
            raise ConfigError(f"control.control_horizon: expected an integer in [1, prediction_horizon], "
                              f"got {self.control_horizon}")
        kernel = KernelSettings(mode=self.input_constraint, barrier_weight=self.barrier_weight)
        check_route(self.axis_route, "control.solver", kernel)
        check_route(self.coupled_route, "control.coupled_solver", kernel)
        if self.rate_bounds == "cumulative" and self.tilt_limit is not None:
            raise ConfigError("control.rate_bounds: 'cumulative' poses the per-axis problems in the inputs' "
                              "cumulative changes; it cannot be combined with control.tilt_limit (set "
                              "control.rate_bounds = \"command\")")

    @property
    def axis_route(self) -> str:
        """How the per-axis problems are solved: `solver`, or when None (the default) the compiled kernel
        in the barrier mode with mu > 0 (the only mode it solves) and proxqp otherwise."""
        if self.solver is not None:
            return self.solver
        return COMPILED if self.input_constraint == "barrier" and self.barrier_weight > 0 else "proxqp"

    @property
    def coupled_route(self) -> str:
        """How the coupled problems are solved: `coupled_solver`, or when None (the default) the
        compiled kernel in the barrier mode with mu > 0 (the only mode it solves) and DAQP otherwise."""
        if self.coupled_solver is not None:
            return self.coupled_solver
        return COMPILED if self.input_constraint == "barrier" and self.barrier_weight > 0 else "daqp"

    @property
    def kernel(self) -> KernelSettings:
        """How the move problems are solved (`mjdmc.control.optimization.kernel`)."""
        return KernelSettings(mode=self.input_constraint, barrier_weight=self.barrier_weight)
