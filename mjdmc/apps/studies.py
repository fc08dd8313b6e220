"""The thesis' studies without avoidance, derived from the scenario files.

Each study is a file of `scenarios/thesis/` with avoidance switched off, so
starts, topologies and the choices the thesis leaves open (docs/dmc.md) are
written down once, in the TOML files.  Nothing is read at import: `study`,
`STUDY_NAMES` and the lazily loaded constants below.
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

from mjdmc.run import simulate
from mjdmc.scenario import Scenario, load_scenario

#: study name -> the scenario file (scenarios/thesis/<file>.toml) it is derived from
STUDY_FILES = {
    "baseline": "baseline",
    "strongly_connected": "case2_strongly_connected",
    "spanning_tree": "case2_spanning_tree",
    "3d_formation": "case2_3d_formation",
    "5agents_a": "case2_5agents_a",
    "5agents_b": "case2_5agents_b",
}
STUDY_NAMES = tuple(STUDY_FILES)
#: lazily loaded constants: the thesis' starts and the adjacency matrices of the studies' graphs
_CONSTANTS = {"THESIS_STARTS": ("baseline", "starts"), "RING": ("baseline", "adjacency"),
              "STRONGLY_CONNECTED": ("strongly_connected", "adjacency"),
              "SPANNING_TREE": ("spanning_tree", "adjacency"), "FIVE_A": ("5agents_a", "adjacency"),
              "FIVE_B": ("5agents_b", "adjacency")}


@lru_cache(maxsize=None)
def study(name: str) -> Scenario:
    """The study `name` (one of `STUDY_NAMES`): its scenario file with avoidance off, renamed."""
    from mjdmc.resources import thesis_scenario

    scenario = load_scenario(thesis_scenario(STUDY_FILES[name]))
    return replace(scenario, name=name, avoidance=replace(scenario.avoidance, method="none"))


def __getattr__(name: str):
    if name in _CONSTANTS:
        which, field = _CONSTANTS[name]
        return getattr(study(which), field)
    raise AttributeError(f"module 'mjdmc.apps.studies' has no attribute {name!r}")


def run_study(scenario: Scenario) -> tuple[dict, dict, object]:
    """Fly a study in MuJoCo; returns (metrics, trajectory arrays, team)."""
    result = simulate(scenario)
    return result.metrics, result.trajectory, result.team


def variant(scenario: Scenario, **control_changes) -> Scenario:
    """The same study with some DmcConfig fields changed."""
    return replace(scenario, control=replace(scenario.control, **control_changes))
