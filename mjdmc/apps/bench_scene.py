"""Generated benchmark scenarios: a ring of N agents with avoidance on, and an antipodal swap.

`ring_scenario(n, timestep)` takes every controller and avoidance setting
from `scenarios/thesis/case2.toml` (Table 6.1, Case 2, r_a = 7 m) but the
readings of the thesis' open passages, which are the package's defaults
(the file's are docs/readings.md's; the package's keep the benchmarks
comparable across versions), and
changes only what depends on N:

- formation: a ring whose neighbouring slots are as far apart as the
  thesis' 4-agent ring (2 * 7.5 sin(pi/4) = 10.6 m), radius
  R = 10.6 / (2 sin(pi/N)) (7.5 m at N = 4);
- starts: on the ground on a ring of radius `start_scale` R, half a slot
  rotated, yaw 0.1 (i mod 5) rad.  Two scenes (`SCENES`):
  "crowded" (0.6 R): neighbours start 6.4 m apart, inside r_a, so output
  constraints are active from the first step and for most of a 10 s run
  (the ring widens on the consensus time scale, ~100 s);
  "spread" (0.8 R): neighbours start 8.5 m apart and only move apart, so
  avoidance is evaluated every step but no constraint becomes active;
- topology: the undirected ring, agent i hears i - 1 and i + 1;
- avoidance directions: x, z, y, z repeating (case2.toml's pattern).

The scene "swap" is the separating rule's (`swap_scenario`): the antipodal
swap on a circle of `mjdmc generate circle --agents N` (starts on the ground
2.5 m apart, or on a circle of 8 m, goals opposite at 10 m altitude,
`method = "separating"`, range sensing, tilt rows): the neighbours' plans
conflict from the first steps, so its constraints are active for most
agent-steps.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from mjdmc.errors import ConfigError
from mjdmc.apps.readings import package_readings
from mjdmc.resources import thesis_scenario
from mjdmc.scenario import Scenario, load_scenario

BASE = thesis_scenario("case2")
SLOT_SPACING = 2 * 7.5 * np.sin(np.pi / 4)  # [m], the thesis' 4-agent ring
RINGS = {"crowded": 0.6, "spread": 0.8}  # start ring radius / formation radius
SWAP = "swap"
SCENES = (*RINGS, SWAP)


def ring_adjacency(n: int) -> np.ndarray:
    """Undirected ring: a_ij = 1 for j = i +- 1 (mod n)."""
    a = np.zeros((n, n), dtype=int)
    for i in range(n):
        a[i, (i - 1) % n] = a[i, (i + 1) % n] = 1
    return a


def ring_scenario(n: int, timestep: float = 0.002, duration: float = 10.0, scene: str = "crowded") -> Scenario:
    """The benchmark ring of `n` >= 3 agents at physics `timestep` [s]; `scene` one of `SCENES`."""
    if int(n) != n or n < 3:
        raise ConfigError(f"bench.agents: expected an integer >= 3, got {n}")
    if scene not in SCENES:
        raise ConfigError(f"bench.scene: expected one of {sorted(SCENES)}, got {scene!r}")
    if scene == SWAP:
        return swap_scenario(n, timestep, duration)
    start_scale = RINGS[scene]
    base = load_scenario(BASE, package_readings())
    radius = SLOT_SPACING / (2 * np.sin(np.pi / n))
    angles = 2 * np.pi * (np.arange(n) + 0.5) / n
    starts = tuple((float(start_scale * radius * np.cos(a)), float(start_scale * radius * np.sin(a)), 0.0,
                    0.1 * (i % 5)) for i, a in enumerate(angles))
    directions = tuple(("x", "z", "y", "z")[i % 4] for i in range(n))
    return replace(base, name=f"ring{n}_{scene}", starts=starts,
                   adjacency=tuple(tuple(int(v) for v in row) for row in ring_adjacency(n)),
                   formation=replace(base.formation, radius=float(radius)),
                   avoidance=replace(base.avoidance, directions=directions),
                   timestep=timestep, duration=duration,
                   description=f"benchmark ring of {n} agents (mjdmc.apps.bench_scene)")


def swap_scenario(n: int, timestep: float = 0.002, duration: float = 10.0) -> Scenario:
    """The separating rule's benchmark: the generated antipodal circle swap of `n` agents
    (`mjdmc.apps.generate`), at physics `timestep` [s], `duration` [s]."""
    from mjdmc.apps.generate import Options, scenario_tree
    from mjdmc.scenario import scenario_from_tree

    scenario = scenario_from_tree(scenario_tree(Options("circle", n, duration=duration)))
    return replace(scenario, name=f"swap{n}", timestep=timestep,
                   description=f"benchmark antipodal swap of {n} agents (mjdmc.apps.bench_scene)")
