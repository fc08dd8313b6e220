"""Mixed teams: some agents fly by our DMC inside the environment's step, the others by the caller.

The DMC agents are one `DmcTeam` (built as for `mjdmc run`) that steps only them
(`DmcTeam.step_agents`), each from its own state and its inbox; the inboxes are built from what
every agent sends, the caller's agents included.  A caller's agent sends what the DMC agents
send, position [m] and yaw [rad] from the plant, and for the fields that only a DMC agent has:
- information state (the "information_state" reading of (4.3)): its (x, y, psi);
- predicted trajectory (rules that want the senders' predictions): its position held over the
  horizon
(`mjdmc.control.multiagent.outsiders.held_messages`).  With every agent driven by DMC this is
exactly `mjdmc.run.simulate`'s team (test).
"""

from __future__ import annotations

import numpy as np

from mjdmc.control.multiagent.outsiders import held_messages
from mjdmc.control.multiagent.team import DmcTeam, dmc_controller
from mjdmc.control.protocol import StepTelemetry, TeamLinks
from mjdmc.plant.scene import Scene
from mjdmc.plant.state import AgentStates
from mjdmc.scenario import Scenario


class DmcAgents:
    """The agents `dmc` (team indices) of a scenario flown by DMC among agents flown by others: a
    `TeamController` whose commands of the others are 0 (the caller's take their place,
    `mjdmc.sim.loop.Override`)."""

    def __init__(self, scenario: Scenario, scene: Scene, dmc: np.ndarray, links: TeamLinks = TeamLinks()):
        self.team: DmcTeam = dmc_controller(scenario, scene, links=links)
        self.network = self.team.network
        self.dmc = np.asarray(dmc, dtype=int)
        self.others = np.setdiff1d(np.arange(scene.n_agents), self.dmc)

    def commands(self, time: float, states: AgentStates) -> np.ndarray:
        """(D, 4) axis inputs of the DMC agents this control step."""
        sent = self.team.broadcasts(time, states)
        sent = held_messages(sent, self.others, states.position[self.others], states.euler[self.others, 2])
        return self.team.step_agents(time, states, self.dmc, sent)

    def compute(self, time: float, states: AgentStates) -> np.ndarray:
        """(N, 4) axis inputs: the DMC agents' commands, 0 for the others."""
        u = np.zeros((states.n_agents, 4))
        u[self.dmc] = self.commands(time, states)
        return u

    def telemetry(self) -> StepTelemetry:
        """The last step's telemetry over the team: NaN (solve time, desired) or False for the others."""
        report = self.team.telemetry()
        solve_time, desired = report.solve_time.copy(), report.desired.copy()
        solve_time[self.others] = np.nan
        desired[self.others] = np.nan
        active = report.constraint_active.copy()
        active[self.others] = False
        return StepTelemetry(solve_time=solve_time, constraint_active=active, desired=desired,
                             predictions=report.predictions, counters=report.counters)


class NoAgents:
    """The controller of an environment whose agents are all the caller's: every command 0 (replaced)."""

    def compute(self, time: float, states: AgentStates) -> np.ndarray:
        return np.zeros((states.n_agents, 4))
