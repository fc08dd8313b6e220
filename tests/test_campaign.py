"""Issue 12, item 4: `mjdmc campaign`, one run per seed, success rates with Wilson intervals; local processes
and Ray; an interrupted campaign keeps its finished runs."""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
from interrupts import sigterm_after_first_sync
from test_cli_safety import snapshot

import mjdmc.run
from mjdmc.apps.campaign import PARTIAL, wilson_interval
from mjdmc.apps.campaign_resume import PLAN
from mjdmc.apps.cli import main
from mjdmc.apps.output import MARKER
from mjdmc.errors import SimulationError

CASE2 = "thesis/case2"
#: measured, not simulated: the only columns that differ between two flights of the same run
TIMING = ("wall_time_s", "realtime_factor", "solve_ms_per_agent_step")


def _rows(folder: Path) -> list[dict]:
    with open(folder / "runs.csv", newline="") as f:
        return list(csv.DictReader(f))


def _physics(row: dict) -> dict:
    """A runs.csv row without the measured times."""
    return {k: v for k, v in row.items() if k not in TIMING and not k.startswith("solve_time_ms.")}


def _summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


@pytest.fixture(scope="module")
def campaign3(tmp_path_factory) -> Path:
    """Case 2 over seeds 1-3, 2 s each, on two local processes."""
    out = tmp_path_factory.mktemp("campaign") / "c3"
    assert main(["campaign", CASE2, "--seeds", "1-3", "--duration", "2", "--jobs", "2", "--out", str(out),
                 "--quiet"]) == 0
    return out


# -- Wilson score interval -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("k, n, low, high", [
    # Newcombe (1998), Stat. Med. 17:857, Table I, method 3 (score interval without continuity correction)
    (81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611), (1, 29, 0.0061, 0.1718),
    (5, 10, 0.2366, 0.7634), (20, 20, 0.8389, 1.0)])
def test_wilson_interval_matches_published_values(k, n, low, high):
    got = wilson_interval(k, n)
    assert got == pytest.approx((low, high), abs=5e-5)


def test_wilson_interval_properties():
    from scipy.stats import binomtest

    z2 = 1.959963984540054 ** 2
    assert wilson_interval(3, 3) == (pytest.approx(3 / (3 + z2), rel=1e-12), 1.0)  # k = n: low = n / (n + z^2)
    for n in (1, 2, 7, 50, 1000):
        for k in range(0, n + 1, max(1, n // 7)):
            low, high = wilson_interval(k, n)
            assert 0 <= low <= k / n <= high <= 1
            assert (low, high) == pytest.approx(tuple(binomtest(k, n).proportion_ci(method="wilson")), abs=1e-12)
            assert wilson_interval(n - k, n) == pytest.approx((1 - high, 1 - low), abs=1e-12)  # symmetric
    assert wilson_interval(0, 5) == (0.0, pytest.approx(z2 / (5 + z2)))
    for bad in ((1, 0), (-1, 3), (4, 3)):
        with pytest.raises(ValueError):
            wilson_interval(*bad)


def test_safe_and_completed_follow_their_definitions():
    from mjdmc.apps.campaign import is_completed, is_safe, max_tilt

    clean = {"safety_violation_s": 0.0, "obstacle_violation_s": 0.0, "quad_contacts": 0, "obstacle_contacts": 0,
             "final_formation_error_m": 0.0999, "max_abs_roll_rad": 0.2, "max_abs_pitch_rad": 0.3}
    assert is_safe(clean) and is_completed(clean) and max_tilt(clean) == 0.3
    for key, value in [("safety_violation_s", 0.002), ("obstacle_violation_s", 0.002), ("quad_contacts", 1),
                       ("obstacle_contacts", 1)]:
        assert not is_safe({**clean, key: value}), key
    assert not is_completed({**clean, "final_formation_error_m": 0.1})


# -- a local campaign against the runs it flies -----------------------------------------------------------------

def test_campaign_rows_are_the_runs_of_mjdmc_run(campaign3, tmp_path):
    rows = _rows(campaign3)
    assert [r["seed"] for r in rows] == ["1", "2", "3"] and {r["status"] for r in rows} == {"ok"}
    records = [json.loads(line) for line in (campaign3 / "runs.jsonl").read_text().splitlines()]
    assert [r["seed"] for r in records] == [1, 2, 3]
    assert len({r["min_pair_distance_m"] for r in rows}) == 3  # every seed moved the starts its own way
    # seed 2 flown alone by `mjdmc run` is the campaign's second row, metric for metric
    single = tmp_path / "single"
    assert main(["run", CASE2, "--duration", "2", "--seed", "2", "--set", "start_jitter=0.001", "--out", str(single),
                 "--quiet"]) == 0
    metrics = json.loads((single / "metrics.json").read_text())
    assert metrics["seed"] == 2 and metrics["start_jitter_m"] == 0.001
    flat = {k: v for k, v in metrics.items() if not isinstance(v, (dict, list))}
    flat.update({f"max_abs_input.{a}": v for a, v in metrics["max_abs_input"].items()})
    row = _physics(rows[1])
    compared = 0
    for key, value in flat.items():
        if key in TIMING:
            continue
        assert row[key] == ("" if value is None else str(value)), key
        compared += 1
    assert compared >= 25
    assert records[1]["metrics"]["pair_min_distance_m"] == metrics["pair_min_distance_m"]
    assert records[1]["metrics"]["pair_min_time_s"] == metrics["pair_min_time_s"]
    assert not [c for c in row if c.startswith("pair_min")]  # per pair: runs.jsonl only, not N (N - 1) / 2 columns
    assert records[1]["metrics"]["final_yaw_rad"] == metrics["final_yaw_rad"]
    # the outcome columns from the metrics' definitions
    safe = (metrics["safety_violation_s"] == 0 and metrics["obstacle_violation_s"] == 0
            and metrics["quad_contacts"] == 0 and metrics["obstacle_contacts"] == 0)
    assert row["safe"] == str(safe) and row["completed"] == str(metrics["final_formation_error_m"] < 0.1)
    assert float(row["max_tilt_rad"]) == max(metrics["max_abs_roll_rad"], metrics["max_abs_pitch_rad"])


def test_campaign_summary_is_computed_from_its_rows(campaign3):
    rows, s = _rows(campaign3), _summary(campaign3)
    safe = sum(r["safe"] == "True" for r in rows)
    completed = sum(r["completed"] == "True" for r in rows)
    assert (s["runs"], s["safe_runs"], s["completed_runs"], s["failed_runs"]) == (3, safe, completed, 0)
    assert s["safe_rate"] == safe / 3 and s["safe_rate_ci95"] == list(wilson_interval(safe, 3))
    assert s["completion_rate"] == completed / 3
    pairs = [float(r["min_pair_distance_m"]) for r in rows]
    assert s["min_pair_distance_m"] == {"min": min(pairs), "p5": pytest.approx(float(np.percentile(pairs, 5))),
                                        "median": float(np.median(pairs))}
    tilts = [float(r["max_tilt_rad"]) for r in rows]
    assert s["max_tilt_rad"] == {"max": max(tilts), "median": float(np.median(tilts))}
    assert s["interrupted"] is False and s["runs_planned"] == 3 and s["seeds"] == [1, 3] and s["jitter_m"] == 0.001
    assert s["command"].startswith("mjdmc campaign thesis/case2 --seeds 1-3") and s["machine"]["cores"] >= 1
    assert s["wall_time_s"] > 0 and s["backend"] == "local"
    assert (campaign3 / "closest_approach.png").stat().st_size > 10_000 and (campaign3 / MARKER).is_file()
    assert not (campaign3 / PARTIAL).exists() and not (campaign3 / "safe_rate.png").exists()


def test_a_failed_run_counts_as_unsafe_and_not_completed(tmp_path, monkeypatch):
    real = mjdmc.run.simulate

    def diverging(scenario, *args, **kwargs):  # the forked workers inherit this
        if scenario.seed == 2:
            raise SimulationError("physics diverged at t = 0.500 s (non-finite qpos)")
        return real(scenario, *args, **kwargs)

    monkeypatch.setattr(mjdmc.run, "simulate", diverging)
    out = tmp_path / "c"
    assert main(["campaign", CASE2, "--seeds", "1-3", "--duration", "1", "--jobs", "2", "--out", str(out),
                 "--quiet"]) == 0
    rows, s = _rows(out), _summary(out)
    failed = rows[1]
    assert failed["seed"] == "2" and failed["status"] == "failed"
    assert (failed["safe"], failed["completed"]) == ("False", "False")
    assert failed["error"] == "failed: physics diverged at t = 0.500 s (non-finite qpos)"
    assert failed["min_pair_distance_m"] == "" and failed["n_agents"] == "4"
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    others = [r for r in rows if r["status"] == "ok"]
    assert all(r["safe"] == "True" for r in others)  # 1 s of Case 2 keeps the team apart
    assert (s["runs"], s["failed_runs"], s["safe_runs"]) == (3, 1, 2)
    assert s["safe_rate"] == pytest.approx(2 / 3) and s["safe_rate_ci95"] == list(wilson_interval(2, 3))
    assert s["min_pair_distance_m"]["min"] == min(float(r["min_pair_distance_m"]) for r in others)


def test_a_worker_that_dies_stops_the_campaign_and_keeps_the_finished_runs(tmp_path, monkeypatch, capsys):
    real = mjdmc.run.simulate

    def killed(scenario, *args, **kwargs):  # e.g. the kernel's out-of-memory killer
        if scenario.seed == 3:
            os._exit(9)
        return real(scenario, *args, **kwargs)

    monkeypatch.setattr(mjdmc.run, "simulate", killed)
    out = tmp_path / "c"
    assert main(["campaign", CASE2, "--seeds", "1-4", "--duration", "1", "--jobs", "1", "--out", str(out),
                 "--quiet"]) == 1
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith("mjdmc: failed: a worker process died"), err
    assert err.endswith(f'; kept 2 finished runs of 4 in {out} (summary.json: "interrupted": true)\n'), err
    assert [r["seed"] for r in _rows(out)] == ["1", "2"]
    s = _summary(out)
    assert s["interrupted"] is True and s["stopped_by"].startswith("error: a worker process died")
    assert (s["runs"], s["runs_planned"]) == (2, 4)


def test_outputs_that_cannot_be_written_leave_the_finished_runs_in_the_stage(tmp_path, monkeypatch, capsys):
    import errno

    import mjdmc.apps.campaign

    def full(path, payload):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(mjdmc.apps.campaign, "write_json", full)
    out = tmp_path / "c"
    assert main(["campaign", CASE2, "--seeds", "1-2", "--duration", "1", "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    (partial,) = tmp_path.glob(f".c.*/{PARTIAL}")
    assert err == (f"mjdmc: failed: outputs: could not write {partial.parent / 'summary.json'} (No space left on "
                   f"device); the 2 finished runs are in {partial}\n")
    assert sorted(json.loads(line)["seed"] for line in partial.read_text().splitlines()) == [1, 2]
    assert not out.exists()


def test_a_sweep_flies_every_value_prints_a_table_per_value_and_draws_the_rates(tmp_path, capsys):
    out = tmp_path / "sweep"
    assert main(["campaign", CASE2, "--seeds", "4,6", "--duration", "1", "--sweep",
                 "avoidance.method=none,case2", "--out", str(out)]) == 0
    rows, s = _rows(out), _summary(out)
    assert [(r["sweep"], r["seed"]) for r in rows] == [("none", "4"), ("none", "6"), ("case2", "4"), ("case2", "6")]
    assert s["sweep"]["key"] == "avoidance.method" and s["sweep"]["values"] == ["none", "case2"]
    assert [(g["value"], g["runs"]) for g in s["sweep"]["groups"]] == [("none", 2), ("case2", 2)]
    assert s["runs"] == 4 and s["seed_list"] == "4,6"
    printed = capsys.readouterr().out.splitlines()
    table = printed[printed.index("avoidance.method:") + 1:]
    assert table[0].split()[:3] == ["value", "runs", "safe"]
    for line, group in zip(table[1:3], s["sweep"]["groups"]):
        assert line.split()[:3] == [group["value"], "2", str(group["safe_runs"])]
    # 1 s is too short to form the ring: every run says so
    assert {r["completed"] for r in rows} == {"False"}
    assert {r["not_completed"].split(" ended")[0] for r in rows} == {"the run's 1 s"}
    assert "4 not completed: the run's 1 s ended before the formation formed" in printed[-1]
    assert "a longer --duration lets them finish" in printed[-1]
    # the method really changed: Case 2's constraints cost solve time, flying without avoidance costs less
    records = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert {r["metrics"]["last_constraint_active_s"] is None for r in records[:2]} == {True}
    assert all(r["metrics"]["last_constraint_active_s"] is not None for r in records[2:])
    assert (out / "safe_rate.png").stat().st_size > 10_000


def test_categorical_sweep_values_are_drawn_as_bars_numeric_ones_as_points(tmp_path, monkeypatch):
    from matplotlib.container import BarContainer, ErrorbarContainer

    import mjdmc.apps.campaign as campaign

    figures = []
    make = campaign.new_figure
    monkeypatch.setattr(campaign, "new_figure", lambda: figures.append(make()) or figures[-1])
    counts = {"safe": [(3, 4), (1, 4)], "completed": [(4, 4), (2, 4)]}
    campaign.rate_figure(tmp_path / "c.png", ["none", "case2"], counts, "avoidance.method", "t")
    campaign.rate_figure(tmp_path / "n.png", ["0.5", "1.0"], counts, "alpha", "t")
    categorical, numeric = (fig.axes[0] for fig in figures)
    bars = [c for c in categorical.containers if isinstance(c, BarContainer)]
    assert len(bars) == 2 and [r.get_height() for r in bars[0]] == [0.75, 0.25]
    assert not [c for c in numeric.containers if isinstance(c, BarContainer)]
    assert len([c for c in numeric.containers if isinstance(c, ErrorbarContainer)]) == 2


def test_a_scenario_sweep_flies_each_file(tmp_path):
    out = tmp_path / "files"
    assert main(["campaign", "--sweep", "scenario=thesis/case2,thesis/case4", "--seeds", "1", "--duration", "1",
                 "--jobs", "2", "--out", str(out), "--quiet"]) == 0
    rows, s = _rows(out), _summary(out)
    assert [(r["sweep"], r["scenario"], r["n_agents"]) for r in rows] == [("thesis/case2", "case2", "4"),
                                                                         ("thesis/case4", "case4", "3")]
    assert s["scenario"] == ["case2", "case4"] and s["jobs"] == 2 and (out / "safe_rate.png").is_file()


# -- bad input: one line, exit 2, before any run ----------------------------------------------------------------

@pytest.mark.parametrize("args, message", [
    (["--seeds", "5-2"], "--seeds: expected numbers and inclusive ranges A-B with 0 <= A <= B, separated by commas "
                         "(e.g. 1-20 or 1,5,9-12), got '5-2'"),
    (["--seeds", "1-x"], "--seeds: expected numbers and inclusive ranges"),
    (["--seeds", "1,5,3-6"], "--seeds: expected each seed once, got 5 twice in '1,5,3-6'"),
    (["--seeds", "1-3", "--jobs", "0"], "--jobs: expected a positive integer, got 0"),
    (["--seeds", "1-3", "--backend", "spark"], "--backend: expected one of local, ray, got 'spark'"),
    (["--seeds", "1-3", "--sweep", "avoidance.method="], "--sweep: expected KEY=V1,V2,... with at least one value"),
    (["--seeds", "1-3", "--sweep", "avoidance.method"], "--sweep: expected KEY=V1,V2,... with at least one value"),
    (["--seeds", "1-3", "--sweep", "avoidance.method=none,,case2"], "--sweep: expected KEY=V1,V2,..."),
    (["--seeds", "1-3", "--sweep", "avoidance.method=none,case9"], "--sweep avoidance.method=case9: avoidance.method"),
    (["--seeds", "1-3", "--sweep", "a=1", "--sweep", "b=2"], "--sweep: expected one KEY=V1,V2,..."),
    (["--seeds", "1-3", "--sweep", "seed=1,2"], "--sweep seed: set by --seeds"),
    (["--seeds", "1-3", "--set", "seed=4"], "--set seed=4: the campaign sets seed (--seeds)"),
    (["--seeds", "1-3", "--set", "start_jitter=0.1"], "--set start_jitter=0.1: the campaign sets start_jitter"),
    (["--seeds", "1-3", "--jitter", "-0.1"], "--jitter: expected a number of metres >= 0, got -0.1"),
    (["--seeds", "1-3", "--duration", "0.07"], "duration: expected a whole number of control periods"),
    (["--seeds", "1-3", "--ray-address", "auto"], "--ray-address: goes with --backend ray, got --backend local"),
    (["--seeds", "1-3", "--set", "avoidance.safety_radius=-1"], "avoidance.safety_radius: expected a positive"),
])
def test_bad_campaign_input_is_one_line_before_any_run(tmp_path, monkeypatch, capsys, args, message):
    def refuse(*a, **k):
        raise AssertionError("simulated although the input is bad")

    monkeypatch.setattr(mjdmc.run, "simulate", refuse)
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    assert main(["campaign", CASE2, *args, "--out", "o"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith("mjdmc: error: ") and message in err, err
    assert snapshot(tmp_path) == before


def test_the_ray_backend_without_ray_names_the_extra(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    monkeypatch.chdir(tmp_path)
    assert main(["campaign", CASE2, "--seeds", "1-2", "--backend", "ray", "--out", "o"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("mjdmc: error: --backend ray: the ray package is not installed") and ".venv/bin/pip install -e '.[ray]' in the checkout" in err
    assert not any(tmp_path.iterdir())


def test_a_campaign_refuses_a_folder_it_did_not_write(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep\n")
    before = snapshot(tmp_path)
    assert main(["campaign", CASE2, "--seeds", "1", "--duration", "1", "--out", str(mine)]) == 2
    assert "is not an mjdmc output folder" in capsys.readouterr().err
    assert snapshot(tmp_path) == before


# -- interruption: the finished runs are kept ----------------------------------------------------------------

@pytest.fixture
def start():
    """Start `mjdmc campaign thesis/case2 ARGS --out o` in its own session; whatever is left of it is killed."""
    started = []

    def launch(folder: Path, *args: str) -> subprocess.Popen:
        env = dict(os.environ, MUJOCO_GL="disable")
        proc = subprocess.Popen([sys.executable, "-m", "mjdmc.apps.cli", "campaign", CASE2, *args, "--out", "o"],
                                cwd=folder, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
        started.append(proc)
        return proc

    yield launch
    for proc in started:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def _partial(folder: Path) -> list[Path]:
    return list(folder.glob(f".o.*/{PARTIAL}"))


def _wait_for(proc: subprocess.Popen, ready, what: str, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if ready():
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError(f"the campaign never {what}")


def _no_process_left(proc: subprocess.Popen) -> bool:
    """No process of the campaign's session (its workers) is alive any more."""
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


@pytest.mark.parametrize("signum, code, planned", [(signal.SIGINT, 130, 20), (signal.SIGTERM, 143, 100_000)],
                         ids=["SIGINT", "SIGTERM-100000-seeds"])
def test_an_interrupted_campaign_keeps_its_finished_runs(tmp_path, start, signum, code, planned):
    """Also a campaign of 100000 seeds: it starts flying at once, and exits once it has written its runs."""
    proc = start(tmp_path, "--seeds", f"1-{planned}", "--duration", "2", "--jobs", "1")
    _wait_for(proc, lambda: any(p.read_text().count("\n") >= 1 for p in _partial(tmp_path)), "finished a run", 30)
    finished = [json.loads(line)["seed"] for line in _partial(tmp_path)[0].read_text().splitlines()]
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == code, err
    kept = _rows(tmp_path / "o")
    n = len(kept)
    assert err == (f"mjdmc: interrupted by {signal.Signals(signum).name}; kept {n} finished run{'s' * (n != 1)} of "
                   f'{planned} in o (summary.json: "interrupted": true)\n')
    assert 1 <= n < 20 and [int(r["seed"]) for r in kept][:len(finished)] == finished
    assert [int(r["seed"]) for r in kept] == list(range(1, n + 1))  # one worker: the seeds in order
    s = _summary(tmp_path / "o")
    assert s["interrupted"] is True and s["stopped_by"] == signal.Signals(signum).name
    assert (s["runs"], s["runs_planned"]) == (n, planned) and s["safe_runs"] == sum(r["safe"] == "True" for r in kept)
    assert (tmp_path / "o" / "closest_approach.png").is_file() and not (tmp_path / "o" / PARTIAL).exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]  # no stage left
    assert _no_process_left(proc), "a worker outlived the campaign"


def test_a_sigterm_between_a_runs_line_and_its_record_keeps_the_run_and_the_campaign_resumes(
        campaign3, tmp_path, monkeypatch, capsys):
    """The signal arrives while the first finished run's line is being synced (a thread of the campaign is
    alive, so a masked main thread would not keep it out): the run is kept, not lost with the stage.  The same
    command with --resume then flies the other two: the rows of the uninterrupted campaign3."""
    real = sigterm_after_first_sync(monkeypatch)
    out = tmp_path / "o"
    args = ["campaign", CASE2, "--seeds", "1-3", "--duration", "2", "--jobs", "1", "--out", str(out), "--quiet"]
    assert main(args) == 143
    assert capsys.readouterr().err.startswith("mjdmc: interrupted by SIGTERM; kept 1 finished run of 3 in ")
    assert [int(r["seed"]) for r in _rows(out)] == [1] and _summary(out)["stopped_by"] == "SIGTERM"
    monkeypatch.setattr(os, "fsync", real)
    other = [*args[:4], "--duration", "1", *args[6:]]
    assert main([*other, "--resume"]) == 2
    assert "--resume " + str(out) + ": holds another campaign" in capsys.readouterr().err
    assert main([*args, "--jobs", "2", "--resume"]) == 0
    assert [_physics(r) for r in _rows(out)] == [_physics(r) for r in _rows(campaign3)]
    s = _summary(out)
    assert s["interrupted"] is False and (s["runs"], s["runs_planned"]) == (3, 3)
    assert (out / PLAN).read_text() == (campaign3 / PLAN).read_text() and not (out / PARTIAL).exists()
    assert main([*args, "--resume"]) == 2
    assert "holds a complete campaign" in capsys.readouterr().err


def test_a_campaign_interrupted_before_any_run_finished_leaves_the_earlier_folder(tmp_path, start):
    earlier = tmp_path / "o"
    earlier.mkdir()
    (earlier / MARKER).write_text("earlier\n")
    (earlier / "summary.json").write_text("{}\n")
    before = snapshot(tmp_path)
    proc = start(tmp_path, "--seeds", "1-4", "--duration", "600", "--jobs", "2")
    _wait_for(proc, lambda: bool(_partial(tmp_path)), "staged its folder")
    time.sleep(1.0)  # the workers are flying their first runs
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and err == "mjdmc: interrupted by SIGINT; partial outputs removed\n", err
    assert snapshot(tmp_path) == before
    assert _no_process_left(proc), "a worker outlived the campaign"


def _children(pid: int) -> list[int]:
    """The processes whose parent is `pid` (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _alive(pids: list[int]) -> list[int]:
    """Those of `pids` still running (not zombies)."""
    alive = []
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            continue
        if state != "Z":
            alive.append(pid)
    return alive


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="finds the workers in /proc")
def test_the_workers_die_with_a_killed_campaign(tmp_path, start):
    """SIGKILL leaves the campaign no time to stop its workers: they must not fly on (or wait for work) alone."""
    proc = start(tmp_path, "--seeds", "1-4", "--duration", "600", "--jobs", "2")
    _wait_for(proc, lambda: bool(_partial(tmp_path)) and len(_children(proc.pid)) >= 2, "started its workers")
    workers = _children(proc.pid)
    proc.kill()
    proc.wait(timeout=10)
    deadline = time.monotonic() + 5
    while _alive(workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _alive(workers) == [], "workers outlived their campaign"


class _Counted(Sequence):
    """Items 0..n-1 that count how many have been read (handed to a worker)."""

    def __init__(self, n: int):
        self.n, self.read = n, 0

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, k: int) -> int:
        if not 0 <= k < self.n:
            raise IndexError(k)
        self.read += 1
        return k


def test_local_work_is_handed_out_in_a_bounded_window():
    """A million seeds must not become a million queued calls: at most one item per worker is out."""
    from mjdmc.apps.campaign_backends import Backend, LocalSession

    items, jobs = _Counted(60), 2
    done = 0
    for _ in LocalSession(Backend(jobs=jobs)).run_all(abs, items):
        done += 1
        assert items.read - done <= jobs, f"{items.read} items handed out, {done} finished"
    assert done == 60


class _FakeRay:
    """Ray's API as `RaySession` uses it, on a running instance of `cpus` CPUs: each task is flown when it
    is submitted and finishes in order; counts the tasks in flight.  With `signal_in_wait`, that call of
    `wait` receives `signum` as Ray's C code does: it runs the Python handler, and an exception the handler
    raises comes out as a SystemError (a Cython function returning a result with an exception set)."""

    def __init__(self, cpus: int, signal_in_wait: int | None = None, signum: int = signal.SIGTERM):
        self.cpus, self.flying, self.most = cpus, [], 0
        self.signal_in_wait, self.signum, self.waits = signal_in_wait, signum, 0

    def is_initialized(self) -> bool:
        return True

    def remote(self, **options):
        return lambda function: _FakeTask(self, function)

    def cluster_resources(self) -> dict:
        return {"CPU": float(self.cpus)}

    def wait(self, refs, num_returns, timeout):
        self.waits += 1
        if self.waits == self.signal_in_wait:
            try:
                signal.getsignal(self.signum)(self.signum, None)
            except BaseException as err:
                raise SystemError("<cyfunction CoreWorker.wait> returned a result with an exception set") from err
        return refs[:num_returns], refs[num_returns:]

    def get(self, ref):
        self.flying.remove(ref)
        return ref.value

    def cancel(self, ref, force):
        self.flying.remove(ref)


class _FakeRef:
    def __init__(self, value):
        self.value = value


class _FakeTask:
    def __init__(self, ray: _FakeRay, function):
        self.ray, self.function = ray, function

    def remote(self, item):
        ref = _FakeRef(self.function(item))
        self.ray.flying.append(ref)
        self.ray.most = max(self.ray.most, len(self.ray.flying))
        return ref


def test_ray_work_is_handed_out_in_a_bounded_window_also_on_a_cluster():
    """Without --jobs a cluster gets RAY_WINDOW tasks per CPU in flight, not every run of the campaign."""
    from mjdmc.apps.campaign_backends import RAY_WINDOW, RaySession

    session = RaySession.__new__(RaySession)  # without starting Ray
    session.ray, session.jobs, session.started = _FakeRay(cpus=3), None, False
    results = dict(session.run_all(abs, [-k for k in range(100)]))
    assert results == {k: k for k in range(100)}
    assert session.ray.most == RAY_WINDOW * 3 and session.ray.flying == []


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM-cli", "SIGINT-python"])
def test_a_signal_inside_rays_wait_keeps_the_finished_runs(tmp_path, monkeypatch, capsys, signum):
    """A signal while the campaign waits in Ray's C code: the handler only notes it, the wait returns, and the
    campaign stops there with its finished runs (a handler that raised lost them all: exit 1, no folder).
    From the command line (SIGTERM) and from Python, where Ctrl-C would raise a KeyboardInterrupt (SIGINT)."""
    import mjdmc.apps.campaign_backends as backends
    from mjdmc.apps.campaign import run_campaign

    fake = _FakeRay(cpus=1, signal_in_wait=3, signum=signum)
    monkeypatch.setattr(backends, "_import_ray", lambda: fake)
    out = tmp_path / "o"
    if signum == signal.SIGTERM:
        assert main(["campaign", CASE2, "--seeds", "1-4", "--duration", "0.1", "--jobs", "1", "--backend", "ray",
                     "--out", str(out), "--quiet"]) == 143
        assert capsys.readouterr().err == (f"mjdmc: interrupted by SIGTERM; kept 3 finished runs of 4 in {out} "
                                           f'(summary.json: "interrupted": true)\n')
    else:
        outcome = run_campaign(CASE2, "1-4", out, duration=0.1, backend=backends.Backend("ray", jobs=1), quiet=True)
        assert outcome.stop_signal == signal.SIGINT and len(outcome.records) == 3
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # Python's handler is back
    assert [r["seed"] for r in _rows(out)] == ["1", "2", "3"]
    assert _summary(out)["stopped_by"] == signal.Signals(signum).name
    assert fake.flying == [] and sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_jobs_above_the_cores_are_refused_unless_forced(tmp_path, monkeypatch, capsys):
    from mjdmc.apps.campaign_backends import Backend, cores

    def refuse(*a, **k):
        raise AssertionError("simulated although the input is bad")

    monkeypatch.setattr(mjdmc.run, "simulate", refuse)
    monkeypatch.chdir(tmp_path)
    many = str(cores() + 1)
    assert main(["campaign", CASE2, "--seeds", "1-3", "--jobs", many, "--out", "o"]) == 2
    err = capsys.readouterr().err
    assert err == (f"mjdmc: error: --jobs: expected at most {cores()}, the cores of this machine (each run is a "
                   f"process of about 200 MB), got {many}; --force-jobs allows more\n")
    assert not any(tmp_path.iterdir())
    Backend("local", cores() + 1, force_jobs=True).check()
    Backend("ray", cores() + 1, address="auto").check()  # a cluster has cores of its own


# -- Ray -----------------------------------------------------------------------------------------------------------

@pytest.mark.ray
def test_a_two_run_campaign_on_a_local_ray_instance(campaign3, tmp_path):
    """Needs the ray package (the `test` extra installs it); starts a local Ray instance of one CPU (~5 s)."""
    ray = pytest.importorskip("ray", reason="the Ray test needs the ray package: pip install -e '.[test]'")
    from mjdmc.apps.campaign import run_campaign
    from mjdmc.apps.campaign_backends import Backend

    def mine(signum, frame):  # the caller's SIGTERM handler, which ray.init would replace
        raise AssertionError("not called")

    previous = signal.signal(signal.SIGTERM, mine)
    try:
        out = tmp_path / "ray"
        outcome = run_campaign(CASE2, "1-2", out, duration=2.0, backend=Backend("ray", jobs=1), quiet=True)
        assert signal.getsignal(signal.SIGTERM) is mine
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert outcome.stopped is None and not ray.is_initialized()  # the instance it started is shut down
    s = _summary(out)
    assert s["backend"] == "ray" and s["jobs"] == 1 and (s["runs"], s["failed_runs"]) == (2, 0)
    # Ray flies the same runs as local processes
    assert [_physics(r) for r in _rows(out)] == [_physics(r) for r in _rows(campaign3)[:2]]
    assert math.isfinite(float(_rows(out)[0]["wall_time_s"]))


@pytest.mark.ray
def test_a_ray_address_where_no_cluster_answers_is_one_line(tmp_path, monkeypatch, capsys):
    """Needs the ray package; starts nothing (ray.init would retry for minutes: the address is checked first)."""
    pytest.importorskip("ray", reason="needs the ray package: pip install -e '.[test]'")
    import socket

    with socket.socket() as s:  # a port where nothing listens
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.chdir(tmp_path)
    started = time.monotonic()
    assert main(["campaign", CASE2, "--seeds", "1-2", "--backend", "ray", "--ray-address", f"127.0.0.1:{port}",
                 "--out", "o"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith(f"mjdmc: error: --ray-address 127.0.0.1:{port}: no Ray "
                                                         f"cluster answers there"), err
    assert time.monotonic() - started < 10 and not any(tmp_path.iterdir())


@pytest.mark.ray
@pytest.mark.slow
def test_an_interrupted_ray_campaign_keeps_its_finished_runs(tmp_path, start):
    """Needs the ray package; starts a local Ray instance of one CPU (15-30 s: `make test-slow`).  The signal
    arrives while the campaign waits in Ray's C code (`ray.wait`), where a handler that raised became a
    SystemError that lost every run (not every time: test_a_signal_inside_rays_wait_keeps_the_finished_runs
    is the default suite's guard)."""
    pytest.importorskip("ray", reason="needs the ray package: pip install -e '.[test]'")
    proc = start(tmp_path, "--seeds", "1-40", "--duration", "0.2", "--jobs", "1", "--backend", "ray")
    _wait_for(proc, lambda: any(p.read_text().count("\n") >= 1 for p in _partial(tmp_path)), "finished a run")
    time.sleep(0.3)  # waiting in ray.wait for the next run
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    n = len(_rows(tmp_path / "o"))
    assert err == (f"mjdmc: interrupted by SIGTERM; kept {n} finished run{'s' * (n != 1)} of 40 in o (summary.json: "
                   f'"interrupted": true)\n')
    s = _summary(tmp_path / "o")
    assert s["interrupted"] is True and s["backend"] == "ray" and s["runs"] == n >= 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]  # no stage left
    assert _no_process_left(proc), "a Ray process outlived the campaign"
