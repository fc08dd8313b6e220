"""mjdmc: MuJoCo testbed for multiple quadcopters flown by distributed DMC.

The public API (imported on first use, so `import mjdmc` stays light):

    from mjdmc import load_scenario, simulate
    result = simulate(load_scenario("thesis/case2", ["duration=10"]))
    result.metrics["min_pair_distance_m"]

- scenarios and runs: `load_scenario`, `Scenario`, `simulate`, `RunResult`, `write_outputs`,
  `pair_label` (how the metrics name a pair of agents: `Q1-2`);
- extending: `register_avoidance_rule` (with `AvoidanceConfig`, `Knowledge`, `OutputRows`,
  `RuleContext`), `register_controller` (with `TeamController`, `StepTelemetry`), `register_plant` (with
  `PlantCapabilities`); docs/extending.md;
- errors: `MjdmcError` (the root), `ConfigError` (bad input), `SimulationError`.

Importing mjdmc, loading a scenario and building a scene leave os.environ as it was
(`mjdmc.plant.scene.pymjcf`); only rendering a video sets MUJOCO_GL (`mjdmc.apps.video`).
"""

from mjdmc.errors import ConfigError, MjdmcError, SimulationError

_LAZY = {
    "load_scenario": "mjdmc.scenario", "Scenario": "mjdmc.scenario",
    "simulate": "mjdmc.run", "RunResult": "mjdmc.run", "write_outputs": "mjdmc.apps.run_files",
    "pair_label": "mjdmc.sim.distances",
    "register_avoidance_rule": "mjdmc.control.avoidance", "AvoidanceConfig": "mjdmc.control.avoidance",
    "Knowledge": "mjdmc.control.avoidance", "OutputRows": "mjdmc.control.avoidance",
    "RuleContext": "mjdmc.control.avoidance",
    "register_controller": "mjdmc.control.protocol", "TeamController": "mjdmc.control.protocol",
    "StepTelemetry": "mjdmc.control.protocol",
    "register_plant": "mjdmc.sim.plant", "PlantCapabilities": "mjdmc.sim.plant",
}

__all__ = ["ConfigError", "MjdmcError", "SimulationError", *_LAZY]
__version__ = "0.1.0"


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'mjdmc' has no attribute {name!r}")
