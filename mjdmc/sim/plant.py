"""What the closed loop needs from a plant, the registry of the plants a scenario can fly on, and
what each can do.

Registered here: `plant = "mujoco"` (default): MuJoCo rigid bodies, ground and
contacts (`mjdmc.sim.stepping.Simulation`).  `"linear"` and `"nonlinear"`: the
thesis' own models (3.27)-(3.30) and (3.26) (`mjdmc.sim.model_plant.ModelPlant`).
Every plant holds the controller's axis inputs over the control period,
integrates in whole physics steps, reports `AgentStates` with the same
meaning and feeds the same `DistanceMonitor`.

Another plant is one factory and one registration (docs/extending.md, "A
plant"): `register_plant(name, factory, capabilities=PlantCapabilities(...))`.
What a scenario may ask of a plant (rotor actions and `motor_out` faults,
the air, the sensor model, ...) is decided by its `PlantCapabilities`, never
by its name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from mjdmc.errors import ConfigError
from mjdmc.plant.mixer import MixResult
from mjdmc.plant.scene import Scene
from mjdmc.plant.state import AgentStates
from mjdmc.registry import Registry
from mjdmc.sim.contacts import ContactCounts
from mjdmc.sim.distances import DistanceMonitor
from mjdmc.sim.model_plant import ModelPlant
from mjdmc.sim.stepping import Simulation

PLANTS = ("mujoco", "linear", "nonlinear")  # the built-in plants, in the order they are listed
SENSOR_MODELS = ("mujoco", "state")


class HasContactCounts(Protocol):
    counts: ContactCounts


class PhysicsMonitor(Protocol):
    """Watches the positions of every physics step (e.g. `mjdmc.sim.flying.FlyingDistances`)."""

    def update_batch(self, times: np.ndarray, positions: np.ndarray) -> None:
        """`times` (S,) [s] of one control period's physics steps, `positions` (S, N, 3) [m] after each."""
        ...


class Plant(Protocol):
    """A plant of the closed loop (`mjdmc.sim.loop.fly`).

    Attributes:
        kind: the name it is registered under (`make_plant` sets it).
        scene: the static scene (starts, quad constants, obstacles, timestep).
        control_period: delta [s], a whole number of physics steps.
        has_ground: whether a ground exists (`PlantCapabilities.ground`).
        distances: physics-rate pair distances, obstacle clearances, lowest altitude.
        contacts: `.counts` of physics steps with contacts (0 without bodies).
        saturated_rotor_commands: rotor force requests outside [0, f_max].
    """

    kind: str
    scene: Scene
    control_period: float
    has_ground: bool
    distances: DistanceMonitor
    contacts: HasContactCounts
    saturated_rotor_commands: int

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        ...

    def observe(self) -> AgentStates:
        """Every agent's state now."""
        ...

    def apply(self, axis_inputs: np.ndarray, states: AgentStates) -> MixResult:
        """Hold (N, 4) axis inputs (x, y, z, psi) over the next control period."""
        ...

    def advance(self) -> None:
        """Integrate one control period."""
        ...

    def add_before_step(self, hook: Callable[[], None]) -> None:
        """Call `hook()` before every physics step, after the hooks added before it (external forces,
        rotor faults); a plant without physics bodies refuses it (`ConfigError`)."""
        ...

    def add_monitor(self, monitor: PhysicsMonitor) -> None:
        """Feed `monitor` every control period's physics-rate positions, as `distances` is fed."""
        ...


@dataclass(frozen=True)
class PlantCapabilities:
    """What a plant does beyond flying axis inputs; every check and piece of a run that depends on the
    plant asks these, not its name.

    Attributes:
        rotors: each agent's four rotor forces are driven in `scene.data` before every physics step
            (the environments' `action = "rotor"`, the `motor_out` fault; needs `plant.before_step`).
        air: MuJoCo's fluid model and `xfrc_applied` act on the bodies (`[physics]` wind, gust, drag,
            downwash; with `ground`, ground effect; needs `plant.before_step`).
        ground: a ground plane the agents stand on and can land on (as `Plant.has_ground`).
        contacts: MuJoCo contacts between bodies are counted (else `contacts.counts` stay 0).
        sensors: what `[sensing]` reads: "mujoco", the scene's MuJoCo sensors in `scene.data` (needs
            `plant.thrust_axes`), or "state", readings made from `observe()` (`mjdmc.sim.sensing`).
        thesis_model: one of the thesis' own models (`mjdmc reproduce` scores it as such).
        wrapped_angles: Euler angles reported in (-pi, pi] (else as integrated, unwrapped; the
            environments' observation bounds).
    """

    rotors: bool = False
    air: bool = False
    ground: bool = False
    contacts: bool = False
    sensors: Literal["mujoco", "state"] = "state"
    thesis_model: bool = False
    wrapped_angles: bool = False

    def __post_init__(self) -> None:
        for name in ("rotors", "air", "ground", "contacts", "thesis_model", "wrapped_angles"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"PlantCapabilities.{name}: expected True or False, got {getattr(self, name)!r}")
        if self.sensors not in SENSOR_MODELS:
            raise ConfigError(f"PlantCapabilities.sensors: expected one of {SENSOR_MODELS}, got {self.sensors!r}")

    def summary(self) -> str:
        """`rotors, air, ground, contacts; sensors: mujoco; angles wrapped` (what is true, for listings)."""
        flags = [name for name in ("rotors", "air", "ground", "contacts", "thesis_model") if getattr(self, name)]
        return ", ".join([*(f.replace("_", " ") for f in flags), f"sensors: {self.sensors}",
                          "angles wrapped" if self.wrapped_angles else "angles unwrapped"])


#: factory(scene, control_period [s], safety_distance [m], mixer) -> Plant
PlantFactory = Callable[[Scene, float, float, str], Plant]


@dataclass(frozen=True)
class PlantEntry:
    """A registered plant: its factory and its capabilities."""

    factory: PlantFactory
    capabilities: PlantCapabilities


_PLANTS: Registry[PlantEntry] = Registry("plant", "plant")


def register_plant(name: str, factory: PlantFactory, *, capabilities: PlantCapabilities,
                   replace: bool = False) -> PlantFactory:
    """Register `factory(scene, control_period, safety_distance, mixer) -> Plant` as plant `name`, doing
    what `capabilities` says; the first line of its docstring describes it in `mjdmc list`."""
    if not isinstance(capabilities, PlantCapabilities):
        raise ConfigError(f"plant {name!r}: capabilities: expected a PlantCapabilities, got {capabilities!r:.60}")
    if not callable(factory):
        raise ConfigError(f"plant {name!r}: factory: expected a callable, got {factory!r:.60}")
    _PLANTS.add(name, PlantEntry(factory, capabilities), replace)
    return factory


def plant_capabilities(name: str) -> PlantCapabilities:
    """The capabilities of the registered plant `name` (ConfigError naming `plant` if there is none)."""
    return _PLANTS.get(name).capabilities


def plant_factory(name: str) -> PlantFactory:
    """The factory of the registered plant `name` (ConfigError naming `plant` if there is none)."""
    return _PLANTS.get(name).factory


def plant_names() -> list[str]:
    """The registered plants: the built-in ones (PLANTS) first, then the others by name."""
    names = _PLANTS.names()
    return [*(p for p in PLANTS if p in names), *(p for p in names if p not in PLANTS)]


def make_plant(kind: str, scene: Scene, control_period: float = 0.05, safety_distance: float = 1.5,
               mixer: str = "clip") -> Plant:
    """The registered plant `kind` for `scene`, stepping `control_period` [s], watching `safety_distance`
    (2 r_s) [m], its rotor forces from the `mixer` mode (`mjdmc.plant.mixer`; the thesis' models only
    report them); its `kind` is set to the registered name."""
    plant = plant_factory(kind)(scene, control_period, safety_distance, mixer)
    plant.kind = kind
    return plant


def _mujoco(scene: Scene, control_period: float, safety_distance: float, mixer: str) -> Simulation:
    """MuJoCo rigid bodies with rotor thrusts, contacts and the ground (the default)."""
    return Simulation(scene, control_period=control_period, safety_distance=safety_distance, mixer=mixer)


def _linear(scene: Scene, control_period: float, safety_distance: float, mixer: str) -> ModelPlant:
    """The thesis' linear model (3.27)-(3.30), no ground, no contacts."""
    return ModelPlant(scene, "linear", control_period=control_period, safety_distance=safety_distance, mixer=mixer)


def _nonlinear(scene: Scene, control_period: float, safety_distance: float, mixer: str) -> ModelPlant:
    """The thesis' nonlinear model (3.26), no ground, no contacts."""
    return ModelPlant(scene, "nonlinear", control_period=control_period, safety_distance=safety_distance,
                      mixer=mixer)


register_plant("mujoco", _mujoco, capabilities=PlantCapabilities(
    rotors=True, air=True, ground=True, contacts=True, sensors="mujoco", wrapped_angles=True))
register_plant("linear", _linear, capabilities=PlantCapabilities(thesis_model=True))
register_plant("nonlinear", _nonlinear, capabilities=PlantCapabilities(thesis_model=True))
