"""What a run adds to the ideal world of the thesis: sensors, radio, faults and air (Chapter 8's questions).

`Realism(scenario, scene, plant)` makes, from the scenario's `[sensing]`, `[communication]`,
`[[faults]]` and `[physics]` air keys:

- the sensing layer between the plant's state and the controller (`mjdmc.sim.sensing`, with an
  estimator of `mjdmc.control.estimation`), read by the flight each control step, and the noisy
  readings of the spheres that move (`mjdmc.sim.moving_obstacles.ObstacleSensor`, `TeamLinks.obstacle_sensor`);
- the message channel of the team (`mjdmc.control.multiagent.channel`, `TeamLinks.channel`);
- the faults: `motor_out` before every physics step (`mjdmc.sim.motor_out`), `silent` and
  `frozen` in the channel, `hover` by a failsafe position hold (`mjdmc.control.fallback`), which
  is then the controller that flies;
- the air (`mjdmc.sim.aerodynamics`), before every physics step;
- the safety verdict among the agents still flying (`mjdmc.sim.flying`).

Nothing is wired for what the scenario leaves at its defaults: a scenario without these keys
flies the thesis' ideal world, and the thesis scenarios match their pinned flights
(`tests/data/pinned_1s.json`, `tests/test_fast_path.py`).  `metrics()` adds to every run's metrics
(`mjdmc.sim.metrics.summarise`):

- `estimation_error`: RMS and max over all agents and control steps of the estimate's error,
  position [m] (Euclidean), velocity [m/s], attitude [rad] (Euclidean over the three wrapped
  Euler angle errors); 0 when the controller reads the exact state;
- `messages` (DMC team; None for another controller): edge messages sent, delivered, lost, out
  of range, silenced, the age of the messages in use (mean, max) [s] and the edge-steps
  without a message (`mjdmc.control.multiagent.channel.ChannelStats`), with range sensing
  (`avoidance.neighbours = "range"`) the same counts of its own channel over every pair under
  `range_sensed`; without a channel every message is delivered at once (age 0);
- `faults`: each fault (agent, time_s, kind) and whether the run reached its time (`applied`);
- `ground_contacts` (physics steps in which an agent that had flown touched the ground) and
  `fallen_agents` (those agents, 1-based): counted, never part of the safety verdict;
- `safe_among_flying` and `flying` (closest pair, violation times, contacts): the campaign's
  safety verdict over the agents still flying (without `motor_out` faults: all of them, the
  same verdict as `mjdmc.apps.campaign.is_safe`);
- `largest_downwash_n`: the largest downwash force on any quad [N] (None without downwash).
"""

from __future__ import annotations

import numpy as np

from mjdmc.control.estimation import wrap_angle
from mjdmc.control.fallback import HoverFallback
from mjdmc.control.feedback.state_feedback import StateFeedback, design_feedback
from mjdmc.control.multiagent.channel import SENSING_STREAM, Channel
from mjdmc.control.multiagent.consensus import validate_adjacency
from mjdmc.control.multiagent.network import Network
from mjdmc.control.protocol import TeamController, TeamLinks
from mjdmc.errors import ConfigError
from mjdmc.faults import MESSAGE_FAULTS, active, fault_times
from mjdmc.plant.scene import Scene
from mjdmc.scenario import Scenario
from mjdmc.sim.aerodynamics import Aerodynamics
from mjdmc.sim.flying import FlyingDistances, flying_contacts
from mjdmc.sim.motor_out import MotorOut
from mjdmc.sim.moving_obstacles import ObstacleSensor
from mjdmc.sim.plant import Plant
from mjdmc.sim.sensing import StateSensing, make_sensing


class Realism:
    """The sensing, channel, fault and air pieces of one run (module docstring).

    Built on the run's plant, before its team: the air and the rotor faults attach to the plant's
    physics steps (`Plant.add_before_step`), the safety among the flying agents to its physics-rate
    positions (`Plant.add_monitor`); `links` is what the team is built with (its message channels and
    the moving spheres' sensor, `mjdmc.control.protocol.TeamLinks`); `controller(team)` is the team
    that flies, with the "hover" failsafe around it."""

    def __init__(self, scenario: Scenario, scene: Scene, plant: Plant):
        n, dt, seed = scene.n_agents, scenario.control.sample_time, scenario.seed
        faults = scenario.faults
        self.faults, self.duration = faults, scenario.duration
        self.scenario, self.scene = scenario, scene
        self.sensing: StateSensing | None = make_sensing(scenario.sensing, plant, dt, seed)
        obstacle_sensor = None
        if scenario.sensing is not None and len(scene.moving_obstacles):
            obstacle_sensor = ObstacleSensor(scene, scenario.sensing.position_noise, scenario.sensing.velocity_noise,
                                             seed)
        self.motor_out = MotorOut(scene, faults) if any(f.kind == "motor_out" for f in faults) else None
        self.aero = Aerodynamics(scene, scenario.aero, seed) if scenario.aero.enabled else None
        for hook in (self.motor_out, self.aero):  # the air sees the failed rotor's zero thrust
            if hook is not None:
                plant.add_before_step(hook.before_step)
        self.stopped = fault_times(faults, "motor_out", n)
        self.hover_times = fault_times(faults, "hover", n)
        self.flying = None
        if np.isfinite(self.stopped).any():
            self.flying = FlyingDistances(scene, 2 * scenario.avoidance.safety_radius, self.stopped)
            plant.add_monitor(self.flying)
        self.channel: Channel | None = None
        self.range_channel: Channel | None = None
        #: the scenario key that asks for a channel (None: every message arrives at once)
        self.channel_key = channel_key(scenario)
        self.network = Network(validate_adjacency(scenario.adjacency, n))
        if self.channel_key is not None:
            self.channel = Channel(self.network, scenario.communication, dt, seed, faults,
                                   true_positions=lambda: plant.observe().position)
            if scenario.avoidance.neighbours == "range":  # range sensing: every pair, its own losses
                everyone = np.ones((n, n)) - np.eye(n)
                self.range_channel = Channel(Network(everyone), scenario.communication, dt, seed, faults,
                                             true_positions=lambda: plant.observe().position, stream=SENSING_STREAM)
        self.links = TeamLinks(channel=self.channel, range_channel=self.range_channel, obstacle_sensor=obstacle_sensor)
        #: whether the team flown sends the consensus messages (`messages` of the metrics; None otherwise)
        self.messaging = False

    def controller(self, team: TeamController, linked: bool, messaging: bool) -> TeamController:
        """The controller that flies: `team` (built with `links` if `linked`; sending the consensus
        messages over the graph if `messaging`), with the "hover" failsafe around it under hover faults.
        A one-line ConfigError naming the key that asks for a channel if `team` was built without one."""
        if self.channel_key is not None and not linked:
            raise ConfigError(f"{self.channel_key}: the controller {self.scenario.controller!r} as flown has no "
                              f"message channel (a controller factory that takes `links`, as the DMC team's, gets "
                              f"one; a controller given as an object does not)")
        self.messaging = messaging
        if not np.isfinite(self.hover_times).any():
            return team
        quad = self.scene.quad
        return HoverFallback(team, self.faults, StateFeedback(design_feedback(quad.mass, quad.gravity)),
                             self.scenario.control.limits, self.scene.n_agents)

    def hovering(self, time: float) -> np.ndarray:
        """(N,) whether each agent is held by the "hover" failsafe at `time` [s]."""
        return active(self.hover_times, time)

    def arrays(self) -> dict[str, np.ndarray]:
        """The time series the realism adds to the trajectory (`estimated_*` with sensing)."""
        return {} if self.sensing is None else self.sensing.estimates()

    def metrics(self, trajectory: dict, plant: Plant, metrics: dict) -> dict:
        """The metrics of the module docstring, from the run's `trajectory` and `metrics`."""
        counts = plant.contacts.counts
        out = {"estimation_error": estimation_error(trajectory),
               "messages": self._messages(len(trajectory["time"])),
               "faults": [{"agent": f.agent, "time_s": float(f.time), "kind": f.kind,
                           "applied": bool(f.time < self.duration)} for f in self.faults],
               "ground_contacts": getattr(counts, "ground_steps", 0),
               "fallen_agents": sorted(getattr(counts, "ground_agents", ())),
               "largest_downwash_n": self.aero.largest_downwash if self.aero is not None and
               self.aero.config.downwash else None}
        quad, obstacle = flying_contacts(counts, self.stopped)  # pairs that touched while flying
        if self.flying is None:
            flying = {"min_pair_distance_m": metrics["min_pair_distance_m"],
                      "safety_violation_s": metrics["safety_violation_s"],
                      "obstacle_violation_s": metrics["obstacle_violation_s"],
                      "quad_contacts": quad, "obstacle_contacts": obstacle}
        else:
            d = self.flying.monitor
            flying = {"min_pair_distance_m": d.min_pair_distance if d.min_pair else None,
                      "safety_violation_s": d.safety_violation_time, "obstacle_violation_s": d.obstacle_violation_time,
                      "quad_contacts": quad, "obstacle_contacts": obstacle}
        out["flying"] = flying
        out["safe_among_flying"] = bool(flying["safety_violation_s"] == 0 and flying["obstacle_violation_s"] == 0
                                        and flying["quad_contacts"] == 0 and flying["obstacle_contacts"] == 0)
        return out

    def _messages(self, steps: int) -> dict | None:
        if self.channel is not None:
            summary = self.channel.stats.summary()
            if self.range_channel is not None:
                summary["range_sensed"] = self.range_channel.stats.summary()
            return summary
        if not self.messaging:
            return None
        edges = int(np.sum(self.network.degree)) * steps
        return {"sent": edges, "delivered": edges, "lost": 0, "out_of_range": 0, "silenced": 0,
                "age_mean_s": 0.0 if edges else None, "age_max_s": 0.0 if edges else None,
                "edge_steps_without_message": 0}


def channel_key(scenario: Scenario) -> str | None:
    """The scenario key that asks for a message channel (a radio that is not ideal, or the first
    message fault: `faults.K.kind`); None: every message arrives at once."""
    if not scenario.communication.ideal:
        return "communication"
    for k, fault in enumerate(scenario.faults, start=1):
        if fault.kind in MESSAGE_FAULTS:
            return f"faults.{k}.kind"
    return None


def estimation_error(trajectory: dict) -> dict[str, float]:
    """RMS and max of the estimate's error (position [m], velocity [m/s], attitude [rad]) over all
    agents and control steps; 0 without estimates (the controller read the exact state)."""
    out = {}
    for name, key, unit in (("position", "position", "m"), ("velocity", "velocity", "mps"),
                            ("attitude", "euler", "rad")):
        estimate = trajectory.get(f"estimated_{key}")
        if estimate is None or not len(estimate):
            out[f"{name}_rms_{unit}"] = out[f"{name}_max_{unit}"] = 0.0
            continue
        diff = estimate - trajectory[key]
        if key == "euler":
            diff = wrap_angle(diff)
        error = np.linalg.norm(diff, axis=-1)
        out[f"{name}_rms_{unit}"] = float(np.sqrt(np.mean(error ** 2)))
        out[f"{name}_max_{unit}"] = float(error.max())
    return out
