"""tools/robustness.py, the study behind docs/robustness.md, on a very short grid."""

import importlib.util
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _tool():
    spec = importlib.util.spec_from_file_location("robustness_tool", ROOT / "tools" / "robustness.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_the_study_flies_its_points_and_writes_the_report(tmp_path, capsys):
    tool = _tool()
    out, doc = tmp_path / "out", tmp_path / "docs" / "robustness.md"
    doc.parent.mkdir()
    assert tool.main(["--out", str(out), "--doc", str(doc), "--seeds", "1-2", "--duration", "0.2", "--jobs", "2",
                      "--only", "failed agent", "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    rows = summary["points"]
    assert [r["label"] for r in rows] == [f"agent 1 {k} at 10 s" for k in ("motor_out", "silent", "frozen", "hover")]
    assert all(r["runs"] == 2 and r["safe_runs"] == 2 for r in rows)  # 0.2 s: long before anything happens
    text = doc.read_text()
    assert text.startswith(tool.DOC_MARK) and "| agent 1 hover at 10 s | 2/2 (1.00, 0.34–1.00) |" in text
    assert (doc.parent / "robustness" / "safe_rate_failed_agent.png").is_file()
    assert tool.main(["--out", str(out), "--doc", str(doc), "--report-only"]) == 0  # from summary.json alone
    assert doc.read_text() == text


def test_the_study_refuses_bad_options_in_one_line(tmp_path, capsys):
    tool = _tool()
    mine = tmp_path / "notes.md"
    mine.write_text("my notes\n")
    assert tool.main(["--out", str(tmp_path / "o"), "--doc", str(mine), "--seeds", "1", "--quiet"]) == 2
    assert "was not written by tools/robustness.py" in capsys.readouterr().err
    assert mine.read_text() == "my notes\n"
    assert tool.main(["--out", str(tmp_path / "o"), "--only", "gravity", "--quiet"]) == 2
    assert "--only: expected one of" in capsys.readouterr().err
    grid = tool.grid()
    assert not [p for p in grid if p.pending] and len(grid) == 37
    ours = [p for p in grid if p.factor.startswith("separating")]
    assert {p.scenario for p in ours} == {"thesis/case2", "swarm/circle16"} and len(ours) == 9
    assert all("avoidance.method=separating" in p.overrides for p in ours)
