"""Air: wind and gusts, body and rotor drag, ground effect and downwash (`[physics]`, MuJoCo only).

    [physics]
    wind = [3.0, 0.0, 0.0]   # [m/s] mean wind, world frame
    gust = 1.0               # [m/s] std. dev. of the gust on each axis (Gauss-Markov, seeded)
    gust_time = 1.0          # [s]   correlation time of the gust (beyond the issue's keys)
    drag = true              # linear rotor drag
    ground_effect = true     # extra thrust near the ground
    downwash = true          # the air a quad blows down on a quad below it

All off by default: the quads fly in a vacuum.  Every force is set in
`data.xfrc_applied` (world frame, at each quad's centre of mass) before every physics step,
from the state and rotor forces of that instant (`Simulation.before_step`).

**Wind and body drag** (on when `wind`, `gust` or `drag` is set): MuJoCo's own fluid model,
`opt.density` = AIR_DENSITY (1.204 kg/m^3, dry air at 20 C, 1 atm) and `opt.viscosity` =
AIR_VISCOSITY (1.81e-5 Pa s), on every quad body's inertia box (MuJoCo's default
`fluidshape = "none"`: quadratic drag -2 rho r_j r_k |v_i| v_i on each axis i of the box of
the same inertia, here half-sizes 0.2375, 0.2375, 0.0436 m: 0.025 v^2 N sideways, 0.136 v^2 N
vertically, plus the viscous terms), with the velocity relative to `opt.wind`.  The gust is a
first-order Gauss-Markov process per axis, the same everywhere (its scale is taken larger than
the formation): g <- g e^(-h/tau) + gust sqrt(1 - e^(-2h/tau)) xi each physics step h,
stationary from t = 0, draws from default_rng([seed, GUST_STREAM]); `opt.wind` = wind + g.

**Rotor drag** (`drag = true`): the linear rotor drag of gym-pybullet-drones (Panerati et al.,
"Learning to Fly", IROS 2021; `BaseAviary._drag`, coefficients identified on the Crazyflie 2.x
by Forster, "System Identification of the Crazyflie 2.0 Nano Quadrocopter", ETH Zurich 2015):
F = -k_D (sum of the rotor speeds) v_air, k_D = (9.1785e-7, 9.1785e-7, 10.311e-7) kg/rad in the
body axes.  We scale it to our quad by dynamic similarity: the Crazyflie's drag per unit mass
at hover, D = k_D (4 omega_hover) / m_cf = (0.206, 0.206, 0.231) 1/s (m_cf = 0.027 kg,
omega_hover = 1515 rad/s), times our mass, and the rotor speeds' sum through omega ~ sqrt(f):

    F = -m (sum_i sqrt(f_i / f_hover) / 4) R diag(D) R^T (v - w),   f_hover = m g / 4.

**Ground effect** (`ground_effect = true`): gym-pybullet-drones' per-rotor model
(`BaseAviary._groundEffect`, after the analytical model compared in Shi et al., "Neural Lander",
ICRA 2019): each rotor's thrust f_i grows by f_i C_ge (r / (4 h_i))^2, C_ge = 11.36859, r the
rotor radius (our discs, 0.12 m), h_i the rotor's height above the ground, clipped below at
h_clip = r/4 sqrt(15 C_ge / 4) (0.196 m for r = 0.12 m), applied at the rotor along the body
z axis (so it also torques the body), and only while the quad is upright.  It depends on the
rotor only through r / h, so it carries over to our quad unchanged.

**Downwash** (`downwash = true`): gym-pybullet-drones' model (`BaseAviary._downwash`, fitted by
the Dynamic Systems Lab (SiQi Zhou) on Crazyflies; the downwash that Preiss et al.,
"Downwash-Aware Trajectory Planning for Large Quadrotor Teams", IROS 2017, keep out of as an
ellipsoid around each Crazyflie): a quad j above a quad i (dz = z_j - z_i > 0, horizontal
distance dxy < 10 m) pushes i down by

    alpha exp(-(dxy / beta)^2 / 2),  alpha = C1 (r_cf / (4 dz))^2,  beta = C2 dz + C3,

C1 = 2267.18 N, C2 = 0.16, C3 = -0.11 m, r_cf = 0.0231348 m (the Crazyflie's propeller).  We
scale the force by our weight over the Crazyflie's (m / m_cf: the downwash-to-weight ratio is
the fitted one, distances in metres as fitted) and by the upper quad's thrust over its weight
(a quad whose rotors stop blows nothing; gym-pybullet-drones does not do this).  At dz = 2 m:
alpha = 1.40 N (7 % of our weight) with a width beta = 0.21 m; 10 m to the side: none.  The
fit is singular at dz = -C3 / C2 = 0.69 m (beta = 0): there, and below it, where the width
|beta| is a few centimetres, it is an extrapolation (two quads that close vertically are
already closer than 2 r_s = 1.5 m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjdmc.errors import ConfigError
from mjdmc.settings import BOOLEAN, NUMBER, VECTOR3, check_fields, setting
from mjdmc.plant.scene import Scene
from mjdmc.sim.plant import plant_capabilities
from mjdmc.lazy import lazy_module

mujoco = lazy_module("mujoco")

AIR_DENSITY = 1.204  # [kg/m^3] dry air at 20 C and 101.325 kPa
AIR_VISCOSITY = 1.81e-5  # [Pa s] dry air at 20 C
GUST_STREAM = 3  # the second entry of the seed sequence of the gust
# gym-pybullet-drones' Crazyflie 2.x (assets/cf2x.urdf, BaseAviary)
CF_MASS = 0.027  # [kg]
CF_GRAVITY = 9.8  # [m/s^2] (gym-pybullet-drones' value)
CF_KF = 3.16e-10  # [N/rpm^2]
CF_PROP_RADIUS = 0.0231348  # [m]
CF_DRAG = np.array([9.1785e-7, 9.1785e-7, 10.311e-7])  # [kg/rad] per (rad/s) of summed rotor speed
GROUND_EFFECT_COEFF = 11.36859
DOWNWASH_C1, DOWNWASH_C2, DOWNWASH_C3 = 2267.18, 0.16, -0.11  # [N], [-], [m]
DOWNWASH_RANGE = 10.0  # [m] horizontal distance beyond which gym-pybullet-drones ignores a quad above
#: the Crazyflie's hover rotor speed [rad/s] and its mass-normalised rotor drag at hover [1/s]
CF_HOVER_SPEED = 2 * np.pi / 60 * np.sqrt(CF_MASS * CF_GRAVITY / (4 * CF_KF))
DRAG_PER_MASS = CF_DRAG * 4 * CF_HOVER_SPEED / CF_MASS


@dataclass(frozen=True)
class AeroConfig:
    """The air of `[physics]` (module docstring): wind [m/s] (3,), gust [m/s], gust_time [s], and
    the rotor drag, ground effect and downwash switches."""

    wind: tuple[float, float, float] = setting((0.0, 0.0, 0.0), VECTOR3, "a steady wind (MuJoCo only)", unit="m/s",
                                               magnitude=True)
    gust: float = setting(0.0, NUMBER, "std. dev. of seeded gusts on the wind (MuJoCo only)", unit="m/s",
                          range="[0, inf)", magnitude=True)
    gust_time: float = setting(1.0, NUMBER, "the gusts' correlation time", unit="s", range="(0, inf)")
    drag: bool = setting(False, BOOLEAN, "linear rotor drag (MuJoCo only)")
    ground_effect: bool = setting(False, BOOLEAN, "the rotors' ground effect (MuJoCo only)")
    downwash: bool = setting(False, BOOLEAN, "the downwash of the quads above (MuJoCo only)")

    @property
    def air(self) -> bool:
        """Whether MuJoCo's fluid model is on (wind, gust or drag set)."""
        return any(self.wind) or self.gust > 0 or self.drag

    @property
    def enabled(self) -> bool:
        return self.air or self.ground_effect or self.downwash

    def validate(self, plant: str) -> None:
        """One-line `ConfigError` naming `physics.<key>`, also when the registered plant `plant` cannot fly
        what is asked (`PlantCapabilities.air`, and `ground` for the ground effect)."""
        if len(self.wind) != 3 or not all(np.isfinite(self.wind)):
            raise ConfigError(f"physics.wind: expected [vx, vy, vz] in m/s, got {list(self.wind)}")
        check_fields(self, "physics")
        can = plant_capabilities(plant)
        asked = (("wind", any(self.wind), can.air), ("gust", self.gust > 0, can.air), ("drag", self.drag, can.air),
                 ("ground_effect", self.ground_effect, can.air and can.ground),
                 ("downwash", self.downwash, can.air))
        missing = next((key for key, on, flown in asked if on and not flown), None)
        if missing is not None:
            what = "air and a ground" if missing == "ground_effect" else "air"
            raise ConfigError(f"physics.{missing}: needs plant = \"mujoco\" or another plant with {what}, got "
                              f"plant = {plant!r}, which has none")


def quat_matrices(quat: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices (body -> world) of (N, 4) unit quaternions (w, x, y, z)."""
    w, x, y, z = quat.T
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1)], axis=1)


def downwash_forces(position: np.ndarray, thrust_ratio: np.ndarray, mass: float) -> np.ndarray:
    """(N,) downward force [N] on each quad from the quads above it (module docstring); positions
    (N, 3) [m], thrust_ratio (N,) each quad's thrust over its weight."""
    z, xy = position[:, 2], position[:, :2]
    dz = z[None, :] - z[:, None]  # [i, j]: how far j is above i
    below, above = np.nonzero(dz > 0)
    force = np.zeros(len(position))
    if len(below) == 0:
        return force
    h = dz[below, above]
    d = xy[below] - xy[above]
    dxy = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)
    beta = DOWNWASH_C2 * h + DOWNWASH_C3
    near = (dxy < DOWNWASH_RANGE) & (beta != 0)
    alpha = DOWNWASH_C1 * (CF_PROP_RADIUS / (4 * h)) ** 2 * (mass / CF_MASS) * thrust_ratio[above]
    push = np.where(near, alpha * np.exp(-0.5 * (dxy / np.where(near, beta, 1.0)) ** 2), 0.0)
    np.add.at(force, below, push)
    return force


class Aerodynamics:
    """Sets the air's forces on every quad before each physics step (`before_step`)."""

    def __init__(self, scene: Scene, config: AeroConfig, seed: int):
        self.scene, self.config = scene, config
        model, data = scene.model, scene.data
        quad = scene.quad
        self.mass, self.gravity = quad.mass, quad.gravity
        self.hover_rotor = quad.mass * quad.gravity / 4
        self.f_max = quad.max_rotor_force
        self.ground_z = -quad.rest_height
        self.rotor_offsets = np.asarray(quad.rotor_positions, dtype=float)  # (4, 3) body frame [m]
        disc = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "quad_1/disc1")
        self.rotor_radius = float(model.geom_size[disc, 0]) if disc >= 0 else 0.12
        self.ground_clip = self.rotor_radius / 4 * np.sqrt(15 * GROUND_EFFECT_COEFF / 4)
        self._qpos, self._qvel, self._ctrl = data.qpos, data.qvel, data.ctrl
        self._pos = scene.qpos_adr[:, None] + np.arange(3)
        self._quat = scene.qpos_adr[:, None] + np.arange(3, 7)
        self._vel = scene.qvel_adr[:, None] + np.arange(3)
        self._motors = scene.actuator_ids
        # the bodies that carry the mass: xfrc_applied acts at a body's own centre of mass, and the
        # attachment frames (`scene.body_ids`) are massless, their "centre of mass" elsewhere
        self._bodies = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"quad_{i + 1}/body")
                                 for i in range(scene.n_agents)])
        if self._bodies.min() < 0:
            raise ConfigError("physics: the robot file has no body named \"body\" (expected as in models/quad.xml)")
        self._h = float(model.opt.timestep)
        self._wind = np.asarray(config.wind, dtype=float)
        self.rng = np.random.default_rng([seed, GUST_STREAM])
        self._gust = self.rng.normal(0.0, config.gust, 3) if config.gust > 0 else np.zeros(3)
        self._decay = np.exp(-self._h / config.gust_time)
        self._spread = config.gust * np.sqrt(1 - self._decay ** 2)
        self._forces_on = config.drag or config.ground_effect or config.downwash
        if config.air:
            model.opt.density = AIR_DENSITY
            model.opt.viscosity = AIR_VISCOSITY
            model.opt.wind[:] = self._wind + self._gust
        self.largest_downwash = 0.0  # [N] the largest downwash force on any quad during the run

    @property
    def wind_now(self) -> np.ndarray:
        """The wind at this instant [m/s], gust included."""
        return self._wind + self._gust

    def before_step(self) -> None:
        """Update the gust and write every quad's external wrench for the coming physics step.  (Written
        out on the quaternion's components: this runs before every physics step.)"""
        cfg, model, data = self.config, self.scene.model, self.scene.data
        if cfg.gust > 0:
            self._gust = self._gust * self._decay + self._spread * self.rng.standard_normal(3)
            model.opt.wind[:] = self._wind + self._gust
        if not self._forces_on:
            return
        position = self._qpos[self._pos]
        w, x, y, z = self._qpos[self._quat].T
        # the body axes in the world frame (the columns of R) and R's last row
        x_axis = np.column_stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)])
        y_axis = np.column_stack([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)])
        z_axis = np.column_stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
        rotors = np.clip(self._ctrl[self._motors], 0.0, self.f_max)  # (N, 4) [N]
        force = np.zeros((len(position), 3))
        torque = np.zeros((len(position), 3))
        if cfg.drag:  # -m s R diag(d, d, d_z) R^T v = -m s (d v + (d_z - d) z_b (z_b . v))
            speed = np.sqrt(rotors / self.hover_rotor).sum(axis=1) / 4  # rotor speeds' sum over hover's
            air = self._qvel[self._vel] - self.wind_now
            d, dz = DRAG_PER_MASS[0], DRAG_PER_MASS[2]
            along = (z_axis * air).sum(axis=1)
            force -= (self.mass * speed)[:, None] * (d * air + (dz - d) * along[:, None] * z_axis)
        if cfg.ground_effect:
            r = self.rotor_offsets  # (4, 3) body frame
            row = np.column_stack([x_axis[:, 2], y_axis[:, 2], z_axis[:, 2]])  # R's last row
            height = np.maximum(position[:, 2:3] + row @ r.T - self.ground_z, self.ground_clip)  # (N, 4)
            extra = rotors * GROUND_EFFECT_COEFF * (self.rotor_radius / (4 * height)) ** 2
            extra *= (z_axis[:, 2] > 0)[:, None]  # upright only
            force += extra.sum(axis=1)[:, None] * z_axis
            # sum_i (R r_i) x (z_b f_i) = R sum_i f_i (r_iy, -r_ix, 0)
            torque += (extra @ r[:, 1])[:, None] * x_axis - (extra @ r[:, 0])[:, None] * y_axis
        if cfg.downwash:
            down = downwash_forces(position, rotors.sum(axis=1) / (self.mass * self.gravity), self.mass)
            force[:, 2] -= down
            self.largest_downwash = max(self.largest_downwash, float(down.max()))
        data.xfrc_applied[self._bodies, :3] = force
        data.xfrc_applied[self._bodies, 3:] = torque
