"""`mjdmc reproduce`: every thesis scenario flown, REPORT.md beside the thesis' numbers."""

import re
from pathlib import Path

import pytest

from mjdmc.apps.cli import main
from mjdmc.apps.plots import FIGURES
from mjdmc.apps.reproduce import THESIS, scenario_files
from mjdmc.sim.distances import pair_label


def _image_links(markdown: Path) -> list[Path]:
    return [markdown.parent / link for link in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", markdown.read_text())]


def test_reproduce_reduced_set_writes_report_figures_and_doc(tmp_path):
    out, doc = tmp_path / "rep", tmp_path / "docs" / "reproduction.md"
    assert main(["reproduce", "--out", str(out), "--only", "baseline", "case4", "--duration", "2", "--jobs", "2",
                 "--doc", str(doc)]) == 0
    report = (out / "REPORT.md").read_text()
    assert "## Table 6.2" in report and "## Safety" in report and "## Why results differ" in report
    assert "## Three plants" in report
    rows = [line for line in report.splitlines() if line.startswith(("| baseline |", "| case4 |"))]
    assert len(rows) == 6  # one row per scenario in each table
    assert "| case4 |" in report and "1.605" in report  # the thesis' quoted obstacle distance beside ours
    assert "safe with jittered starts" in report
    import json
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["case4"]) == {"mujoco", "linear", "nonlinear"}
    assert [r["seed"] for r in metrics["case4"]["mujoco"]["perturbed"]] == [1, 2]
    assert all(r["start_jitter_m"] == 0.001 for r in metrics["case4"]["mujoco"]["perturbed"])
    for name in ("baseline", "case4"):
        for folder in (out / "runs" / name, out / "runs" / "linear" / name, out / "runs" / "nonlinear" / name):
            for fig in FIGURES:
                assert (folder / f"{fig}.png").stat().st_size > 10_000
        for plant in ("linear", "nonlinear"):
            assert json.loads((out / "runs" / plant / name / "metrics.json").read_text())["plant"] == plant
        # the three-plant row holds the thesis' closest pair beside each plant's
        row = [line for line in report.splitlines() if line.startswith(f"| {name} |")][-1]
        m = metrics[name]
        assert " / ".join(f"{m[p]['min_pair_distance_m']:.2f}" for p in ("mujoco", "linear", "nonlinear")) in row
        assert f"({pair_label(*m['mujoco']['min_pair'])}, " in report  # the closest pair by its label
    links = _image_links(out / "REPORT.md") + _image_links(doc)
    assert len(links) == 8 and all(p.exists() for p in links)


def test_reproduce_rejects_unknown_names_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["reproduce", "--out", str(out), "--only", "case9"]) == 2
    assert capsys.readouterr().err.strip() == \
        "mjdmc: error: --only: expected names of scenarios/thesis/*.toml, got 'case9'"
    assert not out.exists()


def test_reproduce_rejects_unknown_plants(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["reproduce", "--out", str(out), "--only", "case2", "--plants", "mujoco", "rigid"]) == 2
    assert capsys.readouterr().err.strip() == \
        "mjdmc: error: --plants: expected some of mujoco, linear, nonlinear, got 'rigid'"
    assert not out.exists()


def _metrics(safe: bool, consensus: float | None = 110.0, tilt: float = 0.1, q23: float = 1.0,
             contacts: int = 0, when: float = 15.0) -> dict:
    return {"safety_violation_s": 0.0 if safe else 1.0, "obstacle_violation_s": 0.0, "quad_contacts": contacts,
            "obstacle_contacts": 0, "consensus_time_s": consensus, "max_abs_roll_rad": tilt,
            "max_abs_pitch_rad": tilt / 2, "min_pair_distance_m": q23, "min_pair": [2, 3], "min_pair_time_s": when,
            "pair_min_distance_m": {"Q2-3": q23, "Q1-4": 2.0}, "min_obstacle_clearance_m": None, "min_altitude_m": 0.0,
            "flipped_agents": [], "last_constraint_active_s": 20.0,
            "solve_time_ms": {a: {"mean": 0.1} for a in ("x", "y", "z", "psi")}}


def test_attribution_rests_on_the_thesis_models():
    from mjdmc.apps.reproduce import attribution

    def fly(mujoco, linear, nonlinear):
        return {"mujoco": {"ok": mujoco}, "linear": {"ok": linear}, "nonlinear": {"ok": nonlinear}}

    def ok(m):
        return m["ok"]

    assert attribution(fly(False, True, True), ok) == "physics"
    assert attribution(fly(False, False, False), ok) == "controller"
    assert attribution(fly(False, True, False), ok) == "nonlinearity"
    assert attribution(fly(False, False, True), ok) == "unclear"
    assert attribution({"mujoco": {"ok": False}}, ok) == "untested"
    jittered = {"ok": False, "perturbed": [{"ok": False}, {"ok": True}]}  # MuJoCo reproduces with jittered starts
    assert attribution(dict(fly(False, True, True), mujoco=jittered), ok) == "sensitive"
    assert attribution(dict(fly(False, False, False), mujoco=jittered), ok) == "controller"
    assert attribution({"mujoco": {"ok": False}, "linear": {"error": "x"}, "nonlinear": {"ok": True}}, ok) == "physics"


def test_case1_cause_follows_the_three_plants():
    """The ground is named as the cause of Case 1 only when the thesis' models reach consensus and MuJoCo does not."""
    from mjdmc.apps.reproduce import CAUSES, causes

    mujoco = _metrics(True, consensus=None)
    physics = causes({"case1": {"mujoco": mujoco, "linear": _metrics(True), "nonlinear": _metrics(True)}})
    stuck = _metrics(True, consensus=None)
    controller = causes({"case1": {"mujoco": mujoco, "linear": stuck, "nonlinear": stuck}})
    alone = causes({"case1": {"mujoco": mujoco}})
    (p,), (c,), (a,) = ([s for s in out if s.startswith("Case 1")] for out in (physics, controller, alone))
    assert CAUSES["physics"] in p and "no ground" in p and CAUSES["controller"] not in p
    assert CAUSES["controller"] in c and CAUSES["physics"] not in c and "(5.12)" in c
    assert CAUSES["untested"] in a


def test_angle_and_baseline_causes_follow_the_three_plants():
    from mjdmc.apps.reproduce import CAUSES, causes

    tilted, small = _metrics(True, tilt=1.0), _metrics(True, tilt=0.15)
    (angles,) = [s for s in causes({"case2": {"mujoco": tilted, "linear": small, "nonlinear": small}})
                 if s.startswith("Angles")]
    assert CAUSES["physics"] in angles and CAUSES["controller"] not in angles
    (angles,) = [s for s in causes({"case2": {"mujoco": tilted, "linear": small, "nonlinear": tilted}})
                 if s.startswith("Angles")]
    assert CAUSES["nonlinearity"] in angles and CAUSES["physics"] not in angles
    touching = _metrics(False, q23=0.62, contacts=50)
    (base,) = [s for s in causes({"baseline": {"mujoco": touching, "linear": _metrics(False, q23=0.3, when=4.0),
                                               "nonlinear": _metrics(False, q23=0.3, when=5.0)}})
               if s.startswith("Baseline")]
    assert "that part is physics" in base and "When: " in base and CAUSES["physics"] in base
    (base,) = [s for s in causes({"baseline": {"mujoco": _metrics(False, q23=0.3), "linear": _metrics(False, q23=0.3),
                                               "nonlinear": _metrics(False, q23=0.3)}}) if s.startswith("Baseline")]
    assert "that part is physics" not in base and CAUSES["controller"] in base


def test_every_thesis_scenario_has_reference_values():
    assert {f.stem for f in scenario_files()} == set(THESIS)


@pytest.mark.slow
def test_full_reproduction_runs_every_scenario(tmp_path):
    out = tmp_path / "rep"
    assert main(["reproduce", "--out", str(out), "--jobs", "2"]) == 0
    report = (out / "REPORT.md").read_text()
    for name in THESIS:
        assert f"| {name} |" in report
    assert "Runs that failed" not in report
