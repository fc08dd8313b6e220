"""Noisy sensors between the plant and the controller: the scenario's `[sensing]`.

    [sensing]
    position_noise = 0.05      # [m]     std. dev. of the position fix, per axis
    velocity_noise = 0.05      # [m/s]   of the velocity reading, per axis
    attitude_noise = 0.01      # [rad]   of each Euler angle of the attitude reading
    rate_noise = 0.01          # [rad/s] of each gyro axis
    acceleration_noise = 0.0   # [m/s^2] of each accelerometer axis (beyond the issue's keys)
    rate = 10.0                # [Hz]    of the position fix (default: every control period)
    estimator = "kalman"       # | "none" (mjdmc.control.estimation)

Without a `[sensing]` table the controller reads the plant's exact state.  With it, the controller's state is the estimator's, made from sensor readings:

- on MuJoCo, the sensors of `models/quad.xml` at the IMU site: `gyro` (body rates),
  `accelerometer` (specific force, body frame), `framepos` (the position fix), `framelinvel`
  (world-frame velocity) and `framequat` (attitude), read after `mj_forward` at each control
  instant (so that they describe the current state; `mj_forward` changes nothing that the
  next physics step uses: a run with it is identical to one without, tested);
- on the thesis' models (`plant = "linear" | "nonlinear"`), the same quantities from the
  model's state; the accelerometer reads the mean acceleration of the last control period
  (Delta v / delta, as an integrating IMU does) minus gravity, in the body frame of the
  `AgentStates` angles.

White Gaussian noise of the configured standard deviation is added to every reading (the
position fix only when one is due: every 1/rate seconds, a whole number of control periods,
the first at t = 0).  Every draw comes from numpy's default_rng([seed, SENSING_STREAM]): the
same scenario gives the same noise.  The trajectory, the distances and the safety verdict
stay those of the true state; the estimates go to the controller (and its mixer: the
onboard computer knows only them) and to the time series `estimated_*`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.control.estimation import ESTIMATORS, NoiseLevels, Readings, make_estimator, rotation_matrices
from mjdmc.errors import ConfigError
from mjdmc.plant.rotors import ThrustAxes
from mjdmc.plant.scene import Scene
from mjdmc.plant.state import AgentStates, quat_to_euler
from mjdmc.settings import NUMBER, STRING, check_fields, setting
from mjdmc.sim.loop import whole_periods
from mjdmc.sim.plant import plant_capabilities
from mjdmc.lazy import lazy_module

mujoco = lazy_module("mujoco")

SENSING_STREAM = 1  # the second entry of the seed sequence of the sensors' noise
MUJOCO_SENSORS = ("gyro", "accelerometer", "position", "velocity", "attitude")


@dataclass(frozen=True)
class SensingConfig:
    """The scenario's `[sensing]` (module docstring); units [m], [m/s], [rad], [rad/s], [m/s^2], [Hz]."""

    position_noise: float = setting(0.0, NUMBER, "std. dev. of the position fix, per axis (white, seeded)", unit="m",
                                    range="[0, inf)", magnitude=True)
    velocity_noise: float = setting(0.0, NUMBER, "of the velocity reading, per axis", unit="m/s", range="[0, inf)",
                                    magnitude=True)
    attitude_noise: float = setting(0.0, NUMBER, "of each Euler angle of the attitude reading", unit="rad",
                                    range="[0, inf)", magnitude=True)
    rate_noise: float = setting(0.0, NUMBER, "of each gyro axis", unit="rad/s", range="[0, inf)", magnitude=True)
    acceleration_noise: float = setting(0.0, NUMBER, "of each accelerometer axis", unit="m/s^2", range="[0, inf)",
                                        magnitude=True)
    rate: float | None = setting(None, NUMBER, "the position fix's rate (none: every control period)", unit="Hz",
                                 rule="1 / rate a whole number of control periods")
    estimator: str = setting("none", STRING, "what the agent makes of its readings (mjdmc.control.estimation)",
                             choices=ESTIMATORS)

    @property
    def noise(self) -> NoiseLevels:
        return NoiseLevels(self.position_noise, self.velocity_noise, self.attitude_noise, self.rate_noise,
                           self.acceleration_noise)

    def fix_every(self, sample_time: float) -> int:
        """Control periods between two position fixes."""
        return 1 if self.rate is None else int(round(1.0 / (self.rate * sample_time)))

    def validate(self, sample_time: float) -> None:
        """One-line `ConfigError` naming `sensing.<key>` unless this can be flown at `sample_time` [s]."""
        check_fields(self, "sensing")
        if self.rate is not None:
            periods = whole_periods(1.0 / self.rate, sample_time) if np.isfinite(self.rate) and self.rate > 0 \
                else None
            if not periods:
                raise ConfigError(f"sensing.rate: expected a rate [Hz] whose period 1/rate is a whole number (>= 1) "
                                  f"of control periods (control.sample_time = {sample_time} s: "
                                  f"{1 / sample_time:g} Hz, {1 / (2 * sample_time):g} Hz, ...), got {self.rate}")


@dataclass(frozen=True)
class TrueReadings:
    """Noise-free readings (N agents): position, velocity [m, m/s] (world), attitude Z-Y-X [rad],
    gyro [rad/s] and specific force [m/s^2] (body frame)."""

    position: np.ndarray
    velocity: np.ndarray
    attitude: np.ndarray
    gyro: np.ndarray
    specific_force: np.ndarray


class MujocoSensors:
    """The sensors of every quad of a MuJoCo scene (`models/quad.xml`), read at the current state."""

    def __init__(self, scene: Scene, thrust_axes: ThrustAxes):
        """`thrust_axes`: the plant's (`Simulation.thrust_axes`), brought to the current attitude before the
        sensors are computed (the accelerometer feels the thrust)."""
        self.model, self.data = scene.model, scene.data
        self.thrust_axes = thrust_axes
        adr = {}
        for name in MUJOCO_SENSORS:
            ids = [mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_SENSOR, f"quad_{i + 1}/{name}")
                   for i in range(scene.n_agents)]
            if min(ids) < 0:
                raise ConfigError(f"sensing: the robot file has no sensor {name!r} (expected {list(MUJOCO_SENSORS)} "
                                  f"at the IMU site, as in models/quad.xml)")
            width = int(scene.model.sensor_dim[ids[0]])
            adr[name] = scene.model.sensor_adr[ids][:, None] + np.arange(width)
        self._adr = adr

    def read(self, states: AgentStates) -> TrueReadings:
        opt = self.model.opt
        disabled = opt.disableflags
        sensors = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        opt.disableflags = disabled & ~sensors  # the physics steps leave them off (`Simulation`)
        self.thrust_axes.update()
        mujoco.mj_forward(self.model, self.data)
        opt.disableflags = disabled
        s, adr = self.data.sensordata, self._adr
        return TrueReadings(position=s[adr["position"]], velocity=s[adr["velocity"]],
                            attitude=quat_to_euler(s[adr["attitude"]]), gyro=s[adr["gyro"]],
                            specific_force=s[adr["accelerometer"]])


class ModelSensors:
    """The same readings from a thesis model's `AgentStates` (module docstring)."""

    def __init__(self, period: float, gravity: float):
        self.period = period
        self.gravity_vector = np.array([0.0, 0.0, -gravity])
        self._velocity: np.ndarray | None = None

    def read(self, states: AgentStates) -> TrueReadings:
        previous = states.velocity if self._velocity is None else self._velocity
        self._velocity = states.velocity.copy()
        acceleration = (states.velocity - previous) / self.period
        world = acceleration - self.gravity_vector
        specific_force = np.einsum("nji,nj->ni", rotation_matrices(states.euler), world)  # R^T (a - g_vec)
        return TrueReadings(position=states.position.copy(), velocity=states.velocity.copy(),
                            attitude=states.euler.copy(), gyro=states.body_rates.copy(),
                            specific_force=specific_force)


class StateSensing:
    """Sensors, noise and estimator: `estimate(time, true_states)` -> the state the controller gets.
    Keeps every estimate (`estimates()`, the time series `estimated_*`)."""

    def __init__(self, config: SensingConfig, sensors: MujocoSensors | ModelSensors, sample_time: float,
                 gravity: float, seed: int):
        self.config = config
        self.sensors = sensors
        self.noise = config.noise
        self.fix_every = config.fix_every(sample_time)
        self.rng = np.random.default_rng([seed, SENSING_STREAM])
        self.estimator = make_estimator(config.estimator, self.noise, sample_time, gravity)
        self._step = 0
        self._log: dict[str, list[np.ndarray]] = {"position": [], "velocity": [], "euler": []}

    def _noisy(self, value: np.ndarray, sigma: float) -> np.ndarray:
        return value + self.rng.normal(0.0, sigma, value.shape) if sigma > 0 else value.copy()

    def measure(self, time: float, states: AgentStates) -> Readings:
        """The noisy readings at this control instant (a position fix when one is due)."""
        true = self.sensors.read(states)
        n = self.noise
        fix = self._noisy(true.position, n.position) if self._step % self.fix_every == 0 else None
        self._step += 1
        return Readings(time=time, position=fix, velocity=self._noisy(true.velocity, n.velocity),
                        attitude=self._noisy(true.attitude, n.attitude), gyro=self._noisy(true.gyro, n.rate),
                        specific_force=self._noisy(true.specific_force, n.acceleration))

    def estimate(self, time: float, states: AgentStates) -> AgentStates:
        """The controller's state at `time` [s] from the plant's true `states`."""
        seen = self.estimator.update(self.measure(time, states))
        self._log["position"].append(seen.position)
        self._log["velocity"].append(seen.velocity)
        self._log["euler"].append(seen.euler)
        return seen

    def estimates(self) -> dict[str, np.ndarray]:
        """The time series `estimated_position`, `estimated_velocity`, `estimated_euler` (T, N, 3)."""
        return {f"estimated_{k}": np.asarray(v) for k, v in self._log.items()}


def make_sensing(config: SensingConfig | None, plant, sample_time: float, seed: int) -> StateSensing | None:
    """The sensing layer of a scenario flown on `plant` (None: the controller reads the exact state): the
    sensor model its registered capabilities name (`PlantCapabilities.sensors`)."""
    if config is None:
        return None
    gravity = plant.scene.quad.gravity
    sensors = MujocoSensors(plant.scene, plant.thrust_axes) if plant_capabilities(plant.kind).sensors == "mujoco" \
        else ModelSensors(sample_time, gravity)
    return StateSensing(config, sensors, sample_time, gravity, seed)
