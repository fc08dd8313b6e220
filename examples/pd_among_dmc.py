"""Your controller among ours: a PD position controller flies q1 of the thesis' Case 2 in the
PettingZoo environment while q2, q3 and q4 fly by our DMC, with the same messages.

    .venv/bin/python examples/pd_among_dmc.py [SECONDS]

The PD agent reads only its observation (docs/envs.md): its own state and the messages of its
in-neighbours on the consensus graph (position and yaw).  Its target is where its neighbours'
messages put its formation slot: the mean over neighbours j of p_j - (o_j - o_i) in x-y, its
slot altitude z_d in z, their mean yaw.  It does not avoid anyone; the DMC agents, which receive
its messages, avoid it by the scenario's rule (Case 2).  They solve their move problems on the
compiled kernel (`control.solver = "compiled"`, the barrier method compiled with Numba): the same
optimum as the default route to the Newton tolerance, and 2.3x the environment's steps per second
(docs/envs.md, "Speed"), with the rows on the prediction (`avoidance.bound = "prediction"`, the
package's default; the thesis file writes them on the moves), as its speed was measured.

What it reads besides the observation (docs/envs.md): `env.layout.slots` (K, the message slots of
every observation), `env.message_senders(agent)`, `env.team_agents`, `env.formation_offsets`,
`env.altitudes`, `env.quad.mass`.
"""

import sys

import numpy as np

from mjdmc.envs import parallel_env
from mjdmc.plant.tilt import world_tilt

KP, KD = 0.8, 1.6  # x-y: wanted acceleration [m/s^2] per m of error, per m/s of velocity
KP_Z, KD_Z = 1.0, 1.8  # z, likewise [1/s^2, 1/s], times the mass -> thrust deviation [N]
K_TILT, D_TILT = 16.0, 8.0  # tilt loop [1/s^2, 1/s]
K_YAW, D_YAW = 1.0, 2.0
MAX_TILT = 0.2  # [rad]
G = 9.81  # [m/s^2]


def pd_action(obs: np.ndarray, target: np.ndarray, yaw: float, mass: float) -> np.ndarray:
    """Axis inputs (u_x, u_y [rad/s^2], u_z [N], u_psi [rad/s^2]) that fly to `target` (x, y, z) [m]
    at yaw `yaw` [rad]: an outer PD on position, an inner PD on the world-aligned tilt."""
    p, v, euler, rates = obs[0:3], obs[3:6], obs[6:9], obs[9:12]
    theta_w, phi_w, theta_w_dot, phi_w_dot = (x[0] for x in world_tilt(euler[None], rates[None]))
    accel = KP * (target[:2] - p[:2]) - KD * v[:2]  # x_ddot = g theta_w, y_ddot = -g phi_w
    theta_ref = np.clip(accel[0] / G, -MAX_TILT, MAX_TILT)
    phi_ref = np.clip(-accel[1] / G, -MAX_TILT, MAX_TILT)
    yaw_error = np.arctan2(np.sin(yaw - euler[2]), np.cos(yaw - euler[2]))
    return np.array([K_TILT * (theta_ref - theta_w) - D_TILT * theta_w_dot,
                     K_TILT * (phi_ref - phi_w) - D_TILT * phi_w_dot,
                     mass * (KP_Z * (target[2] - p[2]) - KD_Z * v[2]),
                     K_YAW * yaw_error - D_YAW * rates[2]])


def slot_target(env, agent: str, obs: np.ndarray) -> tuple[np.ndarray, float]:
    """Where the neighbours' messages put `agent`'s slot (x, y, z) [m], and their mean yaw [rad]."""
    i = env.team_agents.index(agent)
    senders = [env.team_agents.index(a) for a in env.message_senders(agent)]
    k = env.layout.slots
    messages = obs[12:12 + 4 * k].reshape(k, 4)[:len(senders)]
    offsets = env.formation_offsets
    xy = np.mean([m[:2] - (offsets[j] - offsets[i]) for m, j in zip(messages, senders)], axis=0)
    return np.array([*xy, env.altitudes[i]]), float(np.mean(messages[:, 3]))


def main(seconds: float) -> None:
    from mjdmc import load_scenario, pair_label

    scenario = load_scenario("thesis/case2", [f"duration={seconds}", "control.solver=compiled",
                                              "avoidance.bound=prediction"])
    env = parallel_env(scenario, dmc_agents=["q2", "q3", "q4"])
    observations, infos = env.reset(seed=0)
    mass = env.quad.mass
    while env.agents:
        actions = {}
        for agent in env.agents:
            target, yaw = slot_target(env, agent, observations[agent])
            space = env.action_space(agent)
            actions[agent] = np.clip(pd_action(observations[agent], target, yaw, mass), space.low, space.high)
        observations, rewards, terminations, truncations, infos = env.step(actions)
    m = infos["q1"]["metrics"]
    print(f"{m['scenario']}, q1 flown by PD among DMC agents {m['dmc_agents']}, {m['duration_s']:g} s: "
          f"final formation error {m['final_formation_error_m']:.3f} m, closest pair {m['min_pair_distance_m']:.2f} m "
          f"({pair_label(*m['min_pair'])}), {m['safety_violation_s']:.2f} s inside 2 r_s, contacts {m['quad_contacts']}, "
          f"{'terminated' if any(terminations.values()) else 'truncated'} at {env.time:g} s")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 60.0)
