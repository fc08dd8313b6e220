"""Generated benchmark scenarios: a ring of N agents with avoidance on.

`ring_scenario(n, timestep)` takes every controller and avoidance setting
from `scenarios/thesis/case2.toml` (Table 6.1, Case 2, r_a = 7 m) and
changes only what depends on N:

- formation: a ring whose neighbouring slots are as far apart as the
  thesis' 4-agent ring (2 * 7.5 sin(pi/4) = 10.6 m), radius
  R = 10.6 / (2 sin(pi/N)) (7.5 m at N = 4);
- starts: on the ground on a ring of radius 0.6 R, half a slot rotated, yaw
  0.1 (i mod 5) rad, so neighbours start 6.4 m apart (inside r_a: the output
  constraints are active from the first step) and spread while climbing;
- topology: the undirected ring, agent i hears i - 1 and i + 1;
- avoidance directions: x, z, y, z repeating (case2.toml's pattern).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from mjdmc.errors import ConfigError
from mjdmc.scenario import Scenario, load_scenario

BASE = Path(__file__).resolve().parents[1] / "scenarios" / "thesis" / "case2.toml"
SLOT_SPACING = 2 * 7.5 * np.sin(np.pi / 4)  # [m], the thesis' 4-agent ring
START_SCALE = 0.8


def ring_adjacency(n: int) -> np.ndarray:
    """Undirected ring: a_ij = 1 for j = i +- 1 (mod n)."""
    a = np.zeros((n, n), dtype=int)
    for i in range(n):
        a[i, (i - 1) % n] = a[i, (i + 1) % n] = 1
    return a


def ring_scenario(n: int, timestep: float = 0.002, duration: float = 10.0) -> Scenario:
    """The benchmark ring of `n` >= 3 agents at physics `timestep` [s]."""
    if int(n) != n or n < 3:
        raise ConfigError(f"bench.agents: expected an integer >= 3, got {n}")
    base = load_scenario(BASE)
    radius = SLOT_SPACING / (2 * np.sin(np.pi / n))
    angles = 2 * np.pi * (np.arange(n) + 0.5) / n
    starts = tuple((float(START_SCALE * radius * np.cos(a)), float(START_SCALE * radius * np.sin(a)), 0.0,
                    0.1 * (i % 5)) for i, a in enumerate(angles))
    directions = tuple(("x", "z", "y", "z")[i % 4] for i in range(n))
    return replace(base, name=f"ring{n}", starts=starts,
                   adjacency=tuple(tuple(int(v) for v in row) for row in ring_adjacency(n)),
                   formation=replace(base.formation, radius=float(radius)),
                   avoidance=replace(base.avoidance, directions=directions),
                   timestep=timestep, duration=duration,
                   description=f"benchmark ring of {n} agents (mjdmc.bench_scene)")
