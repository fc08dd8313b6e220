"""Run metrics: formation, consensus time, distances, angles, solver statistics.

Consensus time (the thesis leaves it undefined; Table 6.2 and §6.2: "the time it took for the quadcopters
to reach the desired geometric formation in the x-y plane and reached the
desired altitude").  Our definition: the formation error at time t is

    e(t) = max_i max( |(p_i - p_bar) - (o_i - o_bar)|_xy , |z_i - z_d,i| ),

p_bar and o_bar being the team's mean position and mean slot offset (the
formation is leaderless, so slots are relative to the team's centre); the
consensus time is the first control instant after which e stays at or
below the tolerance (default 0.05 m) until the end of the run, or None.

`deadlocks`: the deadlocks the avoidance rule detected and broke (the
separating rule's, `mjdmc.control.avoidance.separating`), None for a rule
that detects none.

`completion` (ours): a run is completed when e(T) < COMPLETION_TOLERANCE at
its end.  For every agent whose own term of e(T) is at or above it, what
happened (`completion_report`): how far it ended from its slot and how
that changed over the last COMPLETION_WINDOW seconds, its mean speed then,
the nearest agent and obstacle at the end, and a verdict: "near" (less
than NEAR_SLOT from its slot: held off it by disturbances or its estimate,
not by others), "approaching" (still closing in by at least 10 % and 0.1 m
over the window: the run was too short), "stuck" (mean speed below
STUCK_SPEED: a deadlock) or "circling" (moving without closing in: a
livelock).
"""

from __future__ import annotations

import numpy as np

from mjdmc.plant.linear_model import AXES

DEFAULT_CONSENSUS_TOLERANCE = 0.05  # [m]
COMPLETION_TOLERANCE = 0.1  # [m] formation error at the end below which a run is completed
COMPLETION_WINDOW = 10.0  # [s] the end of a run over which an agent off its slot is judged
STUCK_SPEED = 0.1  # [m/s] mean speed over that window below which such an agent is stuck
NEAR_SLOT = 0.5  # [m] an agent off its slot by less than this at the end is "near" it
VERDICTS = ("near", "approaching", "stuck", "circling")


def agent_errors(position: np.ndarray, offsets: np.ndarray, altitudes: np.ndarray) -> np.ndarray:
    """(T, N) each agent's term of the formation error [m]: max(|(p_i - p_bar) - (o_i - o_bar)|_xy,
    |z_i - z_d,i|) of positions (T, N, 3)."""
    xy = position[:, :, :2] - position[:, :, :2].mean(axis=1, keepdims=True)
    slots = offsets - offsets.mean(axis=0)
    planar = np.linalg.norm(xy - slots, axis=2)
    vertical = np.abs(position[:, :, 2] - altitudes)
    return np.maximum(planar, vertical)


def formation_error(position: np.ndarray, offsets: np.ndarray, altitudes: np.ndarray) -> np.ndarray:
    """(T,) formation error e(t) [m] of positions (T, N, 3)."""
    return agent_errors(position, offsets, altitudes).max(axis=1)


def completion_report(time: np.ndarray, position: np.ndarray, velocity: np.ndarray, offsets: np.ndarray,
                      altitudes: np.ndarray, obstacle_centers: np.ndarray, obstacle_radii: np.ndarray) -> dict:
    """What kept agents off their slots at the end (module docstring): {"agents_off_slot", and a count per
    verdict of VERDICTS, "agents": one entry per such agent}; time (T,) [s], position, velocity
    (T, N, 3), the formation's offsets (N, 2) and altitudes (N,), the obstacles' centres at the end (M, 3)
    and radii (M,) [m]."""
    errors = agent_errors(position, offsets, altitudes)
    start = int(np.searchsorted(time, time[-1] - COMPLETION_WINDOW))
    span = max(float(time[-1] - time[start]), 1e-12)
    agents = []
    for i in np.flatnonzero(errors[-1] >= COMPLETION_TOLERANCE):
        before, now = float(errors[start, i]), float(errors[-1, i])
        speed = float(np.linalg.norm(velocity[start:, i], axis=1).mean())
        if now < NEAR_SLOT:
            verdict = "near"
        elif before - now >= max(0.1, 0.1 * before):
            verdict = "approaching"
        elif speed < STUCK_SPEED:
            verdict = "stuck"
        else:
            verdict = "circling"
        gap = np.linalg.norm(position[-1] - position[-1, i], axis=1)
        gap[i] = np.inf
        entry = {"agent": int(i) + 1, "verdict": verdict, "slot_error_m": now, "slot_error_before_m": before,
                 "window_s": span, "mean_speed_mps": speed,
                 "nearest_agent": int(np.argmin(gap)) + 1 if len(gap) > 1 else None,
                 "nearest_agent_m": float(gap.min()) if len(gap) > 1 else None,
                 "nearest_obstacle": None, "nearest_obstacle_m": None}
        if len(obstacle_radii):
            clearance = np.linalg.norm(obstacle_centers - position[-1, i], axis=1) - obstacle_radii
            entry["nearest_obstacle"] = int(np.argmin(clearance)) + 1
            entry["nearest_obstacle_m"] = float(clearance.min())
        agents.append(entry)
    counts = {v: sum(a["verdict"] == v for a in agents) for v in VERDICTS}
    return {"agents_off_slot": len(agents), **counts, "agents": agents}


def consensus_time(time: np.ndarray, error: np.ndarray, tolerance: float = DEFAULT_CONSENSUS_TOLERANCE) -> float | None:
    """First time after which `error` stays <= tolerance; None if it ends above."""
    above = np.flatnonzero(error > tolerance)
    if len(above) == 0:
        return float(time[0])
    if above[-1] == len(error) - 1:
        return None
    return float(time[above[-1] + 1])


#: [m] an agent whose start and end are closer than this is left out of `path_ratio` (it had no way to go)
PATH_RATIO_MIN_DISTANCE = 1.0


def path_ratio(position: np.ndarray) -> float | None:
    """The median over agents of the path length (control-rate samples) over the straight line from start to
    end, of positions (T, N, 3) [m]; agents that end within PATH_RATIO_MIN_DISTANCE of their start are
    left out (None: every agent is)."""
    if len(position) < 2:
        return None
    length = np.linalg.norm(np.diff(position, axis=0), axis=2).sum(axis=0)
    straight = np.linalg.norm(position[-1] - position[0], axis=1)
    moved = straight >= PATH_RATIO_MIN_DISTANCE
    return float(np.median(length[moved] / straight[moved])) if moved.any() else None


def solve_time_stats(solve_time: np.ndarray) -> dict[str, dict[str, float]] | None:
    """Per axis: mean, p50, p99 of the per-step computation time [ms] over all agents and steps,
    from solve_time (T, N, 4) [s]; None if the controller reported none (NaN)."""
    if solve_time.size == 0 or np.isnan(solve_time).all():
        return None
    stats = {}
    for k, axis in enumerate(AXES):
        samples = solve_time[:, :, k].reshape(-1) * 1e3
        stats[axis] = {"mean": float(samples.mean()), "p50": float(np.percentile(samples, 50)),
                       "p99": float(np.percentile(samples, 99))}
    return stats


def last_constraint_time(traj: dict) -> float | None:
    """The last control instant [s] at which some agent had an active output constraint (None: never)."""
    active = traj.get("constraint_active")
    if active is None or not np.any(active):
        return None
    return float(traj["time"][np.flatnonzero(np.asarray(active).any(axis=(1, 2)))[-1]])


def flipped_agents(euler: np.ndarray) -> list[int]:
    """1-based agents whose roll or pitch exceeded pi/2 in magnitude at some control sample
    (the body turned upside down; euler (T, N, 3) [rad], Z-Y-X)."""
    return [int(i) + 1 for i in np.flatnonzero((np.abs(euler[:, :, :2]) > np.pi / 2).any(axis=(0, 2)))]


def half_altitude_times(time: np.ndarray, position: np.ndarray, altitudes: np.ndarray) -> list[float | None]:
    """Per agent, the first control instant [s] at which it is above half its slot's altitude (None:
    never); `position` (T, N, 3) [m], `altitudes` (N,) [m]."""
    above = position[:, :, 2] > 0.5 * np.asarray(altitudes)[None, :]
    return [float(time[np.argmax(column)]) if column.any() else None for column in above.T]


def softened_share(counters: dict[str, int | None]) -> float | None:
    """Softened over constrained problems (problems with output rows) of a run; None where the
    controller counts neither or no problem was constrained."""
    constrained, softened = counters.get("constrained"), counters.get("softened")
    if not constrained or softened is None:
        return None
    return softened / constrained


def summarise(name: str, traj: dict, sim, offsets: np.ndarray, altitudes: np.ndarray, wall_time: float,
              counters: dict[str, int | None] | None = None, tolerance: float = DEFAULT_CONSENSUS_TOLERANCE) -> dict:
    """The metrics of one run on the plant `sim` (`mjdmc.sim.plant.Plant`; positions from its
    state, distances and the lowest altitude at physics rate); `offsets`
    (N, 2) and `altitudes` (N,) the formation's slots; `counters` the controller's run totals
    (`mjdmc.control.protocol.COUNTERS`, None where it does not count)."""
    counters = counters or {}
    duration = float(len(traj["time"]) * sim.control_period)
    error = formation_error(traj["position"], offsets, altitudes)
    dist = sim.distances
    euler, inputs = traj["euler"], traj["inputs"]
    return {
        "scenario": name,
        "plant": sim.kind,
        "n_agents": int(traj["position"].shape[1]),
        "duration_s": duration,
        "consensus_tolerance_m": tolerance,
        "consensus_time_s": consensus_time(traj["time"], error, tolerance),
        "min_pair_distance_m": dist.min_pair_distance if dist.min_pair else None,
        "min_pair": list(dist.min_pair) if dist.min_pair else None,
        "min_pair_time_s": dist.min_pair_time,
        "pair_min_distance_m": dist.pair_minima(),
        "pair_min_time_s": dist.pair_minima_times(),
        "safety_violation_s": dist.safety_violation_time,
        "min_obstacle_clearance_m": dist.min_obstacle_clearance,
        "obstacle_violation_s": dist.obstacle_violation_time,
        "min_altitude_m": float(dist.min_altitude) if np.isfinite(dist.min_altitude) else None,
        "quad_contacts": sim.contacts.counts.quad_steps,
        "obstacle_contacts": sim.contacts.counts.obstacle_steps,
        "max_abs_roll_rad": float(np.max(np.abs(euler[:, :, 0]))),
        "max_abs_pitch_rad": float(np.max(np.abs(euler[:, :, 1]))),
        "flipped_agents": flipped_agents(euler),
        "last_constraint_active_s": last_constraint_time(traj),
        "final_formation_error_m": float(error[-1]),
        "time_to_goal_s": consensus_time(traj["time"], error, COMPLETION_TOLERANCE),
        "path_ratio": path_ratio(traj["position"]),
        "completion": completion_report(traj["time"], traj["position"], traj["velocity"], offsets, altitudes,
                                        sim.scene.obstacle_centers_at(traj["time"][-1]),
                                        sim.scene.obstacle_radii),
        "final_yaw_rad": euler[-1, :, 2].tolist(),
        "half_altitude_time_s": half_altitude_times(traj["time"], traj["position"], altitudes),
        "max_abs_input": {a: float(np.max(np.abs(inputs[:, :, k]))) for k, a in enumerate(AXES)},
        "softened_problems": counters.get("softened"),
        "constrained_problems": counters.get("constrained"),
        "softened_share": softened_share(counters),
        "qp_failures": counters.get("inexact"),
        "deadlocks": counters.get("deadlocks"),
        "saturated_rotor_commands": sim.saturated_rotor_commands,
        "solve_time_ms": solve_time_stats(traj["solve_time"]) if "solve_time" in traj else None,
        "wall_time_s": wall_time,
        "realtime_factor": duration / wall_time if wall_time > 0 else None,
    }


def pair_minima_lines(results: dict[str, dict]) -> list[str]:
    """Markdown bullets: each run's closest approach of every pair (from `pair_min_distance_m`)."""
    return [f"- {name}: " + ", ".join(f"{k} {v:.3f}" for k, v in m["pair_min_distance_m"].items())
            for name, m in results.items()]
