"""Start-up: what the light commands and the API's first calls load (the times are in BENCHMARKS.md,
"Start-up"; here, which heavy modules are executed, in a fresh interpreter each)."""

import json
import subprocess
import sys

import pytest

#: modules that cost a noticeable share of a second to import, and what needs each
HEAVY = ("mujoco", "dm_control.mjcf", "scipy", "qpsolvers", "highspy", "numba", "rerun", "matplotlib", "gymnasium",
         "pettingzoo", "ray", "imageio")


def loaded_after(code: str) -> list[str]:
    """The HEAVY modules executed (not merely registered to load on first use) after running `code`."""
    probe = (f"import sys, json\n{code}\n"
             f"print(json.dumps([m for m in {list(HEAVY)!r} if m in sys.modules "
             f"and type(sys.modules[m]).__name__ != '_LazyModule']))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_api_loads_no_heavy_module_and_reading_a_scenario_only_scipy():
    """SciPy's graph search checks the topology (`has_spanning_tree`); a run needs SciPy anyway."""
    assert loaded_after("import mjdmc.run\nfrom mjdmc.run import load_scenario, simulate") == []
    assert loaded_after("from mjdmc.run import load_scenario\n"
                        "load_scenario('thesis/case2'); load_scenario('swarm/circle16')") == ["scipy"]


@pytest.mark.parametrize("argv", [["list"], ["--version"], ["run", "thesis/case2", "--set", "control.nope=1"],
                                  ["run", "no/such/scenario"], ["campaign", "thesis/case2", "--seeds", "x",
                                                                "--out", "/nonexistent/c"]])
def test_light_commands_and_error_exits_load_no_heavy_module(argv):
    assert loaded_after(f"from mjdmc.apps.cli import main\nmain({argv!r})") == []


def test_a_thesis_run_loads_neither_the_recording_nor_the_figures_nor_qpsolvers(tmp_path):
    """Case 2's rule weighs one axis per row: its problems go to ProxSuite directly, not through qpsolvers.
    Numba is loaded: the physics' own kernels are compiled (the rotors' thrust axes, the pair minima)."""
    loaded = loaded_after(f"from mjdmc.apps.cli import main\nassert main(['run', 'thesis/case2', '--duration', "
                          f"'0.05', '--out', {str(tmp_path / 'o')!r}, '--quiet']) == 0")
    assert "mujoco" in loaded and not {"rerun", "matplotlib", "qpsolvers"} & set(loaded)


def test_a_scenario_names_the_dmc_controller_without_importing_the_team():
    """The controller registry names the built-in "dmc" and imports its team on the first look-up."""
    probe = ("import sys\nfrom mjdmc.scenario import load_scenario\nload_scenario('thesis/case2')\n"
             "from mjdmc.control.protocol import controller_factory, controller_names\n"
             "assert 'dmc' in controller_names() and 'mjdmc.control.multiagent.team' not in sys.modules\n"
             "from mjdmc import register_controller\n"
             "try:\n    register_controller('dmc', lambda scenario, scene: None)\nexcept Exception as err:\n"
             "    print(err)\n"
             "assert controller_factory('dmc').__module__ == 'mjdmc.control.multiagent.team'\n")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "controller 'dmc' is registered already (pass replace=True)"
