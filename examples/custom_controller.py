"""A team controller that is not ours, in one file: register it and fly a thesis scenario with it.

    .venv/bin/python examples/custom_controller.py [SECONDS [KEY=VALUE ...]]   # e.g. controller_params.tilt_max=0.3

"pd_slots" (an example): every agent flies to a fixed slot of the scenario's
formation around the start centroid with a cascaded PD law on the thesis'
axis inputs (u_x, u_y [rad/s^2] world-aligned tilt accelerations, u_z [N],
u_psi [rad/s^2]); no consensus and no avoidance.  It implements the
`TeamController` protocol (`compute`) and reports telemetry (its desired
positions), so `mjdmc.run.simulate` writes the same metrics and time series as
for the DMC team.  Its gains are its parameters: the scenario's
`controller_params` table (`--set controller_params.position_gain=0.5`),
checked at load time by `check_gains`, the defaults `GAINS` where the
scenario gives none.  See docs/extending.md.
"""

import math
import sys

import numpy as np

from mjdmc import ConfigError, StepTelemetry, load_scenario, register_controller, simulate
from mjdmc.plant.tilt import world_tilt

#: the controller's parameters and their defaults: position loop [1/s^2, 1/s], tilt bound [rad], tilt loop
#: [1/s^2, 1/s], altitude loop [1/s^2, 1/s], yaw loop [1/s^2, 1/s]
GAINS = {"position_gain": 0.8, "velocity_gain": 1.6, "tilt_max": 0.2, "tilt_gain": 16.0, "tilt_rate_gain": 8.0,
         "altitude_gain": 1.0, "climb_gain": 1.8, "yaw_gain": 1.0, "yaw_rate_gain": 2.0}
MAX_GAIN = 100.0


def check_gains(params: dict, n_agents: int) -> None:
    """One-line ConfigError naming `controller_params.<key>` for a gain the controller cannot fly (the loader
    has refused unknown keys and merged in the defaults)."""
    for key, value in params.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= MAX_GAIN:
            raise ConfigError(f"controller_params.{key}: expected a number in (0, {MAX_GAIN:g}], got {value!r}")
    if params["tilt_max"] >= math.pi / 2:
        raise ConfigError(f"controller_params.tilt_max: expected radians in (0, pi/2), got {params['tilt_max']!r}")


class PdSlots:
    def __init__(self, slots: np.ndarray, mass: float, thrust_limit: float, torque_limit: float, gains: dict):
        self.slots = slots  # (N, 4) x, y, z, psi
        self.mass, self.thrust_limit, self.torque_limit = mass, thrust_limit, torque_limit
        self.gains = gains

    def compute(self, time, states):
        k = self.gains
        error = self.slots[:, :3] - states.position
        theta_w, phi_w, theta_w_dot, phi_w_dot = world_tilt(states.euler, states.euler_rates)
        # outer loop: wanted accelerations, inner loop: tilt (x_ddot = g theta_w, y_ddot = -g phi_w)
        accel = k["position_gain"] * error - k["velocity_gain"] * states.velocity
        most = k["tilt_max"]
        theta_ref, phi_ref = np.clip(accel[:, 0] / 9.81, -most, most), np.clip(-accel[:, 1] / 9.81, -most, most)
        u = np.empty((len(error), 4))
        u[:, 0] = k["tilt_gain"] * (theta_ref - theta_w) - k["tilt_rate_gain"] * theta_w_dot
        u[:, 1] = k["tilt_gain"] * (phi_ref - phi_w) - k["tilt_rate_gain"] * phi_w_dot
        u[:, 2] = self.mass * (k["altitude_gain"] * error[:, 2] - k["climb_gain"] * states.velocity[:, 2])
        u[:, 3] = (k["yaw_gain"] * (self.slots[:, 3] - states.euler[:, 2])
                   - k["yaw_rate_gain"] * states.euler_rates[:, 2])
        limits = np.array([self.torque_limit, self.torque_limit, self.thrust_limit, self.torque_limit])
        return np.clip(u, -limits, limits)

    def telemetry(self):
        return StepTelemetry(desired=self.slots)


@register_controller("pd_slots", validate=check_gains, defaults=GAINS)
def pd_slots(scenario, scene):
    from mjdmc.run import formation_slots

    slots = np.column_stack([formation_slots(scenario, scene.starts), np.zeros(scene.n_agents)])
    limits = scenario.control.limits
    return PdSlots(slots, scene.quad.mass, limits.thrust, limits.torque, scenario.controller_params)


if __name__ == "__main__":
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 30.0
    try:
        scenario = load_scenario("thesis/baseline", [f"duration={seconds}", "controller=pd_slots", *sys.argv[2:]])
    except ConfigError as err:  # bad input: one line, exit status 2 (as mjdmc's)
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    m = simulate(scenario).metrics
    print(f"{scenario.name} flown by pd_slots, {seconds:g} s: final formation error {m['final_formation_error_m']:.3f} m, "
          f"closest pair {m['min_pair_distance_m']:.2f} m, contacts {m['quad_contacts']}, "
          f"max tilt {max(m['max_abs_roll_rad'], m['max_abs_pitch_rad']):.2f} rad")
