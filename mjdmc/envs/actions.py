"""What an agent of the environment commands: the four axis inputs, or the four rotor forces.

- `action = "axis"`: (u_x, u_y, u_z, u_psi) as the DMC commands them (4.6): u_x, u_y [rad/s^2]
  world-aligned tilt accelerations, u_z [N] the thrust deviation T - mg, u_psi [rad/s^2]; bounded
  by the control limits (Table 6.1: |u_x|, |u_y|, |u_psi| <= torque limit, |u_z| <= thrust limit)
  and mixed into rotor forces by our actuation and mixer (`mjdmc.plant.actuation`), exactly as
  for the DMC team.
- `action = "rotor"`: the forces f1 ... f4 [N] of rotors 1 ... 4 (`models/quad.xml`), each in
  [0, f_max], held on MuJoCo's motors as they are (MuJoCo only: the thesis' models have no rotors).

Actions outside the Box are clipped to it.  For the time series, a rotor action is also written
as the axis inputs that produce its wrench (`axis_inputs_of_forces`, the inverse of the actuation).
"""

from __future__ import annotations

import numpy as np

from mjdmc.control.feedback.limits import ControlLimits
from mjdmc.envs.dependencies import Box
from mjdmc.errors import ConfigError
from mjdmc.plant.actuation import euler_to_body_dot
from mjdmc.plant.mixer import Mixer
from mjdmc.plant.quad import QuadParams
from mjdmc.plant.state import AgentStates, body_rates_to_euler_rates
from mjdmc.sim.plant import plant_capabilities

ACTIONS = ("axis", "rotor")


def check_action(kind: str, plant: str) -> str:
    """`kind` if it is an action kind that the registered plant `plant` can take (`rotor`: one with
    `PlantCapabilities.rotors`); else a one-line ConfigError."""
    if kind not in ACTIONS:
        raise ConfigError(f"action: expected one of {ACTIONS}, got {kind!r:.40}")
    if kind == "rotor" and not plant_capabilities(plant).rotors:
        raise ConfigError(f"action: 'rotor' drives the plant's rotors, and plant = {plant!r} has none (it takes "
                          f"axis inputs); use action='axis' or plant = 'mujoco'")
    return kind


def action_space(kind: str, limits: ControlLimits, quad: QuadParams) -> Box:
    """The Box of one agent's actions: axis inputs within `limits`, or rotor forces in [0, f_max] [N]."""
    if kind == "axis":
        return Box(-limits.per_axis, limits.per_axis, dtype=np.float64)
    return Box(np.zeros(4), np.full(4, quad.max_rotor_force), dtype=np.float64)


def axis_inputs_of_forces(forces: np.ndarray, states: AgentStates, quad: QuadParams,
                          coriolis: bool = True) -> np.ndarray:
    """(N, 4) axis inputs whose actuation (`mjdmc.plant.actuation.Actuation`, same `coriolis`)
    gives the body wrench of the (N, 4) rotor forces [N] in `states`: the inverse of
    `Actuation.body_wrench` (the mixer's forces are a wrench's exactly, unclipped)."""
    wrench = Mixer(quad).wrench(np.asarray(forces, dtype=float))
    inertia = quad.inertia
    torque = wrench[:, 1:]
    if coriolis:
        nu = states.body_rates
        inertial = nu @ inertia.T
        torque = torque - np.cross(nu, inertial)
    nu_dot = np.linalg.solve(inertia, torque.T).T
    if coriolis:
        nu_dot = nu_dot - euler_to_body_dot(states.euler, states.euler_rates)
    eta_ddot = body_rates_to_euler_rates(states.euler, nu_dot)  # W^-1 (3.7)
    phi_ddot, theta_ddot, psi_ddot = eta_ddot.T
    c, s = np.cos(states.euler[:, 2]), np.sin(states.euler[:, 2])  # inverse of tilt.heading_accelerations
    return np.column_stack([c * theta_ddot + s * phi_ddot, -s * theta_ddot + c * phi_ddot,
                            wrench[:, 0] - quad.hover_thrust, psi_ddot])


def agent_action(name: str, value) -> np.ndarray:
    """One agent's action as a (4,) float array; anything else (a string, another shape, NaN) is a one-line
    ConfigError naming the agent, the expected shape and what it got."""
    try:
        action = np.asarray(value, dtype=float)
    except (TypeError, ValueError):  # a string, a ragged list, an object
        action = None
    if action is None or action.shape != (4,) or not np.all(np.isfinite(action)):
        raise ConfigError(f"actions.{name}: expected 4 finite numbers (shape (4,)), got {_described(value, action)}")
    return action


def _described(value, array: np.ndarray | None) -> str:
    """`value` in a few words on one line: its type, and its shape or its text."""
    kind = type(value).__name__
    if isinstance(value, (str, bytes)):
        return f"{kind} {value[:20]!r}"
    if array is None:
        return f"{kind} (not an array of numbers)"
    if array.shape != (4,):
        return f"{kind} of shape {array.shape}"
    return f"{kind} with non-finite entries"


def clip_actions(space: Box, actions: np.ndarray) -> tuple[np.ndarray, int]:
    """The (A, 4) actions clipped to `space`, and how many entries were outside it."""
    clipped = np.clip(actions, space.low, space.high)
    return clipped, int(np.count_nonzero(clipped != actions))
