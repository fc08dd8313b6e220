"""What the simulation loop and the applications need from a team of controllers.

A team controller maps every agent's state to its axis inputs (N, 4) in axis
order (x, y, z, psi): u_x, u_y [rad/s^2] (world-aligned tilt accelerations),
u_z [N] (thrust deviation T - mg), u_psi [rad/s^2].  After each `compute` it
may report `telemetry()` (solve times, constraint activity, predictions,
desired positions, solver counters); the run, its metrics and the Rerun
recording read only this, never a controller's internals, so a controller
that is not ours flies with the same outputs (fields it cannot fill are
None).  Controllers are registered by name (`register_controller`) and
chosen with the scenario key `controller` (default "dmc").  The built-in "dmc"
(`mjdmc.control.multiagent.team`) is registered by name here and imported when
it is first looked up, so that this module imports no controller.

A factory that takes a `links` keyword (`TeamLinks`) is handed, when the flight builds it, what
carries its messages (the radio of `[communication]` and the message faults) and what reads the
moving spheres (`[sensing]`); a factory without it flies only where every message would arrive at
once (`mjdmc.realism` refuses a radio for it in one line).

A controller's own parameters are the scenario's `controller_params` table, checked by the
validator it registers and given to its factory as `scenario.controller_params`; the built-in
controllers take none.
"""

from __future__ import annotations

import copy
import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from mjdmc.errors import ConfigError
from mjdmc.plant.state import AgentStates
from mjdmc.registry import Registry

COUNTERS = ("constrained", "softened", "inexact", "qp_calls", "newton_iterations", "deadlocks")


@dataclass(frozen=True)
class StepTelemetry:
    """What a controller reports about its last step (N agents); None where it has nothing to say.

    Attributes:
        solve_time: (N, 4) computation time per agent and axis [s].
        constraint_active: (N, 3) whether x, y, z carried an output constraint.
        desired: (N, 4) desired (x, y, z, psi) [m, rad].
        predictions: (N, 3, n_p) predicted x, y, z over the horizon [m].
        counters: per name of `COUNTERS`, (N,) counts of this step (problems with output rows,
            the softened and inexact ones among them, QP subproblems, Newton iterations, deadlocks an
            avoidance rule detected).
    """

    solve_time: np.ndarray | None = None
    constraint_active: np.ndarray | None = None
    desired: np.ndarray | None = None
    predictions: np.ndarray | None = None
    counters: dict[str, np.ndarray] | None = None


@runtime_checkable
class TeamController(Protocol):
    """Computes every agent's axis inputs (N, 4) in axis order (x, y, z, psi)."""

    def compute(self, time: float, states: AgentStates) -> np.ndarray: ...


def telemetry_of(controller: TeamController) -> StepTelemetry:
    """The controller's telemetry of its last step (empty if it offers none)."""
    report = getattr(controller, "telemetry", None)
    return report() if callable(report) else StepTelemetry()


@dataclass(frozen=True)
class TeamLinks:
    """What a flight hands a team controller as it is built (its factory's `links` keyword).

    Attributes:
        channel: carries the consensus messages (`transmit(sent)`, `deliver(agents)`,
            `mjdmc.control.multiagent.channel.Channel`); None: every message is delivered at once.
        range_channel: with range sensing, the range-sensed messages over every pair of agents;
            None: they come at once from what is sent.
        obstacle_sensor: reads the spheres that move, `read(time, positions (N, 3))` -> (centres,
            velocities) (N, K, 3) per agent (`mjdmc.sim.moving_obstacles.ObstacleSensor`); None: exact.
    """

    channel: Any = None
    range_channel: Any = None
    obstacle_sensor: Any = None


def takes_links(factory: Callable) -> bool:
    """Whether `factory` accepts the `links` keyword (`TeamLinks`)."""
    try:
        parameters = inspect.signature(factory).parameters
    except (TypeError, ValueError):
        return False
    return "links" in parameters or any(p.kind is p.VAR_KEYWORD for p in parameters.values())


#: factory(scenario: mjdmc.scenario.Scenario, scene: mjdmc.plant.scene.Scene[, links: TeamLinks]) -> TeamController
ControllerFactory = Callable[[Any, Any], TeamController]
#: validate(params: dict, n_agents: int) raises ConfigError (naming `controller_params.<key>`) for parameters
#: the controller cannot fly; `params` holds its defaults overridden by the scenario's
ControllerValidator = Callable[[dict, int], None]
#: the scenario key of a controller's parameters
PARAMS_KEY = "controller_params"


@dataclass(frozen=True)
class ControllerSpec:
    """A registered controller: its name, factory, the check of its parameters and their defaults."""

    name: str
    factory: ControllerFactory
    validate: ControllerValidator | None = None
    defaults: Mapping[str, Any] | None = None

    def params(self, given: Mapping[str, Any], n_agents: int) -> dict[str, Any]:
        """The parameters the controller flies with: its `defaults` overridden by `given` (the scenario's
        `controller_params`), validated.  A key that is not among the defaults is unknown (with defaults);
        a controller registered with neither defaults nor a validator takes none."""
        if self.defaults is None and self.validate is None and given:
            raise ConfigError(f"{PARAMS_KEY}.{sorted(map(str, given))[0]}: unknown key (controller = {self.name!r} "
                              f"has no parameters)")
        if self.defaults is not None:
            unknown = sorted(set(map(str, given)) - set(self.defaults))
            if unknown:
                raise ConfigError(f"{PARAMS_KEY}.{unknown[0]}: unknown key (controller = {self.name!r} takes "
                                  f"{sorted(self.defaults)})")
        params = copy.deepcopy({**(self.defaults or {}), **given})
        if self.validate is not None:
            self.validate(params, n_agents)
        return params


#: the built-in controllers (each a `ControllerSpec` taking no parameters), imported when first flown or described
BUILT_IN_CONTROLLERS = {"dmc": "mjdmc.control.multiagent.team:DMC_CONTROLLER"}
_CONTROLLERS: Registry[ControllerSpec] = Registry("controller", "controller", built_in=BUILT_IN_CONTROLLERS)


def register_controller(name: str, factory: ControllerFactory | None = None, *,
                        validate: ControllerValidator | None = None, defaults: Mapping[str, Any] | None = None,
                        replace: bool = False):
    """Register `factory(scenario, scene) -> TeamController` as controller `name` (usable as a decorator); a
    factory that also takes `links` (`TeamLinks`) gets the flight's message transport when it is built.
    Its parameters are the scenario's `controller_params` table: `defaults` {key: value} (the keys it
    takes, and their values where the scenario gives none), `validate(params, n_agents)` raises
    `ConfigError` for values it cannot fly; the factory reads them as `scenario.controller_params`."""
    register = _CONTROLLERS.decorator(name, lambda f: ControllerSpec(name, f, validate, defaults), replace)
    return register if factory is None else register(factory)


def controller_spec(name: str) -> ControllerSpec:
    """The registered controller `name` (ConfigError naming `controller` if there is none)."""
    return _CONTROLLERS.get(name)


def check_controller(name: str) -> None:
    """ConfigError naming `controller` unless `name` is a registered controller (imports no controller)."""
    _CONTROLLERS.check(name)


def controller_params(name: str, given: Mapping[str, Any], n_agents: int) -> dict[str, Any]:
    """The parameters the registered controller `name` flies with (`ControllerSpec.params`), for a built-in
    controller without importing it (the built-ins take none); ConfigError naming `controller` if there is
    no such controller."""
    check_controller(name)
    if _CONTROLLERS.pending(name):
        return ControllerSpec(name, None).params(given, n_agents)
    return controller_spec(name).params(given, n_agents)
def controller_factory(name: str) -> ControllerFactory:
    """The factory of the registered controller `name` (ConfigError naming `controller` if there is none)."""
    return _CONTROLLERS.get(name).factory


def controller_names() -> list[str]:
    return _CONTROLLERS.names()
