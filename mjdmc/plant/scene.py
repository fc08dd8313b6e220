"""Compose a multi-quad scene with dm_control's PyMJCF and compile it.

World frame: z up, gravity -z.  The ground plane lies at z = -rest_height, so
an agent whose centre of mass is at z = 0 stands on its landing gear: the
thesis' start poses (x, y, 0, psi) are used unchanged.

Every name lookup happens here, once.  `Scene` carries integer handles
(qpos/qvel addresses, actuator ids, geom-to-agent maps) so the loop never
searches by name.

Obstacles are spheres.  A static one is a geom of the world body; a moving
one (a nonzero `velocity`) is the geom of a mocap body, a kinematic body
that the plant moves to c + v t before every physics step
(`mjdmc.sim.moving_obstacles`): it pushes what it meets and nothing pushes it.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from mjdmc.errors import ConfigError, SimulationError
from mjdmc.lazy import lazy_module
from mjdmc.plant.quad import DEFAULT_QUAD_XML, ROTOR_NAMES, QuadParams, params_from_model
from mjdmc.plant.rotors import joint_transmission

from mjdmc.settings import NUMBER, VECTOR3, setting

if TYPE_CHECKING:
    from dm_control import mjcf

mujoco = lazy_module("mujoco")

GROUND_HALF_SIZE = 200.0  # [m]


@contextmanager
def _headless_pymjcf_import() -> Iterator[None]:
    """MUJOCO_GL = "disable" inside the block if it is unset, and unset again after it."""
    if "MUJOCO_GL" in os.environ:
        yield
        return
    os.environ["MUJOCO_GL"] = "disable"
    try:
        yield
    finally:
        os.environ.pop("MUJOCO_GL", None)


@functools.cache
def pymjcf() -> ModuleType:
    """dm_control's PyMJCF (`dm_control.mjcf`), imported quiet on a headless machine, os.environ left as it was.

    dm_control picks its OpenGL backend once, when imported, from MUJOCO_GL; unset, it loads GLFW, which
    warns without a display.  PyMJCF is imported with MUJOCO_GL = "disable" when the user has not set it
    (mjdmc never renders through dm_control), and the variable is removed again afterwards.  MuJoCo is
    imported before, under the user's environment: MuJoCo's own renderer reads MUJOCO_GL when MuJoCo is
    imported, so `mujoco.Renderer` works as the user's MUJOCO_GL says (docs/plant.md, "Headless")."""
    mujoco.mj_version()  # executes MuJoCo's import, if it has not run yet
    with _headless_pymjcf_import():
        from dm_control import mjcf as module
    return module


@dataclass(frozen=True)
class Obstacle:
    """A sphere obstacle: its centre at t = 0 [m], radius [m] and constant velocity [m/s] (zero: static);
    at time t its centre is center + velocity t."""

    center: tuple[float, float, float] = setting(kind=VECTOR3, doc="the sphere's centre at t = 0", unit="m",
                                                 magnitude=True, required=True)
    radius: float = setting(kind=NUMBER, doc="the sphere's radius", unit="m", magnitude=True, required=True,
                            rule="positive; no start inside the sphere")
    velocity: tuple[float, float, float] = setting((0.0, 0.0, 0.0), VECTOR3, "its constant velocity (0: static)",
                                                   unit="m/s")

    @property
    def moving(self) -> bool:
        return any(v != 0 for v in self.velocity)


@dataclass(frozen=True)
class SceneConfig:
    """What to put in the scene.

    Attributes:
        starts: one (x, y, z, psi) start pose per agent [m, m, m, rad]; z is
            the centre of mass height, 0 meaning standing on the ground.
        obstacles: spheres, static or moving at constant velocity.
        timestep: physics timestep [s].
        safety_radius: if set, draw a translucent, non-colliding sphere of
            this radius [m] around each quad (viewing only).
        quad_xml: the robot file.
    """

    starts: tuple[tuple[float, float, float, float], ...]
    obstacles: tuple[Obstacle, ...] = ()
    timestep: float = 0.002
    safety_radius: float | None = None
    quad_xml: Path = DEFAULT_QUAD_XML


@dataclass
class Scene:
    """A compiled scene and the integer handles the loop needs.

    Attributes:
        model, data: the MuJoCo model and its data.
        quad: the physical constants of one quad (all agents are identical).
        starts: (N, 4) start poses.
        obstacle_centers: (M, 3) [m] at t = 0; obstacle_radii: (M,) [m];
        obstacle_velocities: (M, 3) [m/s] (zero rows: static spheres).
        obstacle_mocap: (M,) the mocap index of each moving sphere's body, -1 for a static one.
        body_ids: (N,) body id of each quad.
        qpos_adr: (N,) address of each free joint's qpos (pos[3], quat[4]).
        qvel_adr: (N,) address of each free joint's qvel (linvel[3] world,
            angvel[3] body).
        actuator_ids: (N, 4) motor ids, rotors 1..4.
        geom_agent: (ngeom,) agent index owning each geom, -1 if none.
        geom_obstacle: (ngeom,) obstacle index of each geom, -1 if none.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    quad: QuadParams
    starts: np.ndarray
    obstacle_centers: np.ndarray
    obstacle_radii: np.ndarray
    body_ids: np.ndarray
    qpos_adr: np.ndarray
    qvel_adr: np.ndarray
    actuator_ids: np.ndarray
    geom_agent: np.ndarray
    geom_obstacle: np.ndarray
    mjcf_model: mjcf.RootElement = field(repr=False)
    obstacle_velocities: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    obstacle_mocap: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    @property
    def n_agents(self) -> int:
        return len(self.body_ids)

    @property
    def moving_obstacles(self) -> np.ndarray:
        """Indices of the spheres that move."""
        return np.flatnonzero(np.any(self.obstacle_velocities != 0, axis=1))

    def obstacle_centers_at(self, time) -> np.ndarray:
        """The spheres' centres [m] at `time` [s]: (M, 3), or (S, M, 3) for S times; the static ones
        are their `obstacle_centers` exactly."""
        t = np.asarray(time, dtype=float)
        if not len(self.moving_obstacles):
            return np.broadcast_to(self.obstacle_centers, (*t.shape, *self.obstacle_centers.shape))
        return self.obstacle_centers + self.obstacle_velocities * t[..., None, None]


def _validate(config: SceneConfig, quad: QuadParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    starts = np.asarray(config.starts, dtype=float)
    if starts.ndim != 2 or starts.shape[0] < 1:
        raise ConfigError(f"agents: expected at least 1 agent, got {starts.shape[0] if starts.ndim == 2 else 0}")
    if starts.shape[1] != 4:
        raise ConfigError(f"agents.start: expected [x, y, z, psi] (4 numbers), got {starts.shape[1]}")
    if not np.all(np.isfinite(starts)):
        raise ConfigError("agents.start: expected finite numbers")
    if np.any(starts[:, 2] < 0):
        i = int(np.argmin(starts[:, 2]))
        raise ConfigError(f"agents.{i + 1}.start: z = {starts[i, 2]} is below the ground (expected >= 0)")
    min_gap = 2 * quad.radius
    diff = starts[:, None, :3] - starts[None, :, :3]
    dist = np.linalg.norm(diff, axis=-1)
    np.fill_diagonal(dist, np.inf)
    if np.any(dist < min_gap):
        i, j = np.unravel_index(np.argmin(dist), dist.shape)
        raise ConfigError(
            f"agents.{i + 1}.start and agents.{j + 1}.start are {dist[i, j]:.3f} m apart "
            f"(expected at least {min_gap:.3f} m, twice the quad's radius)")
    centers = np.array([o.center for o in config.obstacles], dtype=float).reshape(-1, 3)
    radii = np.array([o.radius for o in config.obstacles], dtype=float)
    velocities = np.array([o.velocity for o in config.obstacles], dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(velocities)):
        k = int(np.flatnonzero(~np.isfinite(velocities).all(axis=1))[0])
        raise ConfigError(f"obstacles.{k + 1}.velocity: expected finite numbers [m/s], got {velocities[k].tolist()}")
    for k, r in enumerate(radii):
        if not np.isfinite(r) or r <= 0:
            raise ConfigError(f"obstacles.{k + 1}.radius: expected a positive number, got {r}")
    if not np.all(np.isfinite(centers)):
        k = int(np.flatnonzero(~np.isfinite(centers).all(axis=1))[0])
        raise ConfigError(f"obstacles.{k + 1}.center: expected finite numbers [m], got {centers[k].tolist()}")
    if len(radii):
        gap = np.linalg.norm(starts[:, None, :3] - centers[None], axis=-1) - radii - quad.radius
        if np.any(gap < 0):
            i, k = np.unravel_index(np.argmin(gap), gap.shape)
            raise ConfigError(
                f"agents.{i + 1}.start {starts[i, :3].tolist()} is inside obstacles.{k + 1} "
                f"(centre {centers[k].tolist()}, radius {radii[k]})")
    if not (config.timestep > 0):
        raise ConfigError(f"physics.timestep: expected a positive number, got {config.timestep}")
    return starts, centers, radii, velocities


def _yaw_quat(psi: float) -> list[float]:
    return [float(np.cos(psi / 2)), 0.0, 0.0, float(np.sin(psi / 2))]


def _build_mjcf(config: SceneConfig, quad: QuadParams, starts: np.ndarray, centers: np.ndarray,
                radii: np.ndarray, velocities: np.ndarray) -> mjcf.RootElement:
    """The validated scene as a PyMJCF tree (uncompiled)."""
    mjcf = pymjcf()
    root = mjcf.RootElement(model="mjdmc_scene")
    root.option.timestep = config.timestep
    root.option.gravity = [0, 0, -quad.gravity]
    root.visual.headlight.ambient = [0.4, 0.4, 0.4]
    root.asset.add("texture", name="grid", type="2d", builtin="checker", width=512, height=512,
                   rgb1=[0.25, 0.3, 0.35], rgb2=[0.3, 0.35, 0.4])
    root.asset.add("material", name="grid", texture="grid", texrepeat=[100, 100])
    root.worldbody.add("light", pos=[0, 0, 50], dir=[0, 0, -1], directional=True)
    root.worldbody.add("geom", name="ground", type="plane", material="grid",
                       size=[GROUND_HALF_SIZE, GROUND_HALF_SIZE, 0.1],
                       pos=[0, 0, -quad.rest_height], contype=1, conaffinity=1)
    for k, (c, r, v) in enumerate(zip(centers, radii, velocities)):
        sphere = dict(name=f"obstacle_{k + 1}", type="sphere", size=[float(r)], rgba=[0.2, 0.7, 0.3, 1], contype=1,
                      conaffinity=1)
        if np.any(v != 0):  # a kinematic body, moved by the plant
            body = root.worldbody.add("body", name=f"obstacle_{k + 1}_body", mocap=True, pos=c.tolist())
            body.add("geom", **sphere)
        else:
            root.worldbody.add("geom", pos=c.tolist(), **sphere)
    robot_xml = Path(config.quad_xml).read_text()
    for i, start in enumerate(starts):
        # PyMJCF attaches a model only once: parse a fresh copy per agent
        quad_model = mjcf.from_xml_string(robot_xml)
        quad_model.model = f"quad_{i + 1}"
        # the robot file's own <option> would otherwise win over the scene's when attached
        quad_model.option.timestep = config.timestep
        quad_model.option.gravity = [0, 0, -quad.gravity]
        if config.safety_radius:
            quad_model.worldbody.body["body"].add(
                "geom", name="safety", type="sphere", size=[config.safety_radius],
                contype=0, conaffinity=0, group=1, mass=0, rgba=[1, 0.5, 0, 0.12])
        frame = root.attach(quad_model)
        frame.pos = start[:3].tolist()
        frame.quat = _yaw_quat(start[3])
        # the rotors act on the free joint (O(1) per motor; a site transmission costs O(nv)): mjdmc.plant.rotors
        joint_transmission(quad_model, frame.add("freejoint", name="free"))
    return root


def build_scene(config: SceneConfig, quad: QuadParams | None = None) -> Scene:
    """Build, compile and index the scene described by `config`."""
    if quad is None:
        quad = params_from_model(mujoco.MjModel.from_xml_path(str(config.quad_xml)))
    starts, centers, radii, velocities = _validate(config, quad)
    root = _build_mjcf(config, quad, starts, centers, radii, velocities)
    model = mujoco.MjModel.from_xml_string(root.to_xml_string())
    if model.opt.timestep != config.timestep:
        raise SimulationError(f"scene compiled with timestep {model.opt.timestep} s, expected {config.timestep} s")
    data = mujoco.MjData(model)
    n = len(config.starts)
    name = lambda obj, s: mujoco.mj_name2id(model, obj, s)  # noqa: E731
    body_ids = np.array([name(mujoco.mjtObj.mjOBJ_BODY, f"quad_{i + 1}/") for i in range(n)])
    joint_ids = [model.body_jntadr[b] for b in body_ids]
    actuator_ids = np.array([[name(mujoco.mjtObj.mjOBJ_ACTUATOR, f"quad_{i + 1}/{r}") for r in ROTOR_NAMES]
                             for i in range(n)])
    # every geom whose root body is an agent's attachment frame belongs to that agent
    agent_of_body = np.full(model.nbody, -1)
    agent_of_body[body_ids] = np.arange(n)
    geom_agent = agent_of_body[model.body_rootid[model.geom_bodyid]]
    geom_obstacle = np.full(model.ngeom, -1)
    mocap = np.full(len(radii), -1)
    for k in range(len(config.obstacles)):
        geom = name(mujoco.mjtObj.mjOBJ_GEOM, f"obstacle_{k + 1}")
        geom_obstacle[geom] = k
        if np.any(velocities[k] != 0):
            mocap[k] = model.body_mocapid[model.geom_bodyid[geom]]
    mujoco.mj_forward(model, data)
    return Scene(model=model, data=data, quad=quad, starts=starts, obstacle_centers=centers,
                 obstacle_radii=radii, body_ids=body_ids,
                 qpos_adr=model.jnt_qposadr[joint_ids].copy(), qvel_adr=model.jnt_dofadr[joint_ids].copy(),
                 actuator_ids=actuator_ids, geom_agent=geom_agent, geom_obstacle=geom_obstacle,
                 mjcf_model=root, obstacle_velocities=velocities, obstacle_mocap=mocap)
