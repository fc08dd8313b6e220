"""The rotors in a scene: motors on each quad's free joint whose thrust follows the body's z axis (ours).

The robot file (`models/quad.xml`) declares each rotor as a motor on an unrotated site: a thrust
g f along the site's z axis and a reaction torque c f about it, f the command in the motor's
`ctrlrange` [N].  MuJoCo computes a site transmission's moment from the site's Jacobian, O(nv)
per motor and step, so N quads (4N motors, 6N dofs) would cost O(N^2) per physics step
(BENCHMARKS.md, "The physics at large N").  In the scene each motor acts on its quad's free joint (`joint_transmission`), whose moment is the gear itself,
on the free joint's dofs (translation in the world frame, rotation in the body frame):

    gear = (g z_b, g p_y, -g p_x, c),

z_b the body's z axis in the world frame and p the site's position in the body frame (the
body origin is the joint's anchor): the site motor's generalized force, p x (g f e_z) + c f e_z
about the anchor.  The rotation part is constant; `ThrustAxes.update` writes g z_b from each
free joint's quaternion, normalised as MuJoCo normalises it, before every physics step
(`mjdmc.sim.stepping.Simulation.advance`).  Against the site motors: the same generalized
forces to rounding (3.6e-15 N on a tilted pair, tests/test_rotors.py).
"""

from __future__ import annotations

import numpy as np

from mjdmc.errors import ConfigError
from mjdmc.lazy import njit_on_first_call

#: how close to 1 a quaternion's norm must be for MuJoCo to leave it unnormalised (mjMINVAL)
_MINVAL = 1e-15


#: the gear MuJoCo gives an actuator that writes none: a force along the site's x axis
MUJOCO_DEFAULT_GEAR = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def joint_transmission(robot, free_joint) -> None:
    """Move every motor of the PyMJCF `robot` (one quad, attached under `free_joint`) from its site to
    `free_joint`, with the gear of the module docstring at the upright pose (z_b = e_z).  The site must
    be unrotated, in a body at the robot's origin, and the gear (0, 0, g, 0, 0, c)."""
    for motor in robot.find_all("actuator"):
        site = motor.site
        gear = MUJOCO_DEFAULT_GEAR if motor.gear is None else np.asarray(motor.gear, dtype=float)
        if site is None or any(getattr(site, k) is not None for k in ("quat", "euler", "axisangle", "xyaxes",
                                                                       "zaxis")):
            raise ConfigError(f"quad model: rotor {motor.name!r}: expected a motor on an unrotated site")
        body = site.parent
        if body.pos is not None and np.any(np.asarray(body.pos) != 0) or any(
                getattr(body, k) is not None for k in ("quat", "euler", "axisangle", "xyaxes", "zaxis")):
            raise ConfigError(f"quad model: rotor {motor.name!r}: its site's body must sit at the robot's origin, "
                              "unrotated")
        if len(gear) != 6 or np.any(gear[[0, 1, 3, 4]] != 0):
            raise ConfigError(f"quad model: rotor {motor.name!r}: expected gear (0, 0, g, 0, 0, c), got "
                              f"{gear.tolist()}")
        p = np.zeros(3) if site.pos is None else np.asarray(site.pos, dtype=float)
        g, c = gear[2], gear[5]
        motor.site = None
        motor.joint = free_joint
        motor.gear = [0.0, 0.0, g, g * p[1], -g * p[0], c]


class ThrustAxes:
    """Keeps every motor's thrust along its quad's body z axis: call `update()` before each `mj_step`."""

    def __init__(self, scene):
        """`scene`: a `mjdmc.plant.scene.Scene` (its model, data, free joints' qpos addresses and motors)."""
        self._qpos = scene.data.qpos
        self._gear = scene.model.actuator_gear
        self._quat = np.ascontiguousarray(np.asarray(scene.qpos_adr) + 3, dtype=np.int64)
        self._motors = np.ascontiguousarray(scene.actuator_ids, dtype=np.int64)
        self._thrust = np.ascontiguousarray(np.linalg.norm(self._gear[self._motors, :3], axis=2))  # g (N, 4)
        self.update()  # loads (the first time on a machine: compiles) the kernel now, not in the first step

    def update(self) -> None:
        _thrust_axes(self._qpos, self._quat, self._motors, self._thrust, self._gear)


@njit_on_first_call
def _thrust_axes(qpos, quat_adr, motors, thrust, gear):
    """gear[u, :3] = thrust[i, k] z_b(i) for motor u = motors[i, k], z_b from quad i's quaternion: the third
    column of `mju_quat2Mat` of the quaternion as `mju_normalize4` normalises it."""
    for i in range(quat_adr.shape[0]):
        a = quat_adr[i]
        w, x, y, z = qpos[a], qpos[a + 1], qpos[a + 2], qpos[a + 3]
        norm = np.sqrt(w * w + x * x + y * y + z * z)
        if norm < _MINVAL:
            w, x, y, z = 1.0, 0.0, 0.0, 0.0
        elif abs(norm - 1.0) > _MINVAL:
            inv = 1.0 / norm
            w, x, y, z = w * inv, x * inv, y * inv, z * inv
        zx = 2 * (x * z + w * y)
        zy = 2 * (y * z - w * x)
        zz = w * w - x * x - y * y + z * z
        for k in range(motors.shape[1]):
            u = motors[i, k]
            g = thrust[i, k]
            gear[u, 0] = g * zx
            gear[u, 1] = g * zy
            gear[u, 2] = g * zz
