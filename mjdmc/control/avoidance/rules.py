"""Avoidance rules as plug-ins: what an agent knows in, linear rows on its predicted outputs out.

A rule turns what a set of agents know at one control step (`Knowledge`:
each agent's own position and prediction, the messages it received, the
static obstacles) into `OutputRows`: rows

    lower <= w . y_hat(t + k) <= upper,   k = first .. last,

on the agent's predicted positions y_hat = (x, y, z) over the horizon,
y_hat(t + k) = free(k) + (G du)(k) (the thesis' (5.4)-(5.5) when w is a unit
vector).  The DMC turns rows that bound one axis into that axis' output
constraints and, when a rule couples axes, solves x, y and z together
(`mjdmc.control.dmc.problems`).  The same rule object serves one agent or the
whole team (its inputs are arrays over the agents being stepped), so the
per-agent and the batched engines share it.

A new rule is one factory and one registration, from any module:

    @register_avoidance_rule("mine", validate=check_mine)
    def make_mine(config: AvoidanceConfig, context: RuleContext) -> AvoidanceRule: ...

and a scenario selects it with `[avoidance] method = "mine"` (its own
parameters under `[avoidance.params]`); see docs/extending.md.

A rule may declare the settings it needs as its defaults (`defaults=`): a
table of dotted scenario keys, or a function of the scenario tree that
returns one.  The scenario loader applies each key the user did not write
(`implied_settings`) and records which it applied (`Scenario.method_defaults`).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from mjdmc.control.messages import Inbox
from mjdmc.errors import ConfigError
from mjdmc.registry import Registry


@dataclass(frozen=True)
class RuleContext:
    """What a rule may know when it is built: team size, horizon n_p [steps], sample time [s],
    the static sphere obstacles (centres (M, 3) [m], radii (M,) [m])."""

    n_agents: int
    horizon: int
    sample_time: float
    obstacle_centers: np.ndarray
    obstacle_radii: np.ndarray


@dataclass(frozen=True)
class MovingSpheres:
    """What A agents know of K spheres moving at constant velocity, as measured at the control instant:
    centres (A, K, 3) [m] and velocities (A, K, 3) [m/s] (noisy under `[sensing]`), radii (K,) [m], and
    `known` (A, K): whether the sphere's surface is within the agent's `avoidance.sensing_range` (a
    rule ignores the others)."""

    centers: np.ndarray
    velocities: np.ndarray
    radii: np.ndarray
    known: np.ndarray

    def take(self, rows) -> "MovingSpheres":
        """The spheres as the agents `rows` (indices into the A agents) know them."""
        return MovingSpheres(self.centers[rows], self.velocities[rows], self.radii, self.known[rows])

    def predicted(self, agent: np.ndarray, sphere: np.ndarray, ahead: np.ndarray) -> np.ndarray:
        """(F, 3, S) the centres of the F (agent, sphere) pairs `ahead` (S,) [s] from now, on the measured
        straight line (agent indexes the A agents, sphere the K spheres)."""
        return (self.centers[agent, sphere][:, :, None]
                + self.velocities[agent, sphere][:, :, None] * np.asarray(ahead, dtype=float)[None, None, :])


@dataclass(frozen=True)
class Knowledge:
    """What A agents (team indices `agents`) know at time `time` [s]: their measured positions (A, 3)
    [m] and velocities (A, 3) [m/s], their corrected free predictions (A, 3, n_p) of x, y, z over the
    horizon (4.14), the messages they received (`inbox.receiver` indexes the A agents), and the
    static obstacles (known to every agent).  For a rule that `wants_predictions`, `plan` (A, 3, n_p)
    is what each agent broadcast as its own prediction (the same array its receivers see in
    `Inbox.prediction`; None otherwise).  `moving`: the spheres that move, as each agent measures
    them (None: the scenario has none)."""

    agents: np.ndarray
    time: float
    position: np.ndarray
    velocity: np.ndarray
    prediction: np.ndarray
    inbox: Inbox
    obstacle_centers: np.ndarray
    obstacle_radii: np.ndarray
    plan: np.ndarray | None = None
    moving: MovingSpheres | None = None

    @property
    def size(self) -> int:
        return len(self.agents)


@dataclass(frozen=True)
class OutputRows:
    """R rows lower <= weights . y_hat(t + k) <= upper for k = first .. last (1-based horizon steps,
    inclusive); `agent` (R,) indexes the A agents of the `Knowledge`; weights (R, 3) on (x, y, z).
    `deadlocks` (A,): deadlocks the rule detected at this step, per agent (None: the rule does not
    detect any); the team counts them in the run's `deadlocks` metric."""

    agent: np.ndarray
    weights: np.ndarray
    first: np.ndarray
    last: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    deadlocks: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.agent)

    @classmethod
    def none(cls) -> "OutputRows":
        z = np.zeros(0)
        return cls(z.astype(int), np.zeros((0, 3)), z.astype(int), z.astype(int), z, z)

    @classmethod
    def axis_bounds(cls, lower: np.ndarray, upper: np.ndarray, horizon: int) -> "OutputRows":
        """Rows from per-agent axis bounds (A, 3), constant over the whole horizon (+-inf: no row)."""
        agent, axis = np.nonzero(np.isfinite(lower) | np.isfinite(upper))
        weights = np.zeros((len(agent), 3))
        weights[np.arange(len(agent)), axis] = 1.0
        ones = np.ones(len(agent), dtype=int)
        return cls(agent, weights, ones, ones * horizon, lower[agent, axis], upper[agent, axis])

    @classmethod
    def concatenate(cls, parts: list["OutputRows"]) -> "OutputRows":
        if not parts:
            return cls.none()
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in
                     ("agent", "weights", "first", "last", "lower", "upper")))


def sampled_steps(last: int, growth: float) -> np.ndarray:
    """1-based horizon steps 1 .. last at growing spacing: k -> k + max(1, floor(growth k)), and `last`
    (growth 0: every step).  For growth 0.2 and last = 180: 27 steps, every step up to 10, then 12, 14,
    16, 19, 22, 26, ... 151, 180: dense where the moves change the prediction fast, sparse where it
    has settled."""
    steps = [1]
    while steps[-1] < last:
        steps.append(min(last, steps[-1] + max(1, int(growth * steps[-1]))))
    return np.array(steps)


class AvoidanceRule(Protocol):
    """An avoidance rule for a team; `wants_predictions`: whether the agents must broadcast their
    predicted trajectories (`Inbox.prediction`).  Optional `couples_axes` (default True): False for a
    rule each of whose rows weighs one axis, so that the compiled kernel of the coupled problems (Numba)
    is loaded only if coupled rows come all the same.  Optional `tilt_stiffness` (default
    `mjdmc.control.dmc.agents.TILT_STIFFNESS`, 1000): the scale of the DMC's tilt rows against the rule's
    own rows, where a softened problem's relaxation moves both."""

    wants_predictions: bool

    def rows(self, knowledge: Knowledge) -> OutputRows: ...


#: factory(config: mjdmc.control.avoidance.AvoidanceConfig, context) -> AvoidanceRule
RuleFactory = Callable[[Any, RuleContext], AvoidanceRule]
#: validate(config: AvoidanceConfig, n_agents) raises ConfigError for a configuration the rule cannot fly,
#: `avoidance.params` included (unknown keys, values out of range; `check_no_params` for a rule without any)
RuleValidator = Callable[[Any, int], None]
#: the settings a rule implies: {dotted scenario key: value}, or a function of the scenario tree (what the
#: user wrote, overrides applied) returning that table
RuleDefaults = Mapping[str, Any] | Callable[[dict], Mapping[str, Any]]


def check_no_params(config) -> None:
    """A rule without parameters: `avoidance.params` is empty, else a one-line ConfigError naming its first key."""
    if config.params:
        key = sorted(map(str, config.params))[0]
        raise ConfigError(f"avoidance.params.{key}: unknown key (avoidance.method = {config.method!r} has no "
                          f"parameters)")


@dataclass(frozen=True)
class RuleSpec:
    """A registered rule: its name, factory, the check of its configuration for n agents, the
    settings it implies where the user writes none (`defaults`, see `implied_settings`), and the
    settings it cannot fly without (`requires`: {dotted key: (value, why)}, see `check_requirements`)."""

    name: str
    factory: RuleFactory
    validate: RuleValidator | None = None
    defaults: RuleDefaults | None = None
    requires: Mapping[str, tuple[Any, str]] | None = None


_RULES: Registry[RuleSpec] = Registry("avoidance rule", "avoidance.method", reserved=("none",))


def register_avoidance_rule(name: str, factory: RuleFactory | None = None, *, validate: RuleValidator | None = None,
                            defaults: RuleDefaults | None = None,
                            requires: Mapping[str, tuple[Any, str]] | None = None, replace: bool = False):
    """Register `factory` as avoidance rule `name` (usable as a decorator).  `validate(config,
    n_agents)` raises `ConfigError` for a configuration the rule cannot fly; `defaults` the settings
    the rule implies (`{"physics.mixer": "attitude", ...}`, or `defaults(tree) -> {...}` for settings
    that depend on the scenario), applied wherever the scenario does not set them; `requires`
    {dotted key: (value, why)} the settings it cannot fly without: implied where the scenario does not
    set them, and a scenario that sets another value is refused in one line saying why."""
    register = _RULES.decorator(name, lambda f: RuleSpec(name, f, validate, defaults, requires), replace)
    return register if factory is None else register(factory)


def _written(tree: dict, key: str) -> tuple[bool, Any]:
    """Whether the dotted `key` is in the scenario tree (the user wrote it, in the file or by --set),
    and its value there (None if not)."""
    node: Any = tree
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return False, None
        node = node[part]
    return True, node


def _rule_of(tree: dict) -> RuleSpec | None:
    """The registered rule the scenario tree names (`avoidance.method`), None for "none"."""
    method = tree.get("avoidance", {}).get("method", "none")
    return None if method == "none" or not isinstance(method, str) else _RULES.get(method)


def implied_settings(tree: dict) -> dict[str, Any]:
    """{dotted key: value} of the settings the scenario's rule (`avoidance.method`) implies and the tree
    does not set: what the user wrote always wins.  A rule without defaults, or no rule: {}."""
    spec = _rule_of(tree)
    if spec is None:
        return {}
    table = {} if spec.defaults is None else (spec.defaults(copy.deepcopy(tree)) if callable(spec.defaults)
                                              else dict(spec.defaults))
    table.update({key: value for key, (value, _) in (spec.requires or {}).items()})
    return {key: copy.deepcopy(value) for key, value in table.items() if not _written(tree, key)[0]}


def check_requirements(tree: dict) -> None:
    """One-line `ConfigError` naming the key when the scenario sets a value other than one its rule
    (`avoidance.method`) `requires`."""
    spec = _rule_of(tree)
    if spec is None or not spec.requires:
        return
    for key, (value, why) in spec.requires.items():
        written, given = _written(tree, key)
        if written and given != value:
            raise ConfigError(f"{key}: avoidance.method = {_toml(spec.name)} needs {_toml(value)} ({why}), "
                              f"got {_toml(given)} (set {key} = {_toml(value)})")


def _toml(value: Any) -> str:
    """A value as a scenario file writes it: strings in double quotes, booleans in lower case."""
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return str(value).lower() if isinstance(value, bool) else repr(value)


def avoidance_rule(name: str) -> RuleSpec:
    """The registered rule `name` (ConfigError naming `avoidance.method` if there is none)."""
    return _RULES.get(name)


def avoidance_rule_names() -> list[str]:
    return _RULES.names()
