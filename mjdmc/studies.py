"""The thesis' studies without avoidance, as Python configuration (`Scenario`s).

The same set-ups with avoidance are the scenario files of `scenarios/thesis/`.
Starts, ring and topology are Chapter 6's; choices the thesis leaves open
are marked and explained in docs/dmc.md.
"""

from __future__ import annotations

from dataclasses import replace

from mjdmc.control.team import FormationConfig
from mjdmc.run import simulate
from mjdmc.scenario import Scenario

THESIS_STARTS = ((2.0, 1.0, 0.0, 0.0), (-3.0, -7.0, 0.0, 0.1), (5.0, 5.0, 0.0, 0.4), (8.0, 0.0, 0.0, 0.5))
RING = ((0, 1, 0, 1), (1, 0, 1, 0), (0, 1, 0, 1), (1, 0, 1, 0))
# §6.2.4
STRONGLY_CONNECTED = ((0, 0, 0, 1), (1, 0, 0, 1), (1, 1, 0, 0), (0, 1, 1, 0))
SPANNING_TREE = ((0, 0, 0, 0), (1, 0, 1, 0), (1, 1, 0, 0), (0, 0, 1, 0))
# §6.2.2: Fig. 6.21 is not in the text.  Our choice: (a) a directed cycle, agent i receives
# from agent i-1 and agent 1 from agent 5 (strongly connected); (b) the same with agent 5 also
# receiving from agent 1, "the difference between the successful and unsuccessful trial".
FIVE_A = ((0, 0, 0, 0, 1), (1, 0, 0, 0, 0), (0, 1, 0, 0, 0), (0, 0, 1, 0, 0), (0, 0, 0, 1, 0))
FIVE_B = ((0, 0, 0, 0, 1), (1, 0, 0, 0, 0), (0, 1, 0, 0, 0), (0, 0, 1, 0, 0), (1, 0, 0, 1, 0))
# Q5's start is not printed: our choice, on the ground west of the team, yaw 0.2.
FIVE_STARTS = THESIS_STARTS + ((-6.0, 3.0, 0.0, 0.2),)


def thesis_study(name: str, **fields) -> Scenario:
    """A scenario with the thesis' four agents and ring topology unless given."""
    fields.setdefault("starts", THESIS_STARTS)
    fields.setdefault("adjacency", RING)
    return Scenario(name=name, **fields)


STUDIES = {
    "baseline": thesis_study("baseline"),
    "strongly_connected": thesis_study("strongly_connected", adjacency=STRONGLY_CONNECTED),
    "spanning_tree": thesis_study("spanning_tree", adjacency=SPANNING_TREE, duration=400.0),
    "3d_formation": thesis_study("3d_formation", formation=FormationConfig(altitude_step=2.0)),
    "5agents_a": thesis_study("5agents_a", starts=FIVE_STARTS, adjacency=FIVE_A, duration=500.0),
    "5agents_b": thesis_study("5agents_b", starts=FIVE_STARTS, adjacency=FIVE_B, duration=500.0),
}


def run_study(study: Scenario) -> tuple[dict, dict, object]:
    """Fly a study in MuJoCo; returns (metrics, trajectory arrays, team)."""
    result = simulate(study)
    return result.metrics, result.trajectory, result.team


def variant(study: Scenario, **control_changes) -> Scenario:
    """The same study with some DmcConfig fields changed."""
    return replace(study, control=replace(study.control, **control_changes))
