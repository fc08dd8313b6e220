"""The "hover" fault: an agent drops out of the team's plan and holds its position.

From its fault's time (`mjdmc.faults`), an agent stops following consensus and the avoidance
rule: a failsafe takes over and holds the position and yaw it had then, by the state feedback
of (4.1) alone (`PositionHold`, u = clip(-K s + K[0] target), the plant tests' controller).  It
keeps sending its position, as an agent that is not a DMC agent does
(`mjdmc.control.multiagent.outsiders.held_messages`), so the others know where it is: an
obstacle they must avoid.  The other agents are stepped by the team, each from its own state
and inbox (`DmcTeam.step_agents`); for a team controller that is not ours, its commands of the hovering
agents are replaced.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjdmc.control.feedback.hold import PositionHold
from mjdmc.control.feedback.limits import ControlLimits
from mjdmc.control.feedback.state_feedback import StateFeedback
from mjdmc.control.multiagent.outsiders import held_messages
from mjdmc.control.protocol import StepTelemetry, TeamController, telemetry_of
from mjdmc.faults import Fault, active, fault_times
from mjdmc.plant.state import AgentStates


class HoverFallback:
    """`team` with its "hover"-faulted agents held in place from their fault times on."""

    def __init__(self, team: TeamController, faults: tuple[Fault, ...], feedback: StateFeedback,
                 limits: ControlLimits, n_agents: int):
        self.team = team
        self.feedback, self.limits = feedback, limits
        self.times = fault_times(faults, "hover", n_agents)
        self.targets = np.full((n_agents, 4), np.nan)  # (x, y, z, psi) held from the fault on

    def compute(self, time: float, states: AgentStates) -> np.ndarray:
        hovering = active(self.times, time)
        if not hovering.any():
            return self.team.compute(time, states)
        new = hovering & np.isnan(self.targets[:, 0])
        self.targets[new] = np.column_stack([states.position[new], states.euler[new, 2]])
        held, others = np.flatnonzero(hovering), np.flatnonzero(~hovering)
        team = self.team
        if hasattr(team, "step_agents") and hasattr(team, "broadcasts"):
            sent = held_messages(team.broadcasts(time, states), held, states.position[held], states.euler[held, 2])
            command = np.zeros((states.n_agents, 4))
            if len(others):
                command[others] = team.step_agents(time, states, others, sent)
            elif hasattr(team, "transmit"):
                team.transmit(sent)
        else:
            command = np.array(team.compute(time, states), dtype=float)
        hold = PositionHold(self.feedback, self.targets[held], self.limits)
        command[held] = hold.compute(time, states.take(held))
        return command

    def telemetry(self) -> StepTelemetry:
        """The team's telemetry, the hovering agents' desired position being the one they hold."""
        report = telemetry_of(self.team)
        held = ~np.isnan(self.targets[:, 0])
        if report.desired is None or not held.any():
            return report
        desired = np.array(report.desired, dtype=float)
        desired[held] = self.targets[held]
        return dataclasses.replace(report, desired=desired)
