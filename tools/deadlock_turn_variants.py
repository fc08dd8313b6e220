"""A plug-in for control runs of the separating rule's deadlock turn (docs/swarm.md, "Method only"): it
replaces only the direction the turned normal leans to, by the whole angle as the rule does.

    TURN=z .venv/bin/mjdmc run SCENARIO --plugin tools/deadlock_turn_variants.py      # towards z x n
    TURN=fixed .venv/bin/mjdmc run SCENARIO --plugin tools/deadlock_turn_variants.py  # towards (z + 0.1 x) x n

`z`: a vertical normal has no such direction and is left as it is; `fixed`: a horizontal normal tilts
too (the rule's a = z + 0.1 n_z^2 x turns a horizontal one about z).  Not for results.
"""

import os

import numpy as np

from mjdmc.control.avoidance import separating

VARIANT = os.environ.get("TURN", "z")
if VARIANT not in ("z", "fixed"):
    raise SystemExit(f"TURN: expected 'z' or 'fixed', got {VARIANT!r}")


def _turn_towards(normal: np.ndarray, cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    a = np.zeros_like(normal)
    a[:, 2] = 1.0
    if VARIANT == "fixed":
        a[:, 0] = 0.1
    t = np.cross(a, normal, axis=1)
    size = np.sqrt(np.sum(t * t, axis=1, keepdims=True))
    t = np.where(size > 1e-9, t / np.maximum(size, 1e-12), 0.0)
    turned = cos[:, None] * normal + sin[:, None] * t
    return turned / np.sqrt(np.sum(turned * turned, axis=1, keepdims=True))


separating._turn_towards_right = _turn_towards
