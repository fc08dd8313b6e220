"""Configuration of the DMC controllers (Table 6.1 defaults)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mjdmc.control.consensus import CONSENSUS_READINGS
from mjdmc.control.limits import ControlLimits
from mjdmc.control.linear_model import AXES
from mjdmc.control.optimizer import INPUT_CONSTRAINT_MODES, check_solver
from mjdmc.errors import ConfigError


ENGINES = ("batched", "per_agent")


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
        solver: qpsolvers backend name.
        input_constraint: "barrier" (5.6) or "hard" (plain-QP bounds).
        consensus: reading of (4.3), see `mjdmc.control.consensus`.
        engine: "batched" (all agents stepped together in arrays,
            `mjdmc.control.batched`) or "per_agent" (one `DmcAgent.step`
            per agent, the reference); the results agree to rounding.
    """

    sample_time: float = 0.05
    prediction_horizon: int = 180
    control_horizon: int = 2
    move_suppression: dict[str, float] = field(default_factory=lambda: {a: 1.001 for a in AXES})
    setpoint_filter: float = 0.6
    barrier_weight: float = 1.0
    limits: ControlLimits = ControlLimits()
    solver: str = "proxqp"
    input_constraint: str = "barrier"
    consensus: str = "euler_step"
    engine: str = "batched"

    def __post_init__(self) -> None:
        lam = self.move_suppression
        if isinstance(lam, (int, float)):
            object.__setattr__(self, "move_suppression", {a: float(lam) for a in AXES})
        elif set(lam) != set(AXES):
            raise ConfigError(f"control.move_suppression: expected a number or a table with keys {list(AXES)}, "
                              f"got keys {sorted(lam)}")
        if not (np.isfinite(self.sample_time) and self.sample_time > 0):
            raise ConfigError(f"control.sample_time: expected a positive number, got {self.sample_time}")
        if int(self.prediction_horizon) != self.prediction_horizon or self.prediction_horizon < 1:
            raise ConfigError(f"control.prediction_horizon: expected a positive integer, got {self.prediction_horizon}")
        if (int(self.control_horizon) != self.control_horizon
                or not 1 <= self.control_horizon <= self.prediction_horizon):
            raise ConfigError(f"control.control_horizon: expected an integer in [1, prediction_horizon], "
                              f"got {self.control_horizon}")
        if not 0 <= self.setpoint_filter < 1:
            raise ConfigError(f"control.setpoint_filter: expected a number in [0, 1), got {self.setpoint_filter}")
        if self.input_constraint not in INPUT_CONSTRAINT_MODES:
            raise ConfigError(f"control.input_constraint: expected one of {INPUT_CONSTRAINT_MODES}, "
                              f"got {self.input_constraint!r}")
        check_solver(self.solver)
        if self.engine not in ENGINES:
            raise ConfigError(f"control.engine: expected one of {ENGINES}, got {self.engine!r}")
        if self.consensus not in CONSENSUS_READINGS:
            raise ConfigError(f"control.consensus: expected one of {CONSENSUS_READINGS}, got {self.consensus!r}")
