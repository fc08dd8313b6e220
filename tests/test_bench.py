"""`mjdmc bench`: the harness runs and writes its JSON and Markdown (speed itself is not asserted here)."""

import json

import pytest

from mjdmc.apps.bench import MARK_BEGIN, MARK_END
from mjdmc.apps.bench_scene import SCENES, ring_adjacency, ring_scenario
from mjdmc.apps.cli import main


def test_bench_writes_json_and_replaces_the_markdown_section(tmp_path, capsys):
    md = tmp_path / "BENCHMARKS.md"
    md.write_text(f"# Benchmarks\n\nintro\n\n{MARK_BEGIN}\nold table\n{MARK_END}\n\nafter\n")
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--agents", "4", "--duration", "0.3", "--json", str(out),
                 "--markdown", str(md)]) == 0
    results = json.loads(out.read_text())
    assert {row["scene"] for row in results["loops"]} == set(SCENES)
    for row in results["loops"]:
        assert row["agents"] == 4 and row["physics_hz"] == 240
        # the reported rates are of the 0.3 s asked for, and the ratio is of the two reported loops' rates
        assert row["closed_loop_rtf"] * row["closed_loop_wall_s"] == pytest.approx(0.3, rel=1e-12)
        assert row["mujoco_only_rtf"] * row["mujoco_only_wall_s"] == pytest.approx(0.3, rel=1e-12)
        assert row["cost_ratio"] == pytest.approx(row["mujoco_only_rtf"] / row["closed_loop_rtf"], rel=1e-12)
        assert row["axis_solve"]["count"] == 6 * 4 * 4  # 0.3 s / 0.05 s control steps x agents x axes
    assert results["solvers"]["default"] == "compiled" and {"compiled", "proxqp"} <= set(results["solvers"]["by_solver"])
    # the routes of the swap's coupled problems (it has none in 0.3 s: their replay and counts are
    # test_the_coupled_problems_are_replayed_by_every_route's)
    coupled = results["coupled"]
    assert coupled["default"] == "compiled" and set(coupled["by_route"]) == {"compiled", "daqp", "proxqp"}
    text = md.read_text()
    assert "old table" not in text and text.startswith("# Benchmarks\n\nintro") and text.endswith("after\n")
    assert "| crowded | 4 | 240 Hz |" in text and "mjdmc bench --quick" in text
    for row in results["loops"]:  # the table shows the JSON's rates and ratio
        assert (f"| {row['scene']} | 4 | 240 Hz | {row['closed_loop_rtf']:.1f} | {row['mujoco_only_rtf']:.1f} | "
                f"{row['cost_ratio']:.2f} |") in text


def test_bench_rejects_bad_input(capsys):
    assert main(["bench", "--agents", "2", "--duration", "1"]) == 2
    assert "bench.agents: expected team sizes >= 3" in capsys.readouterr().err


def test_ring_scene_is_the_documented_ring():
    a = ring_adjacency(5)
    assert a.sum(axis=1).tolist() == [2] * 5 and a[0, 4] == a[0, 1] == 1
    s = ring_scenario(8, 1 / 240, 2.0, "crowded")
    assert s.timestep == 1 / 240 and s.duration == 2.0 and len(s.starts) == 8
    assert s.avoidance.method == "case2" and s.avoidance.directions[:4] == ("x", "z", "y", "z")


def test_the_coupled_problems_are_replayed_by_every_route():
    import numpy as np

    from mjdmc.apps.bench import coupled_table
    from tests.test_compiled_kernel import _barrier_batch

    batch = _barrier_batch(np.random.default_rng(3), 5, 6, 30)
    problems = [((b, 4), batch.take(np.array([b]))) for b in range(batch.size)]
    table = coupled_table(problems, 4, 1 / 240)
    assert table["problems"] == 5 and set(table["by_route"]) == {"compiled", "daqp", "proxqp"}
    for stats in table["by_route"].values():
        assert stats["count"] == 5 and 0 < stats["median_us"] <= stats["p99_us"]


def test_the_routes_table_flies_both_per_axis_routes_in_turn(tmp_path):
    from mjdmc.apps.bench import markdown, routes_row

    row = routes_row(4, 1 / 240, 0.2, 2, ("proxqp", "compiled"), progress=lambda *_: None)
    assert row["routes"] == ["proxqp", "compiled"] and set(row["by_route"]) == {"proxqp", "compiled"}
    for route in row["routes"]:
        stats = row["by_route"][route]
        assert len(stats["walls_s"]) == 2 and stats["cost_ratio"] == stats["wall_s"] / row["mujoco_only_wall_s"]
        assert stats["axis_solve"]["count"] == 4 * 4 * 4  # 0.2 s / 0.05 s control steps x agents x axes
    assert row["ratio"] == row["by_route"]["compiled"]["wall_s"] / row["by_route"]["proxqp"]["wall_s"]
    text = markdown({"machine": {k: "x" for k in ("processor", "cores", "machine", "python", "mujoco", "numpy")},
                     "config": {"duration_s": 0.2, "repeats": 2, "solver": None}, "loops": [], "routes": [row]},
                    "mjdmc bench")
    assert "| 4 | 240 Hz |" in text and "wall compiled / proxqp" in text


def test_every_named_section_is_replaced_between_its_own_markers(tmp_path):
    from mjdmc.apps.bench import markers, update_markdown

    md = tmp_path / "BENCHMARKS.md"
    begin, end = markers("scene")
    md.write_text(f"# B\n\n{MARK_BEGIN}\nbench table\n{MARK_END}\n\n{begin}\nold\n{end}\ntail\n")
    update_markdown(md, f"{begin}\nnew\n{end}", "scene")
    assert md.read_text() == f"# B\n\n{MARK_BEGIN}\nbench table\n{MARK_END}\n\n{begin}\nnew\n{end}\ntail\n"
    update_markdown(md, "<!-- outputs:begin -->\nx\n<!-- outputs:end -->", "outputs", "What the outputs cost")
    assert md.read_text().endswith("## What the outputs cost\n\n<!-- outputs:begin -->\nx\n<!-- outputs:end -->\n")
