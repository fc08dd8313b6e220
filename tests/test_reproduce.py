"""`mjdmc reproduce`: every thesis scenario flown, REPORT.md beside the thesis' numbers."""

import re
from pathlib import Path

import pytest

from mjdmc.cli import main
from mjdmc.plots import FIGURES
from mjdmc.reproduce import THESIS, scenario_files


def _image_links(markdown: Path) -> list[Path]:
    return [markdown.parent / link for link in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", markdown.read_text())]


def test_reproduce_reduced_set_writes_report_figures_and_doc(tmp_path):
    out, doc = tmp_path / "rep", tmp_path / "docs" / "reproduction.md"
    assert main(["reproduce", "--out", str(out), "--only", "baseline", "case4", "--duration", "2", "--jobs", "2",
                 "--doc", str(doc)]) == 0
    report = (out / "REPORT.md").read_text()
    assert "## Table 6.2" in report and "## Safety" in report and "## Why results differ" in report
    rows = [line for line in report.splitlines() if line.startswith(("| baseline |", "| case4 |"))]
    assert len(rows) == 4  # one row per scenario in each table
    assert "| case4 |" in report and "1.605" in report  # the thesis' quoted obstacle distance beside ours
    assert "safe with jittered starts" in report
    import json
    metrics = json.loads((out / "metrics.json").read_text())
    assert [r["seed"] for r in metrics["case4"]["perturbed"]] == [1, 2]
    assert all(r["start_jitter_m"] == 0.001 for r in metrics["case4"]["perturbed"])
    for name in ("baseline", "case4"):
        for fig in FIGURES:
            assert (out / "runs" / name / f"{fig}.png").stat().st_size > 10_000
        assert (out / "runs" / name / "metrics.json").exists()
    links = _image_links(out / "REPORT.md") + _image_links(doc)
    assert len(links) == 8 and all(p.exists() for p in links)


def test_reproduce_rejects_unknown_names_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["reproduce", "--out", str(out), "--only", "case9"]) == 2
    assert capsys.readouterr().err.strip() == \
        "mjdmc: error: --only: expected names of scenarios/thesis/*.toml, got 'case9'"
    assert not out.exists()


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
