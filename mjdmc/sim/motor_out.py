"""The `motor_out` fault on MuJoCo: one rotor gives no thrust from the fault's time on.

Before every physics step at or after an agent's `motor_out` time, the command of its rotor 1
is set to 0 N (`Simulation.before_step`), whatever the controller asks; the other three keep
their commands.  With a quarter of its thrust gone on one side the quad rolls over and falls;
MuJoCo's contact with the ground then counts as its landing (`mjdmc.sim.contacts`).
"""

from __future__ import annotations

import numpy as np

from mjdmc.faults import Fault, active, fault_times
from mjdmc.plant.scene import Scene

FAILED_ROTOR = 0  # rotor 1 (0-based), on the body's +x arm


class MotorOut:
    """Zeroes the failed rotors before each physics step."""

    def __init__(self, scene: Scene, faults: tuple[Fault, ...]):
        self.data = scene.data
        self.times = fault_times(faults, "motor_out", scene.n_agents)
        self.agents = np.flatnonzero(np.isfinite(self.times))
        self.motors = scene.actuator_ids[self.agents, FAILED_ROTOR]

    def before_step(self) -> None:
        out = active(self.times[self.agents], self.data.time)
        if out.any():
            self.data.ctrl[self.motors[out]] = 0.0
