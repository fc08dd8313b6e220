"""A team controller that is not ours, in one file: register it and fly a thesis scenario with it.

    .venv/bin/python examples/custom_controller.py [SECONDS]

"pd_slots" (an example): every agent flies to a fixed slot of the scenario's
formation around the start centroid with a cascaded PD law on the thesis'
axis inputs (u_x, u_y [rad/s^2] world-aligned tilt accelerations, u_z [N],
u_psi [rad/s^2]); no consensus and no avoidance.  It implements the
`TeamController` protocol (`compute`) and reports telemetry (its desired
positions), so `mjdmc.run.simulate` writes the same metrics and time series as
for the DMC team.  See docs/extending.md.
"""

import sys

import numpy as np

from mjdmc import StepTelemetry, load_scenario, register_controller, simulate
from mjdmc.plant.tilt import world_tilt


class PdSlots:
    def __init__(self, slots: np.ndarray, mass: float, thrust_limit: float, torque_limit: float):
        self.slots = slots  # (N, 4) x, y, z, psi
        self.mass, self.thrust_limit, self.torque_limit = mass, thrust_limit, torque_limit

    def compute(self, time, states):
        error = self.slots[:, :3] - states.position
        theta_w, phi_w, theta_w_dot, phi_w_dot = world_tilt(states.euler, states.euler_rates)
        # outer loop: wanted accelerations, inner loop: tilt (x_ddot = g theta_w, y_ddot = -g phi_w)
        accel = 0.8 * error - 1.6 * states.velocity
        theta_ref, phi_ref = np.clip(accel[:, 0] / 9.81, -0.2, 0.2), np.clip(-accel[:, 1] / 9.81, -0.2, 0.2)
        u = np.empty((len(error), 4))
        u[:, 0] = 16.0 * (theta_ref - theta_w) - 8.0 * theta_w_dot
        u[:, 1] = 16.0 * (phi_ref - phi_w) - 8.0 * phi_w_dot
        u[:, 2] = self.mass * (1.0 * error[:, 2] - 1.8 * states.velocity[:, 2])
        u[:, 3] = 1.0 * (self.slots[:, 3] - states.euler[:, 2]) - 2.0 * states.euler_rates[:, 2]
        limits = np.array([self.torque_limit, self.torque_limit, self.thrust_limit, self.torque_limit])
        return np.clip(u, -limits, limits)

    def telemetry(self):
        return StepTelemetry(desired=self.slots)


@register_controller("pd_slots")
def pd_slots(scenario, scene):
    from mjdmc.run import formation_slots

    slots = np.column_stack([formation_slots(scenario, scene.starts), np.zeros(scene.n_agents)])
    limits = scenario.control.limits
    return PdSlots(slots, scene.quad.mass, limits.thrust, limits.torque)


if __name__ == "__main__":
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 30.0
    scenario = load_scenario("thesis/baseline", [f"duration={seconds}", "controller=pd_slots"])
    m = simulate(scenario).metrics
    print(f"{scenario.name} flown by pd_slots, {seconds:g} s: final formation error {m['final_formation_error_m']:.3f} m, "
          f"closest pair {m['min_pair_distance_m']:.2f} m, contacts {m['quad_contacts']}, "
          f"max tilt {max(m['max_abs_roll_rad'], m['max_abs_pitch_rad']):.2f} rad")
