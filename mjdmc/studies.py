"""The thesis' studies without avoidance, as plain Python configuration.

(Scenario files come with the avoidance issue.)  Starts, ring and topology
are Chapter 6's; choices the thesis leaves open are marked and explained in
docs/dmc.md.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from mjdmc.control.dmc_config import DmcConfig
from mjdmc.control.team import FormationConfig, build_team
from mjdmc.plant.scene import SceneConfig, build_scene
from mjdmc.sim.loop import fly
from mjdmc.sim.metrics import summarise
from mjdmc.sim.stepping import Simulation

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


@dataclass(frozen=True)
class Study:
    """One flight: agents, topology, formation, controller, duration [s]."""

    name: str
    starts: tuple = THESIS_STARTS
    adjacency: tuple = RING
    formation: FormationConfig = FormationConfig()
    control: DmcConfig = field(default_factory=DmcConfig)
    duration: float = 200.0
    timestep: float = 0.002


STUDIES = {
    "baseline": Study("baseline"),
    "strongly_connected": Study("strongly_connected", adjacency=STRONGLY_CONNECTED),
    "spanning_tree": Study("spanning_tree", adjacency=SPANNING_TREE, duration=400.0),
    "3d_formation": Study("3d_formation", formation=FormationConfig(altitude_step=2.0)),
    "5agents_a": Study("5agents_a", starts=FIVE_STARTS, adjacency=FIVE_A, duration=500.0),
    "5agents_b": Study("5agents_b", starts=FIVE_STARTS, adjacency=FIVE_B, duration=500.0),
}


def run_study(study: Study) -> tuple[dict, dict, object]:
    """Fly a study in MuJoCo; returns (metrics, trajectory arrays, team)."""
    scene = build_scene(SceneConfig(starts=study.starts, timestep=study.timestep))
    team = build_team(scene.starts, np.array(study.adjacency), study.formation, study.control, scene.quad)
    sim = Simulation(scene, control_period=study.control.sample_time)
    wall = time.perf_counter()
    traj = fly(sim, team, study.duration).arrays()
    wall = time.perf_counter() - wall
    return summarise(study.name, traj, sim, team, wall), traj, team


def variant(study: Study, **control_changes) -> Study:
    """The same study with some DmcConfig fields changed."""
    return replace(study, control=replace(study.control, **control_changes))
