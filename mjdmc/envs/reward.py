"""The environment's reward: what a reward function sees after each step, and the default one.

Default (`formation_reward`), per caller agent i and step, in metres of formation error:

    r_i = -e(t) - SAFETY_PENALTY * #{j != i : |p_i - p_j| < 2 r_s}

with e(t) the team's formation error (`mjdmc.sim.metrics.formation_error`: the largest distance
of an agent from its slot around the team's centre, in x-y, or from its altitude) and the pair
distances at the end of the step.  On termination (a MuJoCo contact or a flip) each agent is also
charged the rest of the episode as if it went on at the current error with one pair inside
2 r_s: (steps left) * (e(t) + SAFETY_PENALTY), so that ending an episode early never pays.

Any callable `reward(outcome: StepOutcome) -> {agent name: float}` (or an (N,) array over the
team) replaces it: `parallel_env(scenario, reward=my_reward)`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from mjdmc.plant.state import AgentStates

SAFETY_PENALTY = 5.0  # [m of formation error] per other agent closer than 2 r_s, per step


@dataclass(frozen=True)
class StepOutcome:
    """The team after one control step, as a reward function sees it (N agents, all of them).

    Attributes:
        time: simulated time at the end of the step [s].
        agents: the agent names q1 ... qN (team order).
        states: every agent's state at the end of the step.
        formation_error: e(t), the team's formation error [m] (`mjdmc.sim.metrics`).
        pair_distances: (N, N) centre distances at the end of the step [m], inf on the diagonal.
        safety_distance: 2 r_s [m].
        contact: whether a quad touched another quad or an obstacle during the step (MuJoCo).
        flipped: (N,) whether an agent's roll or pitch exceeds pi/2 in magnitude.
        terminated: whether the episode ends here by a contact or a flip.
        steps_left: control steps left until the scenario's duration.
    """

    time: float
    agents: tuple[str, ...]
    states: AgentStates
    formation_error: float
    pair_distances: np.ndarray
    safety_distance: float
    contact: bool
    flipped: np.ndarray
    terminated: bool
    steps_left: int


RewardFunction = Callable[[StepOutcome], "Mapping[str, float] | np.ndarray"]


def formation_reward(outcome: StepOutcome) -> np.ndarray:
    """(N,) the default reward of every agent (module docstring)."""
    close = np.count_nonzero(outcome.pair_distances < outcome.safety_distance, axis=1)
    reward = -outcome.formation_error - SAFETY_PENALTY * close
    if outcome.terminated:
        reward = reward - outcome.steps_left * (outcome.formation_error + SAFETY_PENALTY)
    return reward
