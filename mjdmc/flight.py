"""One scenario's run, one control period at a time: the steppable flight every run goes through.

    flight = Flight(load_scenario("thesis/case2"))
    flight.reset()
    while not flight.done:
        record = flight.step()          # a `mjdmc.sim.loop.StepRecord`
    result = flight.result()            # what `mjdmc.run.simulate` returns

`reset(seed)` builds the episode: the scene (once), the plant the scenario names, the realism pieces
of `mjdmc.realism` on it (sensors, radio, faults, air), then the team (the registered controller
`scenario.controller`, or the `controller` given: a `TeamController`, flown for one episode, or a
factory `(scenario, scene[, links])` called at every reset), and starts the observers.  `step()`
flies one control period through `mjdmc.sim.loop.control_step`; `step(override)` puts a caller's
commands (`mjdmc.sim.loop.Override`) in place of the controller's for some agents, as the
environments do (an agent held by a "hover" fault keeps its failsafe).  `states` and `seen` are the
true state and what the controller reads now.  `simulate`, the environments (`mjdmc.envs`) and the
benchmarks fly through this class; the Rerun recording, the video and the viewer are its observers.

Observers (`RunObserver`): `start(scenario, scene, plant)` at each reset, `step(time, states,
inputs, telemetry)` after each control period's inputs are held and before the plant advances,
`close()` once the episode's result is taken (`result()` or `close()`).
"""

from __future__ import annotations

import dataclasses
import time as clock
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from mjdmc.errors import ConfigError, MjdmcError

if TYPE_CHECKING:  # imported where they are used, so that importing this module stays light
    from mjdmc.control.protocol import StepTelemetry, TeamController
    from mjdmc.plant.state import AgentStates
    from mjdmc.scenario import Scenario
    from mjdmc.sim.loop import Override, StepRecord
    from mjdmc.sim.plant import Plant

__all__ = ["Flight", "RunObserver", "RunResult", "TelemetryLog"]


class RunObserver(Protocol):
    """Watches a run as it is simulated (e.g. `mjdmc.apps.recording.RerunObserver`): `start` once the
    scene, plant and controller exist, `step` after every control step (read only), `close` at the end."""

    def start(self, scenario: Scenario, scene, plant: Plant) -> None: ...

    def step(self, time: float, states, inputs: np.ndarray, telemetry: StepTelemetry) -> None: ...

    def close(self) -> None: ...


@dataclass
class RunResult:
    """What a run produced."""

    scenario: Scenario
    metrics: dict
    trajectory: dict
    team: TeamController
    simulation: Plant


class TelemetryLog:
    """The controller's telemetry of every control step, as the time series of `timeseries.npz`."""

    def __init__(self, n_agents: int):
        from mjdmc.control.protocol import COUNTERS

        self.n = n_agents
        self.solve_time: list[np.ndarray] = []
        self.constraint_active: list[np.ndarray] = []
        self.desired: list[np.ndarray] = []
        self.totals = {name: 0 for name in COUNTERS}
        self.reported = set()

    def append(self, report: StepTelemetry) -> None:
        n = self.n
        self.solve_time.append(np.full((n, 4), np.nan) if report.solve_time is None else np.array(report.solve_time))
        self.constraint_active.append(np.zeros((n, 3), bool) if report.constraint_active is None
                                      else np.array(report.constraint_active))
        self.desired.append(np.full((n, 4), np.nan) if report.desired is None else np.array(report.desired))
        for name, values in (report.counters or {}).items():
            self.totals[name] += int(np.sum(values))
            self.reported.add(name)

    def arrays(self) -> dict[str, np.ndarray]:
        n = self.n
        return {"solve_time": np.asarray(self.solve_time).reshape(-1, n, 4),
                "constraint_active": np.asarray(self.constraint_active).reshape(-1, n, 3),
                "desired": np.asarray(self.desired).reshape(-1, n, 4)}

    def counters(self) -> dict[str, int | None]:
        """Run totals of the controller's counters (None: the controller does not count it)."""
        return {name: (self.totals[name] if name in self.reported else None) for name in self.totals}


def _is_instance(controller: Any) -> bool:
    """A controller object (it computes), as opposed to a factory (a function or a class)."""
    return not isinstance(controller, type) and callable(getattr(controller, "compute", None))


class Flight:
    """A scenario flown one control period at a time (module docstring).

    Attributes (after `reset`):
        scenario: the scenario flown (its `seed` the episode's).
        scene, plant: the episode's scene and plant (`mjdmc.sim.plant.Plant`).
        team: the team controller built or given; `controller`: the one that flies (`team`, inside the
            "hover" failsafe under hover faults).
        realism: the sensors, radio, faults and air (`mjdmc.realism.Realism`).
        steps: control periods per episode (duration / delta); `count`: those flown.
    """

    def __init__(self, scenario: Scenario, controller: TeamController | Callable | None = None,
                 observers: Sequence[RunObserver] = ()):
        from mjdmc.scenario import Scenario
        from mjdmc.sim.loop import control_periods

        if not isinstance(scenario, Scenario):
            raise ConfigError(f"Flight: expected a Scenario, got {type(scenario).__name__} {scenario!r:.60}; "
                              f"read a scenario file with mjdmc.run.load_scenario(path)")
        if controller is not None and not _is_instance(controller) and not callable(controller):
            raise ConfigError(f"controller: expected a TeamController or a factory (scenario, scene[, links]) -> "
                              f"TeamController, got {type(controller).__name__}")
        self.base = scenario
        self.steps = control_periods(scenario.duration, scenario.control.sample_time)
        self._given = controller
        self._observers = tuple(observers)
        self._episodes = 0
        self._open = False
        self.plant: Plant | None = None
        self.scenario = scenario
        self.count = 0

    # -- the episode ----------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Build a new episode (module docstring); `seed` replaces the scenario's seed (None: keep it)."""
        from mjdmc.control.protocol import controller_factory, takes_links
        from mjdmc.plant.scene import SceneConfig, build_scene
        from mjdmc.realism import Realism
        from mjdmc.sim.loop import Trajectory
        from mjdmc.sim.plant import make_plant

        if self._given is not None and _is_instance(self._given) and self._episodes:
            raise MjdmcError("reset: a controller given as an object flies one episode; give Flight a factory "
                             "(scenario, scene[, links]) -> TeamController to fly more")
        self._close_observers()
        scenario = self.base if seed is None else dataclasses.replace(self.base, seed=int(seed))
        self.scenario = scenario
        self.scene = scene = build_scene(SceneConfig(starts=scenario.flown_starts(), obstacles=scenario.obstacles,
                                                     timestep=scenario.timestep,
                                                     safety_radius=scenario.avoidance.safety_radius))
        self.plant = plant = make_plant(scenario.plant, scene, control_period=scenario.control.sample_time,
                                        safety_distance=2 * scenario.avoidance.safety_radius, mixer=scenario.mixer)
        self.realism = realism = Realism(scenario, scene, plant)
        if self._given is not None and _is_instance(self._given):
            team, linked = self._given, False
            messaging = getattr(team, "network", None) is not None  # its consensus messages are counted
        else:
            factory = self._given if self._given is not None else controller_factory(scenario.controller)
            linked = messaging = takes_links(factory)
            team = factory(scenario, scene, links=realism.links) if linked else factory(scenario, scene)
        self.team = team
        self.controller = realism.controller(team, linked=linked, messaging=messaging)
        self._episodes += 1
        self.count = 0
        self.wall_time = 0.0
        self._log = Trajectory()
        self._telemetry = TelemetryLog(scene.n_agents)
        self._now: tuple[AgentStates, AgentStates] | None = None
        for observer in self._observers:
            observer.start(scenario, scene, plant)
        self._open = True

    @property
    def done(self) -> bool:
        """Whether the episode has flown its duration (True before the first reset)."""
        return self.plant is None or self.count >= self.steps

    @property
    def time(self) -> float:
        """Simulated time of the episode [s] (0 before the first reset)."""
        return 0.0 if self.plant is None else self.plant.time

    @property
    def states(self) -> AgentStates:
        """Every agent's true state now (the plant's)."""
        return self._observe()[0]

    @property
    def seen(self) -> AgentStates:
        """What the controller reads now: `states`, or under `[sensing]` the estimate (read once per instant)."""
        return self._observe()[1]

    def step(self, override: Override | None = None) -> StepRecord:
        """Fly one control period (with `override`'s commands for the agents it names)."""
        from mjdmc.interrupt import check_stop
        from mjdmc.sim.loop import control_step

        if self.plant is None:
            raise MjdmcError("step: call reset() first")
        if self.count >= self.steps:
            raise MjdmcError(f"step: the episode has flown its {self.steps} control periods; call reset()")
        if not self._open:
            raise MjdmcError("step: the episode's result was taken (its observers closed); call reset()")
        tic = clock.perf_counter()
        check_stop()
        states, seen = self._observe()
        if override is not None:
            override = self._checked(override)
        record = control_step(self.plant, self.controller, states, seen, override)
        self._log.append(record)
        self._telemetry.append(record.telemetry)
        for observer in self._observers:
            observer.step(record.time, states, record.inputs, record.telemetry)
        self.plant.advance()
        self.count += 1
        self._now = None
        self.wall_time += clock.perf_counter() - tic
        return record

    # -- what the episode produced ----------------------------------------------------------
    def trajectory(self) -> dict[str, np.ndarray]:
        """The time series so far (`RunResult.trajectory`), one row per control period flown."""
        self._require_steps("trajectory")
        trajectory = self._log.arrays()
        trajectory.update(self._telemetry.arrays())
        # the sensing has estimated the instant after the last step too when `seen` was read there
        trajectory.update({key: value[:self.count] for key, value in self.realism.arrays().items()})
        return trajectory

    def metrics(self, trajectory: dict[str, np.ndarray] | None = None) -> dict:
        """The metrics so far (`mjdmc.sim.metrics.summarise` and `mjdmc.realism`'s), from `trajectory`
        (default: `trajectory()`)."""
        from mjdmc.sim.metrics import summarise

        self._require_steps("metrics")
        scenario, n = self.scenario, self.scene.n_agents
        if trajectory is None:
            trajectory = self.trajectory()
        metrics = summarise(scenario.name, trajectory, self.plant, scenario.formation.slot_offsets(n),
                            scenario.formation.altitudes(n), self.wall_time, self._telemetry.counters())
        metrics["controller"] = scenario.controller
        metrics["seed"] = scenario.seed
        metrics["start_jitter_m"] = scenario.start_jitter
        metrics["method_defaults"] = dict(scenario.method_defaults)
        metrics.update(self.realism.metrics(trajectory, self.plant, metrics))
        return metrics

    def result(self) -> RunResult:
        """The episode's result (what `mjdmc.run.simulate` returns); closes the observers."""
        trajectory = self.trajectory()
        self.close()
        return RunResult(self.scenario, self.metrics(trajectory), trajectory, self.team, self.plant)

    def close(self) -> None:
        """Close the observers of the episode (once); the episode can be read, not flown on."""
        self._close_observers()

    # -- helpers ------------------------------------------------------------------------------
    def _close_observers(self) -> None:
        if self._open:
            self._open = False
            for observer in self._observers:
                observer.close()

    def _require_steps(self, what: str) -> None:
        if self.plant is None or self.count == 0:
            raise MjdmcError(f"{what}: no control period flown yet")

    def _observe(self) -> tuple[AgentStates, AgentStates]:
        if self.plant is None:
            raise MjdmcError("call reset() first")
        if self._now is None:
            states = self.plant.observe()
            sensing = self.realism.sensing
            self._now = (states, states if sensing is None else sensing.estimate(self.plant.time, states))
        return self._now

    def _checked(self, override: Override) -> Override:
        """`override` validated, without the agents the "hover" failsafe holds now."""
        from mjdmc.sim.loop import Override

        n = self.scene.n_agents
        agents = np.asarray(override.agents)
        if agents.ndim != 1 or not np.issubdtype(agents.dtype, np.integer) or (len(agents) and (
                agents.min() < 0 or agents.max() >= n or len(np.unique(agents)) != len(agents))):
            raise ConfigError(f"override.agents: expected distinct team indices in [0, {n - 1}], got {agents!r:.60}")
        for name in ("inputs", "rotor_forces"):
            value = getattr(override, name)
            if value is None:
                if name == "inputs":
                    raise ConfigError("override.inputs: expected (A, 4) axis inputs, got None")
                continue
            value = np.asarray(value, dtype=float)
            if value.shape != (len(agents), 4) or not np.all(np.isfinite(value)):
                raise ConfigError(f"override.{name}: expected ({len(agents)}, 4) finite numbers, got shape "
                                  f"{value.shape}")
        held = self.realism.hovering(self.plant.time)[agents] if len(agents) else np.zeros(0, bool)
        if not held.any():
            return override
        keep = ~held
        rotor = None if override.rotor_forces is None else np.asarray(override.rotor_forces)[keep]
        return Override(agents[keep], np.asarray(override.inputs)[keep], rotor, override.out_of_range)
