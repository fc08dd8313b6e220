"""The team's solve-time telemetry: the wall time of its own work per stepped agent, shared over the four axes."""

from __future__ import annotations

import numpy as np

from mjdmc.apps.studies import RING, THESIS_STARTS
from mjdmc.control.dmc import agents as dmc_agents
from mjdmc.control.dmc.config import DmcConfig
from mjdmc.control.multiagent.formation import FormationConfig
from mjdmc.control.multiagent.team import build_team
from mjdmc.plant.quad import load_quad_params
from mjdmc.plant.state import AgentStates


class TickingClock:
    """A perf_counter that advances by one second at each reading."""

    def __init__(self):
        self.now = 0.0

    def perf_counter(self) -> float:
        self.now += 1.0
        return self.now


def test_the_teams_own_time_is_shared_over_the_stepped_agents_and_their_four_axes(monkeypatch):
    """With the DMC's solves stubbed out, the team times two blocks of its own per step (messages,
    setpoints, predictions, rows; then the telemetry): on a clock that ticks 1 s per reading each block
    takes 1 s, so each of the A stepped agents' four axes gets 2 / (4 A) s, and an agent not stepped
    keeps what it had."""
    starts = np.array(THESIS_STARTS)
    team = build_team(starts, np.array(RING), FormationConfig(), DmcConfig(engine="batched"), load_quad_params())
    monkeypatch.setattr(team.dmc, "step", lambda agents, *rest: np.zeros((len(agents), 4)))
    monkeypatch.setattr(dmc_agents, "time", TickingClock())
    z = np.zeros((4, 3))
    states = AgentStates(position=starts[:, :3], velocity=z, euler=z.copy(), euler_rates=z.copy(), body_rates=z.copy())
    team.compute(0.0, states)
    np.testing.assert_array_equal(team.telemetry().solve_time, np.full((4, 4), 2 / 16))
    team.step_agents(0.05, states, np.array([0, 2]))
    expected = np.full((4, 4), 2 / 16)
    expected[[0, 2]] = 2 / 8
    np.testing.assert_array_equal(team.telemetry().solve_time, expected)
