"""DMC prediction: the free-response vectors of a team's agents, per axis.

`values[i, a, k]` is agent i's predicted output of axis a at t + k,
k = 0..n_p, given every move applied so far.  Per control step, for the
agents being stepped (`agents`: an index array; one agent or all):

1. `correct(agents, y_m)`: add the measured error Phi = y_m - values[., 0]
   to the whole vector (4.14), so the prediction starts at the measurement;
2. the optimiser uses `free(agents)` = values[., 1..n_p] (4.5), (4.12);
3. `apply(agents, moves)`: values[., 1..] += g * move (4.13), first move
   only (receding horizon);
4. `shift(agents)`: drop values[., 0], repeat the last value (the step
   response has settled to >= 95 % at n_p, Table 6.1's choice of n_p).
"""

from __future__ import annotations

import numpy as np


class FreeResponses:
    """Predictions over the horizon for N agents and their four axis outputs."""

    def __init__(self, step: np.ndarray, initial_outputs: np.ndarray):
        """`step` (4, n_p): each axis' step response g_1..g_np; `initial_outputs` (N, 4)."""
        self.step = np.asarray(step, dtype=float)
        outputs = np.asarray(initial_outputs, dtype=float)
        self.values = np.repeat(outputs[:, :, None], self.step.shape[1] + 1, axis=2)

    def correct(self, agents: np.ndarray, measured: np.ndarray, ahead: int = 0) -> np.ndarray:
        """(4.14) with measured outputs (A, 4); returns the errors Phi (A, 4).  `ahead` = 0 compares the
        measurement with the prediction made for this instant, 1 with the one for the next instant
        (the printed (4.14), the reading `correction = "printed"`)."""
        error = measured - self.values[agents, :, ahead]
        self.values[agents] += error[:, :, None]
        return error

    def free(self, agents: np.ndarray) -> np.ndarray:
        """(A, 4, n_p) predicted outputs at t + 1..t + n_p without new moves."""
        return self.values[agents, :, 1:]

    def apply(self, agents: np.ndarray, moves: np.ndarray) -> None:
        """(4.13): the first moves (A, 4) of this step change the prediction by g * move."""
        self.values[agents, :, 1:] += self.step[None] * moves[:, :, None]

    def shift(self, agents: np.ndarray) -> None:
        self.values[agents, :, :-1] = self.values[agents, :, 1:]
