"""The thesis' Cases fly the same when the scenario's geometry is translated in x-y or turned by 90 degrees
about z: Table 5.1 bounds x and y by the shape of the prediction (rising or falling), Table 5.2 by the
direction of motion, and the consensus by relative offsets, so nothing depends on where the origin lies
or how the axes are named.  (z is not moved: the ground and z_min = 0 are physical.)

One exception is the thesis' own: Table 5.1's shapes (g) and (h), a prediction as high at the conflict as at
the horizon's end (sigma_1 = sigma_2: an agent at rest, whose free response is flat), always cap from above,
x_max = sigma_1, whichever way the axis points.  A turn by 90 degrees reverses one axis, so a flat prediction
capped from above becomes one capped from below, and Case 2 (the agents start at rest, inside r_a) parts by
about 2 cm.  The control runs: the "side" variant of the rule (no such shapes) flies turned bit for bit as
written, and a mirror that keeps the axes' signs (x and y swapped) agrees to 1e-6 m.

Under the package's readings.  The thesis files' u^-(0) = 0 is not invariant: with no MPC input at the
first step the state feedback u_f = -K x regulates to the origin, so a shifted scenario starts with another
pull (Case 2 shifted by SHIFT tilts 0.57 rad against 0.16 unshifted) and the formation ends centred on the
origin with psi = 0 wherever it started (the test of a zero initial input and
`test_the_initial_input_decides_where_the_formation_ends`).  The options of ours for Cases 2
and 4 fly the same turned, and Case 4's (on u^-(0) = hold) shifted too, over 12 s
(`test_the_options_of_ours_fly_the_same_wherever_their_geometry_lies`)."""

import copy
import tomllib

import numpy as np
import pytest

from mjdmc.control.avoidance import AvoidanceConfig
from mjdmc.control.dmc.config import DmcConfig
from mjdmc.control.multiagent.formation import ring_offsets
from mjdmc.resources import resolve_scenario
from mjdmc.run import simulate
from mjdmc.scenario import scenario_from_tree

SHIFT = np.array([37.5, -12.25])
SECONDS = 12.0
#: [m, rad] the moved geometry's rounding differs (x + 37.5 is not x), and where a problem is on the edge of
#: feasibility that can decide whether it is softened (Case 2 turned: 91 softened problems against 90), so
#: the outcomes agree to rounding-driven differences, not bit for bit
OUTCOME_TOLERANCE = 1e-3


#: the package's readings, where the thesis files write the sweep's (docs/readings.md)
PACKAGE_CONTROL = {k: getattr(DmcConfig(), k) for k in ("initial_input", "setpoint_start", "rate_bounds")}
PACKAGE_AVOIDANCE = {k: getattr(AvoidanceConfig(), k) for k in ("bound", "ground_row")}


def _tree(name: str, package: bool = True) -> dict:
    tree = tomllib.loads(resolve_scenario(f"thesis/{name}").read_text())
    tree["duration"] = SECONDS
    tree["plant"] = "linear"
    if package:
        tree["control"].update(PACKAGE_CONTROL)
        tree["avoidance"].update(PACKAGE_AVOIDANCE)
    return tree


def _moved(tree: dict, turn: bool, shift: np.ndarray) -> dict:
    """`tree` with every x-y position (starts, obstacle centres, formation offsets) turned by +90 degrees
    about z (x, y) -> (-y, x) when `turn`, then shifted by `shift` [m]; Case 2's directions x and y swap."""
    out = copy.deepcopy(tree)

    def xy(p):
        p = np.asarray(p, dtype=float)
        return (np.array([-p[1], p[0]]) if turn else p) + shift

    for agent in out["agents"]:
        agent["start"][:2] = xy(agent["start"][:2]).tolist()
    for obstacle in out.get("obstacles", []):
        obstacle["center"][:2] = xy(obstacle["center"][:2]).tolist()
    form = out.setdefault("formation", {})
    if turn:
        offsets = ring_offsets(len(out["agents"]), form.get("radius", 7.5)) if form.get("shape", "ring") == "ring" \
            else np.asarray(form["offsets"], dtype=float)
        form["shape"], form["offsets"] = "explicit", [[-o[1], o[0]] for o in offsets.tolist()]
        av = out.get("avoidance", {})
        if "directions" in av:
            av["directions"] = [{"x": "y", "y": "x"}.get(d, d) for d in av["directions"]]
    return out


def _outcome(tree: dict) -> dict:
    m = simulate(scenario_from_tree(tree)).metrics
    return {"pair": m["min_pair_distance_m"], "which": m["min_pair"], "tilt": max(m["max_abs_roll_rad"],
                                                                                m["max_abs_pitch_rad"]),
            "obstacle": m["min_obstacle_clearance_m"], "low": m["min_altitude_m"]}


CASES = [pytest.param(name, turn, id=f"{name}-{'turned' if turn else 'shifted'}")
         for name in ("case1", "case2", "case3", "case4") for turn in (False, True)
         if (name, turn) != ("case2", True)]


def _agree(base: dict, moved: dict, tolerance: float) -> None:
    assert moved["which"] == base["which"], (base, moved)
    for key in ("pair", "tilt", "obstacle", "low"):
        if base[key] is None:
            assert moved[key] is None
        else:
            assert moved[key] == pytest.approx(base[key], abs=tolerance), (key, base, moved)


@pytest.mark.parametrize("name, turn", CASES)
def test_a_case_flies_the_same_wherever_its_geometry_lies(name, turn):
    tree = _tree(name)
    _agree(_outcome(tree), _outcome(_moved(tree, turn, SHIFT)), OUTCOME_TOLERANCE)


def test_case_2_turned_parts_only_by_table_5_1s_upward_caps_of_flat_predictions():
    tree = _tree("case2")
    base, turned = _outcome(tree), _outcome(_moved(tree, True, np.zeros(2)))
    _agree(base, turned, 0.05)  # the same pair, within 5 cm
    assert abs(turned["pair"] - base["pair"]) > OUTCOME_TOLERANCE  # the shapes (g), (h) do part them
    tree["avoidance"]["rule"] = "side"
    side, side_turned = _outcome(tree), _outcome(_moved(tree, True, np.zeros(2)))
    _agree(side, side_turned, 1e-9)


def test_a_zero_initial_input_makes_the_outcome_depend_on_where_the_origin_lies():
    """The control experiment behind the docstring's last paragraph: Case 2 as its file writes it (u^-(0) = 0),
    shifted by SHIFT, tilts otherwise than unshifted; under the package's readings it does not (above)."""
    base = simulate(scenario_from_tree(_tree("case2", package=False))).metrics
    moved = simulate(scenario_from_tree(_moved(_tree("case2", package=False), False, SHIFT))).metrics
    tilt = [max(m["max_abs_roll_rad"], m["max_abs_pitch_rad"]) for m in (base, moved)]
    assert abs(tilt[1] - tilt[0]) > 0.1


@pytest.mark.parametrize("initial_input", ["zero", "hold"])
def test_the_initial_input_decides_where_the_formation_ends(initial_input):
    """The baseline shifted by SHIFT, 60 s on the linear model.  u^-(0) = 0: the feedback (4.1) regulates x, y
    and psi to the absolute zero and consensus over the undirected ring only shapes the team, so the formation ends
    centred on the origin with psi = 0 wherever it started (the thesis' yaw "converged to a value of 0 radians"
    from starts of mean 0.25 rad, Figs. 6.9, 6.13).  u^-(0) = hold: each agent's start is an equilibrium, the
    consensus keeps the team's mean, so the formation ends centred on the starts' centroid with psi at their
    mean yaw."""
    tree = _moved(_tree("baseline", package=False), False, SHIFT)
    tree["duration"] = 60.0
    tree["control"]["initial_input"] = initial_input
    trajectory = simulate(scenario_from_tree(tree)).trajectory
    starts = np.array([agent["start"] for agent in tree["agents"]])
    centre, yaw = trajectory["position"][-1, :, :2].mean(axis=0), trajectory["euler"][-1, :, 2]
    expected_centre, expected_yaw = ((np.zeros(2), 0.0) if initial_input == "zero"
                                     else (starts[:, :2].mean(axis=0), starts[:, 3].mean()))
    assert np.linalg.norm(starts[:, :2].mean(axis=0)) > 40.0  # far from the origin
    np.testing.assert_allclose(centre, expected_centre, atol=0.01)
    np.testing.assert_allclose(yaw, expected_yaw, atol=1e-3)


#: the options of ours that keep Case 2's pairs apart and Case 4 off its spheres (docs/readings.md)
OURS = {"case2": {"control": {"tilt_limit": 0.245}, "avoidance": {"rule": "side"}},
        "case4": {"control": {"tilt_limit": 0.245, "initial_input": "hold"},
                  "avoidance": {"rule": "side", "bound": "prediction"}}}


@pytest.mark.parametrize("name, turn", [("case4", False), ("case4", True), ("case2", True)],
                         ids=["case4-shifted", "case4-turned", "case2-turned"])
def test_the_options_of_ours_fly_the_same_wherever_their_geometry_lies(name, turn):
    """Case 4's options (on u^-(0) = hold) shifted or turned, Case 2's (on the file's u^-(0) = 0) turned:
    the side rule faces the other body whichever way the axes point, and the tilt rows bound roll and
    pitch alike.  (Case 2's shifted is not: u^-(0) = 0, above.)"""
    tree = _tree(name, package=False)
    for section, values in OURS[name].items():
        tree[section].update(values)
    _agree(_outcome(tree), _outcome(_moved(tree, turn, np.zeros(2) if turn else SHIFT)), OUTCOME_TOLERANCE)
