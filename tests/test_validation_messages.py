"""Every validation message of the core modules in full, and the values at the edges of what they
accept: a message is the user's only guide, so a test pins each (docs/testing.md, mutation testing)."""

import numpy as np
import pytest

from mjdmc.control.avoidance import AvoidanceConfig
from mjdmc.control.multiagent.consensus import validate_adjacency
from mjdmc.errors import ConfigError


@pytest.mark.parametrize("adjacency, n, message", [
    ([[0, 1, 0], [1, 0]], 2, "topology.adjacency: expected a square matrix, got rows of different lengths"),
    ([[0, 1, 0], [1, 0, 1]], 2, "topology.adjacency: expected a square matrix, got shape (2, 3)"),
    ([[0, 1], [1, 0]], 3, "topology.adjacency: expected 3x3 for 3 agents, got 2x2"),
    ([[0, 2], [1, 0]], 2, "topology.adjacency: expected entries 0 or 1"),
    ([[1, 1], [1, 0]], 2, "topology.adjacency: self edges (diagonal entries) must be 0"),
    ([[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]], 4,
     "topology.adjacency: the graph has no directed spanning tree, so consensus cannot be reached"),
])
def test_adjacency_errors_are_these_lines(adjacency, n, message):
    with pytest.raises(ConfigError) as err:
        validate_adjacency(adjacency, n)
    assert str(err.value) == message


def test_a_valid_adjacency_comes_back_as_floats():
    a = validate_adjacency([[0, 1], [1, 0]], 2)
    assert a.dtype == float and a.tolist() == [[0.0, 1.0], [1.0, 0.0]]


def _validates_for_four(config: AvoidanceConfig, ok: bool, refusal: str) -> None:
    """`config.validate(4)` passes if `ok`, else raises the one-line ConfigError matching `refusal`."""
    if ok:
        config.validate(4)
    else:
        with pytest.raises(ConfigError, match=refusal):
            config.validate(4)


@pytest.mark.parametrize("floor, ok", [(0.0, True), (0.5, True), (2.0, True), (-0.1, False)])
def test_the_evasion_floor_accepts_every_height_from_the_ground_up(floor, ok):
    _validates_for_four(AvoidanceConfig("case1", distance=5.0, evasion_floor=floor), ok,
                        r"^avoidance.evasion_floor: expected a number of metres >= 0, got -0.1$")


@pytest.mark.parametrize("steps, ok", [(0, True), (1, True), (40, True), (True, False), (-1, False), (2.5, False)])
def test_the_separating_steps_are_a_whole_number_from_zero(steps, ok):
    config = AvoidanceConfig("separating", params={"steps": steps})
    if ok:
        config.validate(2)
    else:
        with pytest.raises(ConfigError, match=r"^avoidance.params.steps: expected an integer >= 0 \(0: the whole "
                                              r"horizon\), got "):
            config.validate(2)


def test_a_hold_target_of_the_wrong_shape_is_one_line_naming_it(feedback):
    from mjdmc.control.feedback.hold import PositionHold

    with pytest.raises(ConfigError) as err:
        PositionHold(feedback, np.zeros((2, 3)))
    assert str(err.value) == "targets: expected shape (N, 4), got (2, 3)"


@pytest.mark.parametrize("rate", [0.5, 1.0, 20.0])
def test_sensing_rates_of_a_hertz_and_below_are_accepted_when_their_period_is_whole(rate):
    """1/rate = 2 s, 1 s and 0.05 s are 40, 20 and 1 control periods of 0.05 s."""
    from mjdmc.sim.sensing import SensingConfig

    SensingConfig(rate=rate).validate(0.05)
    bad = rate * 1.5 if rate < 20 else 30.0
    with pytest.raises(ConfigError) as err:
        SensingConfig(rate=bad).validate(0.05)
    assert str(err.value) == ("sensing.rate: expected a rate [Hz] whose period 1/rate is a whole number (>= 1) of "
                              f"control periods (control.sample_time = 0.05 s: 20 Hz, 10 Hz, ...), got {bad}")


@pytest.mark.parametrize("sensing_range, ok", [(1.51, True), (2.0, True), (1.5, False), (1.0, False)])
def test_the_sensing_range_must_exceed_twice_the_safety_radius(sensing_range, ok):
    """r_s = 0.75 m: any range beyond 2 r_s = 1.5 m is accepted, 1.5 m and less refused in one line."""
    _validates_for_four(AvoidanceConfig("none", safety_radius=0.75, sensing_range=sensing_range), ok,
                        rf"^avoidance.sensing_range: expected a number of metres > 2 r_s = 1.5, got {sensing_range}$")


def test_explicit_offsets_of_the_wrong_shape_are_one_line_naming_the_key():
    from mjdmc.control.multiagent.formation import FormationConfig

    config = FormationConfig(shape="explicit", offsets=[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    with pytest.raises(ConfigError) as err:
        config.slot_offsets(4)
    assert str(err.value) == "formation.offsets: expected 4 pairs [dx, dy], got shape (3, 2)"


@pytest.mark.parametrize("air, ground, asked, message", [
    (False, True, "physics.drag=true", "physics.drag: needs plant = \"mujoco\" or another plant with air, got "
                                       "plant = 'probe_plant', which has none"),
    (True, False, "physics.ground_effect=true", "physics.ground_effect: needs plant = \"mujoco\" or another plant "
                                                "with air and a ground, got plant = 'probe_plant', which has none"),
])
def test_air_a_plant_cannot_fly_is_named_with_what_it_needs(air, ground, asked, message):
    from mjdmc.run import load_scenario
    from mjdmc.sim.plant import PlantCapabilities, plant_factory, register_plant

    def mujoco_without_some_air(*args):  # defined here, so forgotten after the test (tests/conftest.py)
        return plant_factory("mujoco")(*args)

    register_plant("probe_plant", mujoco_without_some_air, capabilities=PlantCapabilities(
        rotors=True, air=air, ground=ground, contacts=True, sensors="mujoco", wrapped_angles=True))
    with pytest.raises(ConfigError) as err:
        load_scenario("thesis/case2", ["plant=probe_plant", asked])
    assert str(err.value) == message


def test_the_control_periods_and_the_physics_substeps_name_what_they_refuse():
    from mjdmc.sim.loop import control_periods
    from mjdmc.sim.stepping import substeps_per_period

    assert control_periods(1.0, 0.05) == 20 and substeps_per_period(0.05, 0.002) == 25
    refused = [(control_periods, (duration, 0.05), f"duration: expected a positive number of seconds, got {duration}")
               for duration in (0.0, -1.0)]
    refused.append((control_periods, (0.07, 0.05),
                    "duration: expected a whole number (>= 1) of control periods of 0.05 s, got 0.07"))
    refused += [(substeps_per_period, (period, 0.002), f"control.sample_time: expected a positive number, got {period}")
                for period in (0.0, -0.05)]
    refused.append((substeps_per_period, (0.0511, 0.002),
                    "control.sample_time: 0.0511 s is not a whole number of physics timesteps (0.002 s)"))
    for call, args, message in refused:
        with pytest.raises(ConfigError) as err:
            call(*args)
        assert str(err.value) == message


def test_an_unknown_input_constraint_mode_is_named_with_the_modes():
    from mjdmc.control.optimization.kernel import KernelSettings

    with pytest.raises(ConfigError) as err:
        KernelSettings(mode="soft")
    assert str(err.value) == "control.input_constraint: expected one of ('barrier', 'hard'), got 'soft'"
