"""Agent names of an environment: `q1 ... qN` for team indices 0 ... N-1."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from mjdmc.errors import ConfigError


def agent_names(n: int) -> list[str]:
    """The names of N agents, `q1` ... `qN`."""
    return [f"q{i + 1}" for i in range(n)]


def agent_indices(names: Iterable[str], n: int, key: str) -> np.ndarray:
    """Increasing team indices of the agents `names` (each one of `q1` ... `qN`, none twice);
    else a one-line ConfigError naming `key`."""
    if isinstance(names, (str, bytes)) or not isinstance(names, Iterable):
        raise ConfigError(f"{key}: expected a list of agent names like ['q1', 'q2'], got {names!r:.60}")
    known = {name: i for i, name in enumerate(agent_names(n))}
    chosen = []
    for name in names:
        if name not in known:
            raise ConfigError(f"{key}: expected agent names among q1 ... q{n}, got {name!r:.40}")
        if known[name] in chosen:
            raise ConfigError(f"{key}: {name} is named twice")
        chosen.append(known[name])
    return np.array(sorted(chosen), dtype=int)
