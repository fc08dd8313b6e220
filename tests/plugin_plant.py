"""A plant in one file, as a plug-in (tests/test_plugins.py; docs/extending.md, "A plant"):
`mjdmc run thesis/case2 --plugin tests/plugin_plant.py --set plant=linear_copy`.

"linear_copy" is the thesis' linear model (3.27)-(3.30) registered under another name, with
capabilities of its own: no rotors, no air, no ground, readings made from its state, and not one of
the thesis' models for `mjdmc reproduce`.
"""

from mjdmc import PlantCapabilities, register_plant
from mjdmc.sim.model_plant import ModelPlant


def linear_copy(scene, control_period: float, safety_distance: float, mixer: str) -> ModelPlant:
    """The thesis' linear model again, registered by a plug-in."""
    return ModelPlant(scene, "linear", control_period=control_period, safety_distance=safety_distance, mixer=mixer)


register_plant("linear_copy", linear_copy, capabilities=PlantCapabilities(sensors="state"), replace=True)
