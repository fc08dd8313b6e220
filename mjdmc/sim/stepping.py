"""Advance the physics: control held constant over each control period.

MuJoCo integrates at `scene.model.opt.timestep` (default 2 ms, semi-implicit
Euler); the controllers run every `control_period` (delta = 0.05 s, Table
6.1), which must be a whole number of physics steps.  Between two control
instants the rotor forces stay constant (zero-order hold), which is the
model `mjdmc.control.feedback.step_response` predicts with.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mjdmc.errors import ConfigError, SimulationError
from mjdmc.lazy import lazy_module
from mjdmc.plant.actuation import Actuation
from mjdmc.plant.mixer import MixResult
from mjdmc.plant.rotors import ThrustAxes
from mjdmc.plant.scene import Scene
from mjdmc.plant.state import AgentStates, StateReader
from mjdmc.sim.contacts import ContactMonitor
from mjdmc.sim.distances import DistanceMonitor
from mjdmc.sim.moving_obstacles import ObstacleMotion

mujoco = lazy_module("mujoco")


_INSTABILITY = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC")  # MuJoCo's warnings of a diverged state


def substeps_per_period(control_period: float, timestep: float) -> int:
    """Number of physics steps in one control period; it must be whole."""
    if not control_period > 0:
        raise ConfigError(f"control.sample_time: expected a positive number, got {control_period}")
    n = round(control_period / timestep)
    if n < 1 or abs(n * timestep - control_period) > 1e-9 * max(1.0, control_period):
        raise ConfigError(f"control.sample_time: {control_period} s is not a whole number of "
                          f"physics timesteps ({timestep} s)")
    return n


class Simulation:
    """A scene, its state reader, actuation, and the contact and distance monitors
    (updated after every physics step): the `mjdmc.sim.plant.Plant` of `plant = "mujoco"`."""

    kind = "mujoco"
    has_ground = True

    def __init__(self, scene: Scene, control_period: float = 0.05, coriolis: bool = True,
                 safety_distance: float = 1.5, mixer: str = "clip"):
        self.scene = scene
        self.control_period = control_period
        self.substeps = substeps_per_period(control_period, scene.model.opt.timestep)
        self.reader = StateReader(scene)
        self.actuation = Actuation(scene.quad, coriolis=coriolis, mixer=mixer)
        self.contacts = ContactMonitor(scene)
        self.distances = DistanceMonitor(scene, safety_distance)
        self.saturated_rotor_commands = 0
        #: called before every physics step, in order: the moving spheres' motion, then what
        #: `add_before_step` adds (external forces, rotor faults)
        self.before_step: list[Callable[[], None]] = []
        if len(scene.moving_obstacles):
            self.before_step.append(ObstacleMotion(scene).before_step)
        #: fed like `distances` with each period's physics-rate samples (`add_monitor`)
        self.monitors: list = []
        self._ctrl = scene.actuator_ids.reshape(-1)
        # the physics steps compute no sensors: nothing reads them there (`mjdmc.sim.sensing.MujocoSensors`
        # computes them at the control instants it reads); they do not act on the motion
        scene.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        #: the rotors' thrust follows each body's z axis: updated before every physics step
        self.thrust_axes = ThrustAxes(scene)
        self._pos = scene.qpos_adr[:, None] + np.arange(3)
        self._samples = np.empty((self.substeps, scene.n_agents, 3))
        self._times = np.empty(self.substeps)

    @property
    def time(self) -> float:
        return float(self.scene.data.time)

    def observe(self) -> AgentStates:
        return self.reader.read()

    def apply(self, axis_inputs: np.ndarray, states: AgentStates) -> MixResult:
        """Mix (N, 4) axis inputs into rotor forces and hold them on the motors."""
        result = self.actuation.rotor_forces(axis_inputs, states)
        self.scene.data.ctrl[self._ctrl] = result.forces.reshape(-1)
        self.saturated_rotor_commands += int(result.saturated.sum())
        return result

    def apply_rotor_forces(self, forces: np.ndarray, saturated_change: int = 0) -> None:
        """Hold (N, 4) rotor forces [N] directly (no mixing, clipped by ctrlrange); `saturated_change` is
        added to `saturated_rotor_commands` (a caller whose commands replace the mixer's replaces its count)."""
        self.scene.data.ctrl[self._ctrl] = np.asarray(forces, dtype=float).reshape(-1)
        self.saturated_rotor_commands += int(saturated_change)

    def add_before_step(self, hook: Callable[[], None]) -> None:
        """Call `hook()` before every physics step, after the hooks added before it."""
        self.before_step.append(hook)

    def add_monitor(self, monitor) -> None:
        """Feed `monitor.update_batch(times, positions)` every control period's physics-rate positions."""
        self.monitors.append(monitor)

    def advance(self) -> None:
        """Integrate one control period; the monitors see every physics step (distances are
        computed for the whole period at once from the positions sampled after each step)."""
        model, data = self.scene.model, self.scene.data
        samples, times, pos = self._samples, self._times, self._pos
        start = data.time
        hooks = self.before_step
        thrust_axes = self.thrust_axes
        for k in range(self.substeps):
            for hook in hooks:
                hook()
            thrust_axes.update()
            mujoco.mj_step(model, data)
            self.contacts.update()
            samples[k] = data.qpos[pos]
            times[k] = data.time
        self.distances.update_batch(times, samples)
        for monitor in self.monitors:
            monitor.update_batch(times, samples)
        if not np.all(np.isfinite(data.qpos)):
            raise SimulationError(f"physics diverged at t = {data.time:.3f} s (non-finite qpos)")
        bad = [name for name in _INSTABILITY if data.warning[int(getattr(mujoco.mjtWarning, name))].number]
        if bad:
            # MuJoCo resets the state after such a step: the run cannot go on honestly
            raise SimulationError(f"physics unstable in the control period from t = {start:.3f} s: MuJoCo reported "
                                  f"non-finite or huge values ({', '.join(bad)}) and reset the state")
