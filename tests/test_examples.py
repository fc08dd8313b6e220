"""The examples of docs/extending.md run: a rule and a controller defined, registered and flown in one file."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("script, expected", [("custom_avoidance.py", "with the midplane rule"),
                                              ("custom_controller.py", "flown by pd_slots")])
def test_example_flies_and_exits_0(script, expected, tmp_path):
    proc = subprocess.run([sys.executable, str(EXAMPLES / script), "3"], capture_output=True, text=True, cwd=tmp_path,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert expected in proc.stdout and "closest pair" in proc.stdout


def test_the_controller_examples_gains_are_parameters_checked_in_one_line(tmp_path):
    """A good gain flies, a bad one is refused before the flight: exit 2 and one line naming the key."""
    run = [sys.executable, str(EXAMPLES / "custom_controller.py"), "1"]
    good = subprocess.run([*run, "controller_params.tilt_max=0.3"], capture_output=True, text=True, cwd=tmp_path,
                          timeout=300)
    assert good.returncode == 0 and "flown by pd_slots" in good.stdout, good.stderr
    bad = subprocess.run([*run, "controller_params.velocity_gain=-1"], capture_output=True, text=True, cwd=tmp_path,
                         timeout=300)
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr == "error: controller_params.velocity_gain: expected a number in (0, 100], got -1\n"


def test_a_registered_coupling_rule_is_solved_over_x_y_z_together():
    """The example's rule couples axes: the team poses one 3 n_u problem per constrained agent."""
    sys.path.insert(0, str(EXAMPLES))
    try:
        import custom_avoidance  # noqa: F401  (registers "midplane")
    finally:
        sys.path.remove(str(EXAMPLES))
    from mjdmc.control.dmc.problems import COUPLED
    from mjdmc.control.protocol import controller_factory
    from mjdmc.plant.scene import SceneConfig, build_scene
    from mjdmc.run import load_scenario, simulate

    scenario = load_scenario("thesis/case2", ["duration=2", "avoidance.method=midplane",
                                              "avoidance.params={range = 9.0, steps = 20}"])
    scene = build_scene(SceneConfig(starts=scenario.starts))
    shapes = []
    team = controller_factory("dmc")(scenario, scene,
                                     problem_hook=lambda group, agents: shapes.append((int(group.slot[0]), group.batch.n)))
    result = simulate(scenario, controller=team)
    assert (COUPLED, 6) in shapes
    assert result.trajectory["constraint_active"].any()
