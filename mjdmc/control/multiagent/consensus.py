"""Communication topology and the consensus law (4.3).

Adjacency: a_ij = 1 when agent i receives from agent j (2.2).

Reading of (4.3) (docs/dmc.md).  (4.3) as printed assigns a
consensus sum, times delta, to the inputs tau_phi, tau_theta, T_bar, tau_psi,
yet the text says it "is used to determine the desired positions x_d, y_d,
z_d, psi_d".  Three readings are implemented (how each flies: docs/dmc.md, "Measurements behind
the implementation"):

* ``"euler_step"`` (default, the printed (4.3) taken as the desired position):
      x_d,i = x_i + delta sum_j a_ij (x_j - x_i - x_r,ij),
  one Euler step of the single-integrator consensus (2.6)-(2.8) from the
  current positions.
* ``"normalised"``:
      x_d,i = x_i + (1/d_i) sum_j a_ij (x_j - x_i - x_r,ij),
  the neighbours' average of where they say i should be.
* ``"information_state"``: each agent keeps an information
  state xi_i (x, y, psi), xi_i(0) = its start, updated with its
  neighbours' broadcast xi_j as xi_i <- xi_i + delta sum_j a_ij (xi_j - xi_i
  - r_ij); x_d,i = xi_i.

The fixed point of each is the formation, for every graph with a directed
spanning tree (tests).  An agent with in-degree 0 (the root of a spanning tree) has no
neighbour to agree with: it holds its start position (x, y, psi).
"""

from __future__ import annotations

import numpy as np

from mjdmc.control.dmc.config import CONSENSUS_READINGS
from mjdmc.errors import ConfigError


def validate_adjacency(adjacency, n_agents: int) -> np.ndarray:
    """Check shape, entries and reachability; return the adjacency as a float array."""
    try:
        a = np.asarray(adjacency, dtype=float)
    except ValueError:
        raise ConfigError("topology.adjacency: expected a square matrix, got rows of different lengths") from None
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ConfigError(f"topology.adjacency: expected a square matrix, got shape {a.shape}")
    if a.shape[0] != n_agents:
        raise ConfigError(f"topology.adjacency: expected {n_agents}x{n_agents} for {n_agents} agents, "
                          f"got {a.shape[0]}x{a.shape[1]}")
    if not np.all((a == 0) | (a == 1)):
        raise ConfigError("topology.adjacency: expected entries 0 or 1")
    if np.any(np.diag(a) != 0):
        raise ConfigError("topology.adjacency: self edges (diagonal entries) must be 0")
    if not has_spanning_tree(a):
        raise ConfigError("topology.adjacency: the graph has no directed spanning tree, "
                          "so consensus cannot be reached")
    return a


def has_spanning_tree(adjacency: np.ndarray) -> bool:
    """True if some agent's information reaches every other agent (a_ij: i hears j): the graph of the
    edges j -> i has exactly one strongly connected component that no edge enters from another
    (`scipy.sparse.csgraph.connected_components`; O(N + E))."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    hears = np.asarray(adjacency) != 0
    _, component = connected_components(csr_matrix(hears.T), directed=True, connection="strong")
    receiver, sender = np.nonzero(hears)
    entered = np.zeros(component.max() + 1, dtype=bool)
    across = component[receiver] != component[sender]
    entered[component[receiver[across]]] = True
    return int(np.count_nonzero(~entered)) == 1


def consensus_update(reading: str, own: np.ndarray, received: np.ndarray, receiver: np.ndarray,
                     relative: np.ndarray, degree: np.ndarray, dt: float) -> np.ndarray:
    """(4.3) in `reading` for A agents at once, from the E messages they received.

    own (A, k): each agent's own value (its position, or its information state); received (E, k):
    the senders' values; receiver (E,): which of the A agents got each message; relative (E, k):
    x_r,ij = o_j - o_i of each message's (receiver i, sender j); degree (A,): in-degrees d_i.

    "euler_step" and "information_state": own + dt sum_j a_ij (x_j - x_i - x_r,ij);
    "normalised": own + (1/d_i) sum_j a_ij (...).  An agent with no message keeps `own`."""
    total = np.zeros_like(own)
    np.add.at(total, receiver, received - own[receiver] - relative)
    if reading in ("euler_step", "information_state"):
        return own + dt * total
    if reading == "normalised":
        return own + total / np.maximum(degree, 1)[:, None]
    raise ConfigError(f"control.consensus: expected one of {CONSENSUS_READINGS}, got {reading!r}")
