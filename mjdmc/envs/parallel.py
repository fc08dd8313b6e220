"""A PettingZoo `ParallelEnv` over a scenario's scene and plant (docs/envs.md).

One `step` is one control period delta of the scenario, flown by the scenario's `mjdmc.flight.Flight`:
every caller agent's action (`mjdmc.sim.loop.Override`) and every DMC agent's command
(`mjdmc.envs.mixed`) are held over it, and the plant integrates it in whole physics steps, with the
same contact and distance monitors, sensors, radio, faults and air as `mjdmc run`.  Observations:
`mjdmc.envs.observation`; actions: `mjdmc.envs.actions`; rewards: `mjdmc.envs.reward`.

Under `[sensing]` the caller's agents observe what the sensors report (`Flight.seen`, the state the
DMC agents fly on; rotor actions are converted with it), while the termination, the rewards and
`state()` read the true state.  The message slots of an observation hold the senders' positions as
sensed now, not the radio's delayed or lost messages (those reach the DMC agents only).  An agent
held by a "hover" fault keeps its failsafe whatever the caller commands it.

An episode ends for every agent at once: terminated by a MuJoCo contact (quad-quad or
quad-obstacle, not the ground) or a flip (|roll| or |pitch| > pi/2 of any agent, DMC agents
included), truncated at the scenario's duration.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from mjdmc.envs.actions import action_space, agent_action, axis_inputs_of_forces, check_action, clip_actions
from mjdmc.envs.agents import agent_indices, agent_names
from mjdmc.envs.dependencies import Box, ParallelEnv
from mjdmc.envs.mixed import DmcAgents, NoAgents
from mjdmc.envs.observation import ObservationLayout
from mjdmc.envs.reward import RewardFunction, StepOutcome, formation_reward
from mjdmc.envs.screen import RENDER_MODES, Screen, check_render_mode
from mjdmc.errors import ConfigError, MjdmcError
from mjdmc.flight import Flight
from mjdmc.plant.quad import load_quad_params
from mjdmc.realism import channel_key
from mjdmc.scenario import Scenario, load_scenario
from mjdmc.sim.loop import Override, whole_periods
from mjdmc.sim.metrics import flipped_agents, formation_error
from mjdmc.sim.plant import plant_capabilities

FLIP_ANGLE = np.pi / 2  # [rad] |roll| or |pitch| beyond it: the body turned upside down
STATE_SIZE = 12  # per agent in `state()`: position, velocity, Euler angles, their rates


def as_scenario(scenario: Scenario | str | Path) -> Scenario:
    """A `Scenario`, or one read by `load_scenario` from a path or a shipped name (`thesis/case2`)."""
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


class MjdmcParallelEnv(ParallelEnv):
    """A scenario's agents q1 ... qN as a PettingZoo parallel environment; those in `dmc_agents`
    fly by our DMC inside `step` and are not among `agents`.

    Attributes:
        scenario: the scenario (its `seed` replaced by each episode's seed when flown).
        action_kind: "axis" or "rotor" (`mjdmc.envs.actions`).
        team_agents: the names of all N agents; `dmc_agents`: those flown by DMC.
        possible_agents, agents: the caller's agents (`agents` is empty once the episode ended).
        layout: the observation layout (`mjdmc.envs.observation.ObservationLayout`).
        formation_offsets: (N, 2) slot offsets [m]; altitudes: (N,) z_d [m].
        steps: control steps per episode (duration / delta).
    """

    metadata = {"name": "mjdmc_v0", "render_modes": list(RENDER_MODES), "is_parallelizable": True}

    def __init__(self, scenario: Scenario | str | Path, action: str = "axis", dmc_agents=(),
                 reward: RewardFunction | None = None, render_mode: str | None = None):
        self.render_mode = check_render_mode(render_mode)
        self.scenario = scenario = as_scenario(scenario)
        n = len(scenario.starts)
        self.action_kind = check_action(action, scenario.plant)
        if reward is not None and not callable(reward):
            raise ConfigError(f"reward: expected a callable reward(outcome) -> {{agent: float}}, got {reward!r:.60}")
        self.reward_function = reward if reward is not None else formation_reward
        self._dmc = agent_indices(dmc_agents, n, "dmc_agents")
        radio = channel_key(scenario)
        if radio is not None and not len(self._dmc):
            raise ConfigError(f"{radio}: no agent of this environment flies by DMC, and only DMC agents' messages go "
                              f"through the radio (name some in dmc_agents)")
        self._own = np.setdiff1d(np.arange(n), self._dmc)
        self.team_agents = tuple(agent_names(n))
        self.dmc_agents = [self.team_agents[i] for i in self._dmc]
        self.possible_agents = [self.team_agents[i] for i in self._own]
        self.agents: list[str] = []
        self.steps = whole_periods(scenario.duration, scenario.control.sample_time)
        if not self.steps:
            raise ConfigError(f"duration: expected a whole number (>= 1) of control periods of "
                              f"{scenario.control.sample_time} s, got {scenario.duration}")
        self.layout = ObservationLayout.of_graph(scenario.adjacency)
        self.quad = load_quad_params()
        self.formation_offsets = scenario.formation.slot_offsets(n)
        self.altitudes = scenario.formation.altitudes(n)
        self._index = {name: i for i, name in enumerate(self.team_agents)}
        obs_space = {a: self.layout.space(wrapped_angles=plant_capabilities(scenario.plant).wrapped_angles) for a in self.possible_agents}
        act_space = {a: action_space(self.action_kind, scenario.control.limits, self.quad)
                     for a in self.possible_agents}
        self.observation_spaces, self.action_spaces = obs_space, act_space
        #: `state()`: every agent's position, velocity, Euler angles and their rates, in team order
        self.state_space = Box(-np.inf, np.inf, (n * STATE_SIZE,), dtype=np.float64)
        self.metadata = {**self.metadata, "render_fps": 1.0 / scenario.control.sample_time}
        self._screen = None  # what render() draws with, made at the first episode's reset
        self._rng = np.random.default_rng(scenario.seed)
        self._episodes = 0
        self._flight = Flight(scenario, controller=self._team)
        self._plant = None
        self.flown: Scenario | None = None

    # -- the PettingZoo API ----------------------------------------------------------------
    def observation_space(self, agent: str):
        return self.observation_spaces[agent]

    def action_space(self, agent: str):
        return self.action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start an episode: a new scene and plant, the scenario's starts (jittered by the episode's
        seed when `start_jitter` > 0).  The episode's seed: `seed`; without one, the scenario's
        seed for the first episode, then one drawn from the generator of the last seed given
        (deterministic).  `options` is not used."""
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ConfigError(f"seed: expected an integer >= 0, got {seed!r:.40}")
            self._rng = np.random.default_rng(int(seed))
            episode_seed = int(seed)
        elif self._episodes == 0:
            episode_seed = self.scenario.seed
        else:
            episode_seed = int(self._rng.integers(2 ** 31 - 1))
        self._episodes += 1
        flight = self._flight
        flight.reset(episode_seed)
        self.flown, self.scene, self._plant = flight.scenario, flight.scene, flight.plant
        self.safety_distance = 2 * self.flown.avoidance.safety_radius
        self._over = False
        self.agents = list(self.possible_agents)
        self._start_screen()
        seen = flight.seen
        observations = {a: self.layout.observe(self._index[a], seen) for a in self.agents}
        return observations, {a: self._progress() for a in self.agents}

    def _team(self, scenario: Scenario, scene, links):
        """The episode's controller: the DMC agents among the caller's (`mjdmc.envs.mixed`)."""
        return DmcAgents(scenario, scene, self._dmc, links) if len(self._dmc) else NoAgents()

    def step(self, actions: Mapping[str, np.ndarray]):
        """Fly one control period with the caller agents' `actions` ({agent: (4,) action})."""
        if self._plant is None:
            raise MjdmcError("step: call reset() first")
        if self._over:
            raise MjdmcError("step: the episode is over (terminated or truncated); call reset()")
        own, out_of_range = self._caller_actions(actions)
        flight, plant = self._flight, self._plant
        if self.action_kind == "rotor":  # the caller's forces go to the motors as they are
            override = Override(self._own, axis_inputs_of_forces(own, flight.seen.take(self._own), self.quad),
                                rotor_forces=own, out_of_range=out_of_range)
        else:
            override = Override(self._own, own)
        contacts = plant.contacts.counts
        touched = contacts.quad_steps + contacts.obstacle_steps
        flight.step(override)
        states = flight.states
        contact = contacts.quad_steps + contacts.obstacle_steps > touched
        flipped = np.abs(states.euler[:, :2]).max(axis=1) > FLIP_ANGLE
        terminated = bool(contact or flipped.any())
        truncated = flight.count >= self.steps
        outcome = StepOutcome(time=plant.time, agents=self.team_agents, states=states,
                              formation_error=float(formation_error(states.position[None], self.formation_offsets,
                                                                    self.altitudes)[0]),
                              pair_distances=_pair_distances(states.position), safety_distance=self.safety_distance,
                              contact=contact, flipped=flipped, terminated=terminated,
                              steps_left=self.steps - flight.count)
        rewards = self._rewards(outcome)
        live = self.agents
        seen = flight.seen
        observations = {a: self.layout.observe(self._index[a], seen) for a in live}
        if self._screen is not None:
            self._screen.step(plant.time, states)
        infos = {a: self._progress() for a in live}
        if terminated or truncated:
            self._over = True
            final = self.metrics()
            for a in live:
                infos[a]["metrics"] = dict(final)
            self.agents = []
        return (observations, rewards, {a: terminated for a in live}, {a: truncated for a in live}, infos)

    def state(self) -> np.ndarray:
        """The global state (`state_space`): per agent in team order, position [m], velocity [m/s], roll,
        pitch, yaw [rad] and their rates [rad/s], 12 numbers each."""
        if self._plant is None:
            raise MjdmcError("state: call reset() first")
        s = self._flight.states
        return np.concatenate([s.position, s.velocity, s.euler, s.euler_rates], axis=1).reshape(-1)

    def render(self) -> np.ndarray | None:
        """`render_mode="rgb_array"`: the scene now, (480, 640, 3) uint8 (the video's renderer, with each agent's
        trail since the reset); "human": MuJoCo's viewer is drawn at every step, and this returns None;
        None: nothing (None)."""
        if self._plant is None:
            raise MjdmcError("render: call reset() first")
        return self._screen.frame(self._flight.states) if self._screen is not None else None

    def close(self) -> None:
        if self._screen is not None:
            self._screen.close()
            self._screen = None
        if self._plant is not None:
            self._flight.close()
        self._plant = None
        self.agents = []

    def _start_screen(self) -> None:
        """A new screen for the episode's new scene (`mjdmc.envs.screen`)."""
        if self._screen is not None:
            self._screen.close()
            self._screen = None
        if self.render_mode is not None:
            self._screen = Screen(self.render_mode, self.flown, self.scene, self._plant)
            self._screen.step(self._plant.time, self._flight.states)

    # -- what the environment tells besides the API --------------------------------------
    @property
    def time(self) -> float:
        """Simulated time of the episode [s]."""
        return 0.0 if self._plant is None else self._plant.time

    def message_senders(self, agent: str) -> list[str]:
        """The agents whose messages fill `agent`'s message slots, in slot order."""
        return [self.team_agents[j] for j in self.layout.senders[self._index[agent]]]

    def trajectory(self) -> dict[str, np.ndarray]:
        """The episode's time series so far, with the arrays and meaning of `mjdmc.run.RunResult.trajectory`
        (one row per step flown; the caller's agents' solve time and desired position are NaN; in
        rotor mode their `inputs` are the axis inputs equivalent to their forces)."""
        if self._plant is None or self._flight.count == 0:
            return {}
        return self._flight.trajectory()

    def metrics(self) -> dict:
        """The episode's metrics so far (`mjdmc.flight.Flight.metrics`: `mjdmc.sim.metrics.summarise` and the
        realism's; solve times over the DMC agents; `wall_time_s` the time spent flying the steps)."""
        if self._plant is None or self._flight.count == 0:
            raise MjdmcError("metrics: no step flown yet")
        traj = self.trajectory()
        traj["solve_time"] = traj["solve_time"][:, self._dmc]
        flown = self.flown
        metrics = self._flight.metrics(traj)
        metrics.update(controller="env", action=self.action_kind, dmc_agents=list(self.dmc_agents),
                       caller_agents=list(self.possible_agents), seed=flown.seed, start_jitter_m=flown.start_jitter)
        return metrics

    # -- helpers ---------------------------------------------------------------------------
    def _caller_actions(self, actions) -> tuple[np.ndarray, int]:
        """(A, 4) the live caller agents' actions in team order, clipped to their Box, and how many
        entries were outside it; a one-line ConfigError for a missing, unknown or malformed action."""
        if not isinstance(actions, Mapping):
            raise ConfigError(f"actions: expected a dict {{agent: action}}, got {type(actions).__name__}")
        for name in actions:
            if name not in self.agents:
                raise ConfigError(f"actions.{name!s:.20}: not a live agent of this environment "
                                  f"(expected keys among {self.agents})")
        rows = []
        for i in self._own:
            name = self.team_agents[i]
            if name not in actions:
                raise ConfigError(f"actions.{name}: missing (every live agent acts each step)")
            rows.append(agent_action(name, actions[name]))
        if not rows:
            return np.zeros((0, 4)), 0
        space = self.action_spaces[self.possible_agents[0]]
        return clip_actions(space, np.array(rows))

    def _rewards(self, outcome: StepOutcome) -> dict[str, float]:
        given = self.reward_function(outcome)
        rewards = {}
        for name in self.agents:
            if isinstance(given, Mapping) and name not in given:
                raise ConfigError(f"reward: returned no reward for {name}")
            try:
                mapped = isinstance(given, Mapping)
                rewards[name] = float(given[name] if mapped else np.asarray(given, dtype=float)[self._index[name]])
            except (TypeError, ValueError, IndexError):
                raise ConfigError(f"reward: expected a number for {name} (a dict {{agent: reward}} or one number "
                                  f"per agent in team order), got {type(given).__name__}") from None
        return rewards

    def _progress(self) -> dict:
        """The run's metrics so far that cost nothing to keep (infos of every step)."""
        plant, states = self._plant, self._flight.states
        dist, contacts = plant.distances, plant.contacts.counts
        return {"time_s": plant.time,
                "formation_error_m": float(formation_error(states.position[None], self.formation_offsets,
                                                           self.altitudes)[0]),
                "min_pair_distance_m": dist.min_pair_distance if dist.min_pair else None,
                "safety_violation_s": dist.safety_violation_time,
                "quad_contacts": contacts.quad_steps, "obstacle_contacts": contacts.obstacle_steps,
                "flipped_agents": flipped_agents(states.euler[None])}


def _pair_distances(position: np.ndarray) -> np.ndarray:
    """(N, N) centre distances [m], inf on the diagonal."""
    d = np.linalg.norm(position[:, None] - position[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    return d


def parallel_env(scenario: Scenario | str | Path, action: str = "axis", dmc_agents=(),
                 reward: RewardFunction | None = None, render_mode: str | None = None) -> MjdmcParallelEnv:
    """The PettingZoo parallel environment of `scenario` (a `Scenario`, a path or a shipped name):
    `action` "axis" or "rotor", the agents `dmc_agents` flown by our DMC, `reward` a callable
    replacing `mjdmc.envs.reward.formation_reward`, `render_mode` None, "rgb_array" or "human"."""
    return MjdmcParallelEnv(scenario, action=action, dmc_agents=dmc_agents, reward=reward, render_mode=render_mode)
