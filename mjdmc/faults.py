"""Failing agents: the scenario's `[[faults]]`, one fault of one agent from a time on.

    [[faults]]
    agent = 1            # 1-based
    time = 5.0           # [s] from this instant to the end of the run
    kind = "motor_out"   # | "silent" | "frozen" | "hover"

Kinds, and who applies them:
- "motor_out": rotor 1 of the agent gives zero thrust from the first physics step at or after
  `time` (`mjdmc.sim.motor_out`); the agent falls.  MuJoCo only: the thesis' models have no rotors.
- "silent": the agent stops sending (its radio is dead) and keeps flying on what it receives
  (`mjdmc.control.multiagent.channel`).
- "frozen": the agent keeps sending its last message before `time`, stamp included (a hung
  communication process), and keeps flying.
- "hover": the agent stops following consensus and avoidance and holds the position it had at
  `time` by state feedback (a failsafe position hold, `mjdmc.control.fallback`); it keeps
  sending its position, so it is an obstacle the others know of and must avoid.
Message faults take effect at the first control step at or after `time`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.errors import ConfigError
from mjdmc.settings import INTEGER, NUMBER, STRING, check_fields, setting

FAULT_KINDS = ("motor_out", "silent", "frozen", "hover")
#: the kinds that act on what an agent sends (applied by the message channel)
MESSAGE_FAULTS = ("silent", "frozen")
#: [s] a fault at `time` acts from the first instant t with t >= time - TIME_TOLERANCE (the simulated
#: time is a sum of physics steps, so 4.0 s may read 3.9999999999998 s)
TIME_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Fault:
    """One fault: agent (1-based), from `time` [s] on, of `kind` (one of FAULT_KINDS)."""

    agent: int = setting(kind=INTEGER, doc="the failing agent, 1-based", required=True, rule="an agent number 1..N")
    time: float = setting(kind=NUMBER, doc="the fault acts from this instant to the end of the run", unit="s",
                          range="[0, inf)", required=True)
    kind: str = setting(kind=STRING, doc="a dead rotor (MuJoCo only), a silent or frozen radio, a failsafe hover",
                        choices=FAULT_KINDS, required=True, rule="each kind once per agent")

    @property
    def index(self) -> int:
        """The agent's 0-based team index."""
        return self.agent - 1


def validate_faults(faults: tuple[Fault, ...], n_agents: int, plant: str, *, rotors: bool) -> None:
    """One-line `ConfigError` naming `faults.<k>.<key>` unless every fault can be applied on the plant named
    `plant`, which has rotors a `motor_out` fault can stop if `rotors` (`PlantCapabilities.rotors`)."""
    seen: set[tuple[int, str]] = set()
    for k, fault in enumerate(faults, start=1):
        where = f"faults.{k}"
        if isinstance(fault.agent, bool) or not isinstance(fault.agent, (int, np.integer)) \
                or not 1 <= fault.agent <= n_agents:
            raise ConfigError(f"{where}.agent: expected an agent number 1..{n_agents}, got {fault.agent!r}")
        check_fields(fault, where)
        if fault.kind == "motor_out" and not rotors:
            raise ConfigError(f"{where}.kind: \"motor_out\" needs plant = \"mujoco\" or another plant with rotors, got "
                              f"plant = {plant!r}, which has none")
        if (fault.agent, fault.kind) in seen:
            raise ConfigError(f"{where}: agent {fault.agent} already has a {fault.kind!r} fault (expected each kind "
                              f"once per agent)")
        seen.add((fault.agent, fault.kind))


def active(times: np.ndarray, now: float) -> np.ndarray:
    """(N,) whether each agent's fault of `times` (from `fault_times`) acts at `now` [s]."""
    return times <= now + TIME_TOLERANCE


def fault_times(faults: tuple[Fault, ...], kind: str, n_agents: int) -> np.ndarray:
    """(N,) the time [s] from which each agent has a fault of `kind` (inf: none)."""
    times = np.full(n_agents, np.inf)
    for fault in faults:
        if fault.kind == kind:
            times[fault.index] = min(times[fault.index], float(fault.time))
    return times
