"""DMC prediction: the free-response vector of one agent and axis.

`values[k]` is the predicted output at t + k, k = 0..n_p, given every move
applied so far.  Per control step:

1. `correct(y_m)`: add the measured error Phi = y_m - values[0] to the whole
   vector (4.14), so the prediction starts at the measurement;
2. the optimiser uses `free()` = values[1..n_p] (4.5), (4.12);
3. `apply(move)`: values[1..] += g * move (4.13), first move only
   (receding horizon);
4. `shift()`: drop values[0], repeat the last value (the step response has
   settled to >= 95 % at n_p, Table 6.1's choice of n_p).
"""

from __future__ import annotations

import numpy as np


class FreeResponse:
    """Prediction over the horizon for one output."""

    def __init__(self, step: np.ndarray, initial_output: float):
        self._step = np.asarray(step, dtype=float)
        self.values = np.full(self._step.size + 1, float(initial_output))

    def correct(self, measured: float) -> float:
        error = measured - self.values[0]
        self.values += error
        return error

    def free(self) -> np.ndarray:
        return self.values[1:]

    def apply(self, move: float) -> None:
        self.values[1:] += self._step * move

    def shift(self) -> None:
        self.values[:-1] = self.values[1:]
