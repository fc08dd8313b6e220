"""The thesis' studies without avoidance (issue 3), derived from the scenario files.

Each study is a file of `scenarios/thesis/` with avoidance switched off, so
starts, topologies and the choices the thesis leaves open (docs/dmc.md) are
written down once, in the TOML files.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from mjdmc.run import simulate
from mjdmc.scenario import Scenario, load_scenario

THESIS_SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios" / "thesis"


def without_avoidance(file: str, name: str) -> Scenario:
    """`scenarios/thesis/<file>.toml` with avoidance case 0, renamed."""
    scenario = load_scenario(THESIS_SCENARIOS / f"{file}.toml")
    return replace(scenario, name=name, avoidance=replace(scenario.avoidance, case=0))


STUDIES = {
    "baseline": without_avoidance("baseline", "baseline"),
    "strongly_connected": without_avoidance("case2_strongly_connected", "strongly_connected"),
    "spanning_tree": without_avoidance("case2_spanning_tree", "spanning_tree"),
    "3d_formation": without_avoidance("case2_3d_formation", "3d_formation"),
    "5agents_a": without_avoidance("case2_5agents_a", "5agents_a"),
    "5agents_b": without_avoidance("case2_5agents_b", "5agents_b"),
}

THESIS_STARTS = STUDIES["baseline"].starts
RING = STUDIES["baseline"].adjacency
STRONGLY_CONNECTED = STUDIES["strongly_connected"].adjacency
SPANNING_TREE = STUDIES["spanning_tree"].adjacency
FIVE_A = STUDIES["5agents_a"].adjacency
FIVE_B = STUDIES["5agents_b"].adjacency


def run_study(study: Scenario) -> tuple[dict, dict, object]:
    """Fly a study in MuJoCo; returns (metrics, trajectory arrays, team)."""
    result = simulate(study)
    return result.metrics, result.trajectory, result.team


def variant(study: Scenario, **control_changes) -> Scenario:
    """The same study with some DmcConfig fields changed."""
    return replace(study, control=replace(study.control, **control_changes))
