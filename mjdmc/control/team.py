"""A team of independent DMC agents behind the loop's `TeamController` interface."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.control.avoidance import AgentAvoidance, AvoidanceConfig
from mjdmc.control.consensus import validate_adjacency
from mjdmc.control.dmc_agent import DmcAgent, DmcDesign
from mjdmc.control.dmc_config import DmcConfig
from mjdmc.control.formation import altitudes, relative_offsets, ring_offsets
from mjdmc.control.network import Network
from mjdmc.control.state_feedback import StateFeedback, design_feedback
from mjdmc.errors import ConfigError
from mjdmc.plant.quad import QuadParams
from mjdmc.plant.state import AgentStates


@dataclass(frozen=True)
class FormationConfig:
    """Formation slots: a ring of `radius` [m] (2.9)-(2.12) or explicit (N, 2) `offsets`
    [m] relative to agent 1; agent i flies at altitude + (i - 1) altitude_step [m]."""

    shape: str = "ring"
    radius: float = 7.5
    altitude: float = 15.0
    altitude_step: float = 0.0
    offsets: tuple[tuple[float, float], ...] | None = None

    def slot_offsets(self, n_agents: int) -> np.ndarray:
        if self.shape == "ring":
            return ring_offsets(n_agents, self.radius)
        if self.shape == "explicit":
            offsets = np.asarray(self.offsets, dtype=float)
            if offsets.shape != (n_agents, 2):
                raise ConfigError(f"formation.offsets: expected {n_agents} pairs [dx, dy], got shape {offsets.shape}")
            return offsets
        raise ConfigError(f"formation.shape: expected 'ring' or 'explicit', got {self.shape!r}")


class DistributedTeam:
    """Runs each agent's controller on its own state and its inbox only."""

    def __init__(self, agents: list[DmcAgent], network: Network, offsets: np.ndarray, altitudes: np.ndarray):
        self.agents = agents
        self.network = network
        self.offsets = offsets
        self.altitudes = altitudes

    def compute(self, time: float, states: AgentStates) -> np.ndarray:
        inboxes = self.network.deliver(states, [agent.information for agent in self.agents])
        return np.array([agent.step(states.agent(i), inboxes[i]) for i, agent in enumerate(self.agents)])

    def constraint_activity(self) -> np.ndarray:
        """(N, 3) bool: which of x, y, z carried an output constraint at the last step."""
        return np.array([a.avoidance.active if a.avoidance is not None else np.zeros(3, bool) for a in self.agents])

    def last_solve_times(self) -> np.ndarray:
        """(N, 4) computation time of the last step per agent and axis [s]."""
        return np.array([[times[-1] for times in a.log.solve_time] for a in self.agents])


def build_team(starts: np.ndarray, adjacency, formation: FormationConfig, config: DmcConfig,
               quad: QuadParams, avoidance: AvoidanceConfig = AvoidanceConfig(),
               obstacle_centers: np.ndarray | None = None, obstacle_radii: np.ndarray | None = None
               ) -> DistributedTeam:
    """One DMC agent per start pose, wired by `adjacency` (a_ij = 1: i receives from j).

    With avoidance, each agent avoids its in-neighbours (Cases 1-3) or the
    static obstacles, whose positions every agent knows (Case 4)."""
    starts = np.asarray(starts, dtype=float)
    n = len(starts)
    adjacency = validate_adjacency(adjacency, n)
    avoidance.validate(n)
    offsets = formation.slot_offsets(n)
    z = altitudes(n, formation.altitude, formation.altitude_step)
    relative = relative_offsets(offsets)
    design = DmcDesign.build(config, StateFeedback(design_feedback(quad.mass, quad.gravity)))
    network = Network(adjacency)
    def agent_avoidance(i: int) -> AgentAvoidance | None:
        if avoidance.case == 0:
            return None
        return AgentAvoidance(avoidance, i, config.prediction_horizon, obstacle_centers, obstacle_radii)

    agents = [DmcAgent(i, design, starts[i], relative[i, network.in_neighbours[i]], z[i], agent_avoidance(i))
              for i in range(n)]
    if config.engine == "batched":
        from mjdmc.control.batched import BatchedTeam

        return BatchedTeam(agents, network, offsets, z)
    return DistributedTeam(agents, network, offsets, z)
