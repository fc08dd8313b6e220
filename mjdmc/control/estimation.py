"""What an agent makes of its sensors: the state its controller flies on (`[sensing] estimator`).

Input, per control period delta and for N agents at once (`Readings`, from
`mjdmc.sim.sensing`): a position fix [m] (world frame; only at the fix rate), a velocity [m/s]
(world frame), an attitude (Z-Y-X Euler angles) [rad], the gyro's body rates [rad/s] and the
accelerometer's specific force in the body frame [m/s^2], each with its own white noise.

Estimators (one per agent; every operation is per agent, so the team's estimates are the
agents' own):

* ``"none"``: the readings as they are; the position is the last fix, held between fixes.
* ``"kalman"``: a linear Kalman filter per world axis x, y, z with state [p, v] and the
  accelerometer as input,

      a = R(eta_hat) f + g_vec    (the specific force rotated to the world frame, plus gravity)
      p <- p + v delta + a delta^2 / 2,   v <- v + a delta,
      P <- F P F^T + q [[delta^4/4, delta^3/2], [delta^3/2, delta^2]],

  a being the mean of the last two accelerometer samples (trapezoid), and
  q = sigma_acc^2 + sigma_model^2 (+ (g sigma_att)^2 on x and y: an attitude error tilts the
  rotated specific force), sigma_model = ACCELERATION_MODEL_NOISE; then the velocity reading
  (every period, variance sigma_v^2) and the position fix (when one arrives, sigma_p^2) are
  fused by the standard update.  The attitude has a filter per Euler angle with the gyro as
  input: eta <- eta + delta mean(W(eta)^-1 omega) over the last two gyro samples, variance
  growing by (sigma_rate^2 + ATTITUDE_MODEL_NOISE^2) delta^2, fused with the attitude reading
  (sigma_att^2; angle differences wrapped).  The rates the controller gets are the gyro's
  (W^-1 omega for the Euler rates): the filter does not smooth them.

Both start from the first readings (P0 = the readings' variances).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.errors import ConfigError
from mjdmc.plant.state import AgentStates, body_rates_to_euler_rates

ESTIMATORS = ("none", "kalman")
#: [m/s^2] what the held, sampled accelerometer input misses of the true acceleration (the filter's floor)
ACCELERATION_MODEL_NOISE = 0.05
#: [rad/s] the same for the sampled gyro input of the attitude filter
ATTITUDE_MODEL_NOISE = 0.02
VARIANCE_FLOOR = 1e-12  # a noise-free reading still has a positive variance (the filter stays defined)


@dataclass(frozen=True)
class Readings:
    """What the N agents' sensors read at one control instant (noise included).

    time [s]; position (N, 3) [m] or None when no fix arrived; velocity (N, 3) [m/s];
    attitude (N, 3) Z-Y-X Euler angles [rad]; gyro (N, 3) body rates [rad/s];
    specific_force (N, 3) accelerometer, body frame [m/s^2]."""

    time: float
    position: np.ndarray | None
    velocity: np.ndarray
    attitude: np.ndarray
    gyro: np.ndarray
    specific_force: np.ndarray


@dataclass(frozen=True)
class NoiseLevels:
    """Standard deviations of the readings: position [m], velocity [m/s], attitude [rad],
    rate [rad/s], acceleration [m/s^2]."""

    position: float = 0.0
    velocity: float = 0.0
    attitude: float = 0.0
    rate: float = 0.0
    acceleration: float = 0.0


def rotation_matrices(euler: np.ndarray) -> np.ndarray:
    """(N, 3, 3) R = Rz(psi) Ry(theta) Rx(phi) (3.5), body -> world, of (N, 3) Z-Y-X angles."""
    phi, theta, psi = euler.T
    cf, sf, ct, st, cp, sp = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    return np.stack([np.stack([cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf], axis=-1),
                     np.stack([sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf], axis=-1),
                     np.stack([-st, ct * sf, ct * cf], axis=-1)], axis=1)


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles [rad] wrapped to [-pi, pi)."""
    return (angle + np.pi) % (2 * np.pi) - np.pi


def _states(position: np.ndarray, velocity: np.ndarray, euler: np.ndarray, gyro: np.ndarray) -> AgentStates:
    return AgentStates(position=position.copy(), velocity=velocity.copy(), euler=euler.copy(),
                       euler_rates=body_rates_to_euler_rates(euler, gyro), body_rates=gyro.copy())


class PassThrough:
    """`estimator = "none"`: the readings as the state; the position is the last fix, held."""

    def __init__(self, noise: NoiseLevels, period: float, gravity: float):
        self._fix: np.ndarray | None = None

    def update(self, readings: Readings) -> AgentStates:
        if readings.position is not None:
            self._fix = readings.position.copy()
        if self._fix is None:
            raise ConfigError("sensing.rate: the first control step has no position fix")
        return _states(self._fix, readings.velocity, readings.attitude, readings.gyro)


class KalmanEstimator:
    """`estimator = "kalman"`: per agent, a linear Kalman filter per world axis (position, velocity;
    accelerometer input) and per Euler angle (gyro input), module docstring."""

    def __init__(self, noise: NoiseLevels, period: float, gravity: float):
        self.noise, self.dt, self.gravity = noise, float(period), float(gravity)
        base = noise.acceleration ** 2 + ACCELERATION_MODEL_NOISE ** 2
        tilt = (gravity * noise.attitude) ** 2
        self.q = np.array([base + tilt, base + tilt, base])  # per axis x, y, z [m^2/s^4]
        self.r_position = max(noise.position ** 2, VARIANCE_FLOOR)
        self.r_velocity = max(noise.velocity ** 2, VARIANCE_FLOOR)
        self.r_attitude = max(noise.attitude ** 2, VARIANCE_FLOOR)
        self.q_attitude = (noise.rate ** 2 + ATTITUDE_MODEL_NOISE ** 2) * self.dt ** 2
        self.gravity_vector = np.array([0.0, 0.0, -gravity])
        self.p = self.v = self.eta = None
        self._accel = self._eta_rate = None

    def _world_acceleration(self, euler: np.ndarray, specific_force: np.ndarray) -> np.ndarray:
        return np.einsum("nij,nj->ni", rotation_matrices(euler), specific_force) + self.gravity_vector

    def update(self, readings: Readings) -> AgentStates:
        if self.p is None:
            return self._start(readings)
        dt = self.dt
        # attitude: predict with the gyro, fuse the attitude reading
        eta_rate = body_rates_to_euler_rates(self.eta, readings.gyro)
        self.eta = self.eta + dt * 0.5 * (self._eta_rate + eta_rate)
        self.P_eta = self.P_eta + self.q_attitude
        gain = self.P_eta / (self.P_eta + self.r_attitude)
        self.eta = wrap_angle(self.eta + gain * wrap_angle(readings.attitude - self.eta))
        self.P_eta = (1 - gain) * self.P_eta
        self._eta_rate = body_rates_to_euler_rates(self.eta, readings.gyro)
        # translation: predict with the accelerometer (trapezoid of the last two samples)
        accel = self._world_acceleration(self.eta, readings.specific_force)
        a = 0.5 * (self._accel + accel)
        self._accel = accel
        self.p = self.p + self.v * dt + 0.5 * a * dt * dt
        self.v = self.v + a * dt
        q = self.q
        Ppp = self.Ppp + 2 * dt * self.Ppv + dt * dt * self.Pvv + q * dt ** 4 / 4
        Ppv = self.Ppv + dt * self.Pvv + q * dt ** 3 / 2
        Pvv = self.Pvv + q * dt * dt
        # the velocity reading (H = [0 1])
        s = Pvv + self.r_velocity
        kp, kv = Ppv / s, Pvv / s
        innovation = readings.velocity - self.v
        self.p, self.v = self.p + kp * innovation, self.v + kv * innovation
        Ppp, Ppv, Pvv = Ppp - kp * Ppv, (1 - kv) * Ppv, (1 - kv) * Pvv
        # the position fix (H = [1 0]), when one arrived
        if readings.position is not None:
            s = Ppp + self.r_position
            kp, kv = Ppp / s, Ppv / s
            innovation = readings.position - self.p
            self.p, self.v = self.p + kp * innovation, self.v + kv * innovation
            Ppp, Ppv, Pvv = (1 - kp) * Ppp, (1 - kp) * Ppv, Pvv - kv * Ppv
        self.Ppp, self.Ppv, self.Pvv = Ppp, Ppv, Pvv
        return _states(self.p, self.v, self.eta, readings.gyro)

    def _start(self, readings: Readings) -> AgentStates:
        if readings.position is None:
            raise ConfigError("sensing.rate: the first control step has no position fix")
        shape = readings.position.shape
        self.p, self.v, self.eta = readings.position.copy(), readings.velocity.copy(), readings.attitude.copy()
        self.Ppp = np.full(shape, self.r_position)
        self.Ppv = np.zeros(shape)
        self.Pvv = np.full(shape, self.r_velocity)
        self.P_eta = np.full(shape, self.r_attitude)
        self._eta_rate = body_rates_to_euler_rates(self.eta, readings.gyro)
        self._accel = self._world_acceleration(self.eta, readings.specific_force)
        return _states(self.p, self.v, self.eta, readings.gyro)


def make_estimator(kind: str, noise: NoiseLevels, period: float, gravity: float) -> PassThrough | KalmanEstimator:
    """The estimator `kind` (one of ESTIMATORS) for readings of `noise` every `period` [s]."""
    if kind == "none":
        return PassThrough(noise, period, gravity)
    if kind == "kalman":
        return KalmanEstimator(noise, period, gravity)
    raise ConfigError(f"sensing.estimator: expected one of {list(ESTIMATORS)}, got {kind!r}")
