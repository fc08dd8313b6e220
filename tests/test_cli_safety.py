"""Issue 13: every bad input is one line and exit 2 before any simulation; outputs never destroy the user's
files and never stay half-written (also on SIGTERM / SIGINT)."""

import hashlib
import os
import shutil
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import mjdmc.apps.run_files
import mjdmc.run
from mjdmc.apps.cli import main
from mjdmc.errors import ConfigError, MjdmcError
from mjdmc.apps.output import MARKER, check_output_folder, signal_pending, signals_deferred
from mjdmc.run import load_scenario, simulate

ROOT = Path(__file__).resolve().parents[1]
THESIS = ROOT / "scenarios" / "thesis"


def snapshot(folder: Path) -> dict[str, str]:
    """Every file and folder below `folder` (hidden ones too) with a hash of its content."""
    return {str(p.relative_to(folder)): hashlib.sha1(p.read_bytes()).hexdigest() if p.is_file() else "dir"
            for p in sorted(folder.rglob("*"))}


@pytest.fixture
def user(tmp_path, monkeypatch):
    """A user's folder as cwd: the thesis scenarios, notes and a README."""
    shutil.copytree(THESIS, tmp_path / "scenarios" / "thesis")
    (tmp_path / "scratch").mkdir()
    (tmp_path / "scratch" / "notes").write_text("keep\n")
    (tmp_path / "README.md").write_text("readme\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture
def no_simulation(monkeypatch):
    """The checks happen before any simulation: simulating fails the test."""
    def refuse(*args, **kwargs):
        raise AssertionError("simulated although the input is bad")
    monkeypatch.setattr(mjdmc.run, "simulate", refuse)


def fails_cleanly(args: list[str], folder: Path, capsys, key: str, code: int = 2) -> str:
    """`mjdmc run ...` exits `code` with one stderr line naming `key`, leaving `folder` as it was."""
    before = snapshot(folder)
    assert main(["run", *args]) == code
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.endswith("\n"), err
    assert err.startswith("mjdmc: error: ") and key in err, err
    assert snapshot(folder) == before
    return err


CASE2 = "scenarios/thesis/case2.toml"


# 1, 2, 5: output folders that are not ours, the current folder, the scenario's, an existing file
@pytest.mark.parametrize("out, key", [
    ("scratch", "--out scratch: exists and is not an mjdmc output folder"),
    (".", "--out .: is the current folder"),
    ("", "argument --out: expected a path"),
    ("scenarios/thesis", "--out scenarios/thesis: contains scenarios/thesis/case2.toml"),
    ("scenarios", "--out scenarios: contains"),
    ("README.md", "--out README.md: is an existing file"),
])
def test_out_that_is_not_an_mjdmc_folder_is_refused_before_simulating(user, capsys, no_simulation, out, key):
    fails_cleanly([CASE2, "--duration", "0.1", "--out", out, "--quiet"], user, capsys, key)


def test_out_that_contains_the_current_folder_is_refused(user, capsys, no_simulation, monkeypatch):
    monkeypatch.chdir(user / "scratch")
    fails_cleanly([f"../{CASE2}", "--out", "..", "--quiet"], user, capsys,
                  "--out ..: is the current folder or contains")
    fails_cleanly([f"../{CASE2}", "--out", str(user.parent), "--quiet"], user, capsys, "is the current folder")


def test_out_symlink_is_refused(user, capsys, no_simulation):
    (user / "link").symlink_to(user / "scratch")
    fails_cleanly([CASE2, "--out", "link", "--quiet"], user, capsys, "--out link: is a symbolic link")


# 3: the scenario name is the default folder out/<name>
@pytest.mark.parametrize("name", ['""', '"."', '".."', '"../x"', '"/abs"', '"a/b"', '"a\\nb"'])
def test_scenario_name_must_be_a_plain_file_name(user, capsys, no_simulation, name):
    (user / "out").mkdir()
    (user / "out" / "mine").write_text("mine\n")
    (user / "x").mkdir()
    fails_cleanly([CASE2, "--set", f"name={name}", "--quiet"], user, capsys, "name: expected a plain file name")


def run_ok(args: list[str]) -> None:
    assert main(["run", *args, "--quiet"]) == 0


# 4: a previous output folder is replaced, never a moment with neither
def test_previous_output_is_replaced_with_one_of_them_always_there(user, monkeypatch):
    run_ok([CASE2, "--duration", "0.1", "--out", "o"])
    old = (user / "o" / "metrics.json").read_text()
    assert (user / "o" / MARKER).is_file()
    renames = []
    real = Path.rename

    def spy(self, target):
        result = real(self, target)
        renames.append(Path(target).name)
        assert old in [p.read_text() for p in user.rglob("metrics.json")]  # the old one is there, or aside
        return result

    monkeypatch.setattr(Path, "rename", spy)
    run_ok([CASE2, "--duration", "0.15", "--out", "o"])
    monkeypatch.undo()
    assert renames == ["o", "o"]  # the old aside (into .o.old.XXXXXXXX/), then the new in
    assert (user / "o" / "metrics.json").read_text() != old
    assert sorted(p.name for p in user.iterdir() if p.name.startswith(".")) == []


def test_failed_replacement_puts_the_old_folder_back(user, monkeypatch, capsys):
    run_ok([CASE2, "--duration", "0.1", "--out", "o"])
    before = snapshot(user)
    real = Path.rename

    def stage_cannot_move(self, target):
        if self.name.startswith(".o.") and not self.name.startswith(".o.old.") and Path(target).name == "o":
            raise OSError(28, "No space left on device")
        return real(self, target)

    monkeypatch.setattr(Path, "rename", stage_cannot_move)
    assert main(["run", CASE2, "--duration", "0.15", "--out", "o", "--quiet"]) == 1
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "--out o: could not be put in place (No space left on device)" in err
    assert snapshot(user) == before


def test_empty_folder_and_earlier_output_are_accepted(user):
    (user / "empty").mkdir()
    run_ok([CASE2, "--duration", "0.1", "--out", "empty"])
    assert (user / "empty" / "metrics.json").is_file()
    run_ok([CASE2, "--duration", "0.1", "--out", "empty"])  # now an earlier output: replaced


# 5, 11: every output target is checked before the simulation
@pytest.mark.parametrize("args, key", [
    (["--out", "o", "--rerun", "o"], "--rerun: expected a file name ending in .rrd, got 'o'"),
    (["--out", "o", "--rerun", "o/x.rrd"], "--rerun o/x.rrd: overlaps the output folder"),
    (["--out", "x.rrd/o", "--rerun", "x.rrd"], "--rerun x.rrd: overlaps the output folder"),
    (["--out", "o", "--rerun", "README.md"], "--rerun: expected a file name ending in .rrd"),
    (["--out", "o", "--rerun", "scratch/notes.rrd/x.rrd"], "--rerun scratch/notes.rrd/x.rrd: cannot"),
    (["--out", "o", "--rerun", "README.md/x.rrd"], "--rerun README.md/x.rrd: cannot write in README.md"),
    (["--out", "README.md/o"], "--out README.md/o: cannot write in README.md"),
    (["--out", "o", "--rerun", "scratch"], "--rerun: expected a file name ending in .rrd"),
    (["--out", "o", "--rerun", ""], "argument --rerun: expected a path"),
])
def test_output_targets_are_checked_before_simulating(user, capsys, no_simulation, args, key):
    (user / "scratch" / "notes.rrd").write_text("not a recording\n")
    fails_cleanly([CASE2, "--duration", "0.1", *args, "--quiet"], user, capsys, key)


def test_existing_file_that_is_not_a_recording_is_not_overwritten(user, capsys, no_simulation):
    (user / "mine.rrd").write_text("my notes\n")
    fails_cleanly([CASE2, "--out", "o", "--rerun", "mine.rrd", "--quiet"], user, capsys,
                  "--rerun mine.rrd: exists and is not a Rerun recording")


@pytest.mark.skipif(not Path("/proc/self").exists(), reason="needs /proc")
@pytest.mark.parametrize("args, key", [(["--out", "/proc/mjdmc-x"], "--out /proc/mjdmc-x: cannot"),
                                       (["--out", "o", "--rerun", "/proc/mjdmc-x.rrd"], "--rerun /proc/mjdmc-x.rrd")])
def test_unwritable_targets_are_refused_before_simulating(user, capsys, no_simulation, args, key):
    fails_cleanly([CASE2, *args, "--quiet"], user, capsys, key)


def test_a_run_writes_folder_and_recording_and_replaces_its_own(user):
    run_ok([CASE2, "--duration", "0.1", "--out", "out/a/b", "--rerun", "rec/r.rrd"])
    assert (user / "out" / "a" / "b" / "metrics.json").is_file() and (user / "rec" / "r.rrd").stat().st_size
    run_ok([CASE2, "--duration", "0.1", "--out", "out/a/b", "--rerun", "rec/r.rrd"])
    assert not [p for p in user.rglob(".*") if p.name != MARKER]  # no stage or partial file left


@pytest.mark.parametrize("out, rerun", [("new/deep/o", "new2/r.rrd"), ("new/o", "new/r.rrd"),
                                        ("new/o", "new/deeper/r.rrd")], ids=["apart", "shared", "nested"])
def test_a_failure_removes_the_stages_and_the_folders_made_for_them(user, capsys, out, rerun):
    before = snapshot(user)
    # the scene rejects starts closer than the quads' size: after staging, before flying
    assert main(["run", CASE2, "--set", "agents.2.start=[2.0, 1.0, 0.0, 0.0]", "--out", out,
                 "--rerun", rerun, "--quiet"]) == 2
    assert "agents.1.start and agents.2.start" in capsys.readouterr().err
    assert snapshot(user) == before


# 6: SIGTERM and SIGINT, on a real process
def _start(folder: Path, *extra: str) -> subprocess.Popen:
    env = dict(os.environ, MUJOCO_GL="disable")
    # --quiet: on a loaded machine a progress line (every 5 s) could come before the signal
    return subprocess.Popen([sys.executable, "-m", "mjdmc.apps.cli", "run", str(folder / CASE2), "--duration", "600",
                             "--out", "o", "--rerun", "o.rrd", "--quiet", *extra], cwd=folder, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_until_simulating(proc: subprocess.Popen, folder: Path) -> None:
    """The recording has its first bytes once the recorder is set up, right before the loop."""
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        partial = list(folder.glob(".o.rrd.*.partial"))
        if partial and partial[0].stat().st_size > 0:
            time.sleep(0.5)
            assert proc.poll() is None and list(folder.glob(".o.*")), "not simulating"
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError("the run never started simulating")


@pytest.mark.parametrize("signum, code, again", [(signal.SIGTERM, 143, False), (signal.SIGINT, 130, True)],
                         ids=["SIGTERM", "SIGINT-twice"])
def test_signal_stops_cleanly_and_removes_partial_outputs(tmp_path, signum, code, again):
    """`again`: a second Ctrl-C 50 ms after the first, while the run cleans up (and its Rerun recording is
    finalised) changes nothing."""
    shutil.copytree(THESIS, tmp_path / "scenarios" / "thesis")
    before = snapshot(tmp_path)
    proc = _start(tmp_path)
    _wait_until_simulating(proc, tmp_path)
    proc.send_signal(signum)
    if again:
        time.sleep(0.05)
        proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert err == f"mjdmc: interrupted by {signal.Signals(signum).name}; partial outputs removed\n"
    assert snapshot(tmp_path) == before  # no .o.XXXXXXXX/, no .o.rrd.XXXXXXXX.partial, no o, no o.rrd


def test_sigterm_while_outputs_are_written_removes_them(user, monkeypatch, capsys):
    before = snapshot(user)
    real = np.savez_compressed

    def killed_while_writing(*args, **kwargs):
        real(*args, **kwargs)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(1)  # the handler runs before this returns

    monkeypatch.setattr(np, "savez_compressed", killed_while_writing)
    assert main(["run", CASE2, "--duration", "0.1", "--out", "o", "--rerun", "o.rrd", "--plots", "--quiet"]) == 143
    assert capsys.readouterr().err == "mjdmc: interrupted by SIGTERM; partial outputs removed\n"
    assert snapshot(user) == before
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL  # the handlers are restored


class _KillsWhenCollected:
    """An object whose finalizer receives a SIGTERM (as a Rerun stream's or a matplotlib object's might)."""

    def __del__(self):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.1)  # the handler runs here, inside the finalizer


def test_a_signal_that_arrives_inside_a_finalizer_still_stops_the_run(user, monkeypatch, capsys):
    """A handler that raises there has its exception swallowed ("Exception ignored in ...") and the run went on
    to put its outputs in place and exit 0 (SIGTERM during --plots of a 64-agent run)."""
    before = snapshot(user)
    real = np.savez_compressed

    def collected_while_writing(*args, **kwargs):
        _KillsWhenCollected()  # made and collected at once
        real(*args, **kwargs)

    monkeypatch.setattr(np, "savez_compressed", collected_while_writing)
    assert main(["run", CASE2, "--duration", "0.1", "--out", "o", "--rerun", "o.rrd", "--quiet"]) == 143
    assert capsys.readouterr().err == "mjdmc: interrupted by SIGTERM; partial outputs removed\n"
    assert snapshot(user) == before


def test_a_signal_while_a_figure_is_saved_stops_before_the_next_figure(user, monkeypatch, capsys):
    from matplotlib.figure import Figure

    before = snapshot(user)
    real, saved = Figure.savefig, []

    def signalled_while_saving(self, *args, **kwargs):
        saved.append(args[0])
        if len(saved) == 1:
            os.kill(os.getpid(), signal.SIGTERM)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", signalled_while_saving)
    assert main(["run", CASE2, "--duration", "0.1", "--out", "o", "--plots", "--quiet"]) == 143
    assert capsys.readouterr().err == "mjdmc: interrupted by SIGTERM; partial outputs removed\n"
    assert len(saved) == 1 and snapshot(user) == before


def test_after_a_stop_the_process_ignores_further_signals(user, monkeypatch):
    """The process' own command line (argv None): once stopped, a second Ctrl-C must not raise a
    KeyboardInterrupt inside the finalizers that run while it exits (a Rerun stream's __del__)."""
    real = np.savez_compressed

    def interrupted_while_writing(*args, **kwargs):
        real(*args, **kwargs)
        os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(np, "savez_compressed", interrupted_while_writing)
    monkeypatch.setattr(sys, "argv", ["mjdmc", "run", CASE2, "--duration", "0.1", "--out", "o", "--quiet"])
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        assert main() == 130
        assert [signal.getsignal(s) for s in previous] == [signal.SIG_IGN, signal.SIG_IGN]
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    assert not (user / "o").exists()


class _Held(Exception):
    pass


def _raise_held(signum, frame):
    raise _Held(signal.Signals(signum).name)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_deferred_signal_waits_for_the_block_while_another_thread_lives(signum):
    """A process pool's manager thread (or tqdm's monitor) is alive during a campaign: the kernel may hand it a
    signal the main thread masks, and Python then runs the handler in the main thread at once.  The CI run
    that lost a campaign's one finished run to a SIGTERM between its line and its record was this."""
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)
    other.start()
    previous = signal.signal(signum, _raise_held)
    done = []
    try:
        with pytest.raises(_Held, match=signal.Signals(signum).name):
            with signals_deferred():
                with signals_deferred():  # nested: the outer block still holds it
                    os.kill(os.getpid(), signum)
                    time.sleep(0.2)  # the handler would run here
                    assert signal_pending()
                done.append("inner")
                assert signal_pending()
                done.append("outer")
        assert done == ["inner", "outer"] and not signal_pending()
        assert signal.getsignal(signum) is _raise_held  # the handler of before is back
    finally:
        signal.signal(signum, previous)
        stop.set()


def test_an_ignored_signal_stays_ignored_in_a_deferred_block():
    previous = signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        with signals_deferred():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.1)
            assert not signal_pending()
        assert signal.getsignal(signal.SIGTERM) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGTERM, previous)


# 7-10, 12, 13: one line naming the key, exit 2, before simulating
@pytest.mark.parametrize("args, key", [
    (["--duration", "0.01"], "duration: expected at least one control period"),
    (["--duration", "1e308"], "duration: expected at most 25000 s for 4 agents"),
    (["--duration", "0.07"], "duration: expected a whole number of control periods"),
    (["--duration", "0.03"], "duration: expected at least one control period"),
    (["--duration", "nan"], "duration: expected a number"),
    (["--duration", "abc"], "argument --duration: invalid float value"),
    (["--set", "start_jitter=0.01", "--set", "seed=-1"], "seed: expected an integer >= 0, got -1"),
    (["--seed", "-1"], "seed: expected an integer >= 0"),
    (["--set", "physics.timestep=1e-300"], "physics.timestep: expected a divisor of control.sample_time"),
    (["--set", "physics.timestep=0.003"], "physics.timestep: expected a divisor of control.sample_time"),
    (["--set", "control.sample_time=1e308"], "control.sample_time: expected a number of seconds in (0, 1]"),
    (["--connect", "rerun+http://[::1"], "--connect: expected a Rerun URL"),
    (["--connect", "rerun+http://127.0.0.1:99999/proxy"], "--connect: expected a Rerun URL"),
    (["--connect", "rerun+http://127.0.0.1:0/proxy"], "--connect: expected a port in 1..65535"),
    (["--set", "control.prediction_horizon=20000", "--set", "control.control_horizon=20000"],
     "control.prediction_horizon: expected an integer in [1, 2000]"),
    (["--set", "control.control_horizon=51"], "control.control_horizon: expected an integer in [1, 50]"),
    (["--set", "control.consensus=foo"], "error: control.consensus: expected one of"),
    (["--set", "control.coupled_solver=foo"], "error: control.coupled_solver: expected one of the installed qpsolvers"),
    (["--set", "agents=[]"], "error: agents: expected 1 to 512 agents"),
    (["--set", "control.move_suppression.z=0.5"], "error: control.move_suppression.z: expected a number >= 1"),
    (["--set", "control.move_suppression=0.5"], "error: control.move_suppression: expected a number >= 1"),
    (["--set", "topology={}"], "error: topology.adjacency: missing (required)"),
    (["--set", "x=1\ny=2"], "--set 'x=1\\ny=2': expected key.path=value on one line"),
    (["--set", "control.solver"], "mjdmc: error: --set control.solver: expected key.path=value\n"),
    (["--set", "control..solver=daqp"], "mjdmc: error: --set control..solver=daqp: expected key.path=value\n"),
])
def test_bad_inputs_are_one_line_naming_the_key(user, capsys, no_simulation, args, key):
    fails_cleanly([CASE2, "--out", "o", *args, "--quiet"], user, capsys, key)


def test_more_agents_than_the_limit_name_agents(user, capsys, no_simulation):
    starts = ", ".join(f"{{start = [{3.0 * i}, 0.0, 0.0, 0.0]}}" for i in range(513))
    fails_cleanly([CASE2, "--set", f"agents=[{starts}]", "--quiet"], user, capsys,
                  "error: agents: expected 1 to 512 agents")


def test_controller_size_limit_names_the_horizon():
    agents = "agents=[" + ", ".join(f"{{start = [{3.0 * i}, 0.0, 0.0, 0.0]}}" for i in range(41)) + "]"
    with pytest.raises(ConfigError, match=r"^control.prediction_horizon: expected agents x n_p x n_u <= 4000000 "
                                          r".*got 41 x 2000 x 50 = 4100000"):
        load_scenario(THESIS / "case2.toml", ["control.prediction_horizon=2000", "control.control_horizon=50", agents])
    assert load_scenario(THESIS / "case2.toml", ["control.prediction_horizon=2000", "control.control_horizon=50"])


# 8: files that are not UTF-8 TOML
def test_non_utf8_scenario_and_folder_name_scenario(user, capsys, no_simulation):
    (user / "bad.toml").write_bytes(b'name = "caf\xe9"\n')
    fails_cleanly(["bad.toml", "--quiet"], user, capsys, "scenario: bad.toml is not UTF-8 text (byte 0xe9")
    fails_cleanly(["scenarios/thesis", "--quiet"], user, capsys,
                  "scenario: expected a TOML file, got a folder: scenarios/thesis")
    fails_cleanly(["", "--quiet"], user, capsys, "argument scenario: expected a path")


# 14: argparse errors are one line
@pytest.mark.parametrize("argv, key", [
    (["run"], "the following arguments are required: scenario (see mjdmc run --help)"),
    (["run", CASE2, "--bogus"], "unrecognized arguments: --bogus"),
    (["frob"], "COMMAND: expected one of run, reproduce, bench, list, campaign, campaign-report, arena, generate, got 'frob'"),
    ([], "the following arguments are required: COMMAND"),
    (["bench", "--agents", "x"], "argument --agents: invalid int value: 'x'"),
])
def test_usage_errors_are_one_line(user, capsys, argv, key):
    before = snapshot(user)
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and len(captured.err.splitlines()) == 1, captured.err
    assert captured.err.startswith("mjdmc: error: ") and key in captured.err
    assert snapshot(user) == before


def test_help_still_prints_usage_and_exits_0(capsys):
    assert main(["run", "--help"]) == 0
    assert "--out" in capsys.readouterr().out


# 15: the Python API
def test_api_rejects_a_path_instead_of_a_scenario():
    with pytest.raises(ConfigError, match=r"^simulate: expected a Scenario, got str 'x.toml'.*load_scenario"):
        simulate("x.toml")
    with pytest.raises(MjdmcError, match="expected a Scenario, got PosixPath"):
        simulate(THESIS / "case2.toml")


@pytest.mark.parametrize("path, overrides, message", [
    (None, (), r"^scenario: expected the path of a TOML file, got None$"),
    (3, (), r"^scenario: expected the path of a TOML file, got 3$"),
    ("", (), r"^scenario: expected the path of a TOML file, got ''$"),
    (THESIS / "case2.toml", "a=b", r"^overrides: expected a list of 'key.path=value' strings, got 'a=b'$"),
    (THESIS / "case2.toml", 5, r"^overrides: expected a list"),
    (THESIS / "case2.toml", [5], r"^overrides: expected strings 'key.path=value', got 5$"),
])
def test_api_load_scenario_rejects_bad_arguments(path, overrides, message):
    with pytest.raises(ConfigError, match=message):
        load_scenario(path, overrides)


def test_api_write_outputs_refuses_a_folder_that_is_not_ours(user):
    result = simulate(load_scenario(CASE2, ["duration=0.1"]))
    before = snapshot(user)
    with pytest.raises(ConfigError, match="output folder .*scratch: exists and is not an mjdmc output folder"):
        mjdmc.apps.run_files.write_outputs(user / "scratch", result)
    assert snapshot(user) == before


def test_api_flies_only_whole_numbers_of_control_periods():
    from dataclasses import replace

    scenario = load_scenario(THESIS / "case2.toml")
    for duration in (0.01, 0.07):
        with pytest.raises(ConfigError, match=r"^duration: expected a whole number \(>= 1\) of control periods"):
            simulate(replace(scenario, duration=duration))


def test_the_committed_reproduction_figures_are_an_mjdmc_output_folder():
    """`make reproduce --doc docs/reproduction.md` replaces docs/reproduction/ (marked as ours)."""
    assert (ROOT / "docs" / "reproduction" / MARKER).is_file()
    check_output_folder(ROOT / "docs" / "reproduction")


def test_a_signal_ignored_at_start_stays_ignored(user, monkeypatch):
    """A background job of a shell script ignores SIGINT; mjdmc does not turn it back on."""
    real = np.savez_compressed

    def interrupted_while_writing(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)
        real(*args, **kwargs)

    monkeypatch.setattr(np, "savez_compressed", interrupted_while_writing)
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        run_ok([CASE2, "--duration", "0.1", "--out", "o"])
        assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)
    assert (user / "o" / "timeseries.npz").is_file()


# the output folder: between processes, modes, writability
def test_two_commits_to_one_folder_take_turns(tmp_path, monkeypatch):
    """Two processes put their folders in place at once: the second waits for the first's renames.  (Without
    the lock, the first's rename met the second's folder: a raw ENOTEMPTY, and `.o.old.XXXXXXXX/` left.)"""
    from mjdmc.apps.output import StagedFolder

    out = tmp_path / "o"
    StagedFolder(out).commit()  # an earlier output, which both move aside
    first, second = StagedFolder(out), StagedFolder(out)
    (first.tmp / "who").write_text("first")
    (second.tmp / "who").write_text("second")
    real, errors, others = Path.rename, [], []
    second_done = threading.Event()

    def commit_second():
        try:
            second.commit()
        except BaseException as err:  # noqa: BLE001 - reported by the test
            errors.append(err)
        finally:
            second_done.set()

    def the_other_commits_now(self, target):
        result = real(self, target)
        if not others and threading.current_thread() is threading.main_thread() and \
                Path(target).parent.name.startswith(".o.old."):  # the first has moved the earlier folder aside
            others.append(threading.Thread(target=commit_second))
            others[0].start()
            second_done.wait(timeout=0.5)  # the second commits here, unless it waits for the first's lock
        return result

    monkeypatch.setattr(Path, "rename", the_other_commits_now)
    first.commit()
    others[0].join(timeout=30)
    assert errors == [] and (out / "who").read_text() == "second"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]  # no aside, stage or lock left


def test_a_commit_that_waits_too_long_for_the_lock_names_its_key_and_leaves_the_earlier_folder(tmp_path, monkeypatch):
    """Another holder of the folder's lock for longer than LOCK_WAIT: the commit is one line naming the
    stage's own key (here a report's), the earlier folder stays as it was and the stage can be discarded."""
    import mjdmc.apps.output as output

    out = tmp_path / "o"
    output.StagedFolder(out, key="--report").commit()
    (out / "earlier").write_text("kept")
    stage = output.StagedFolder(out, key="--report")
    monkeypatch.setattr(output, "LOCK_WAIT", 0.2)
    lock = tmp_path / ".o.lock"
    with output.FolderLock(out):  # another commit's lock (flock: per open file, so this process waits too)
        with pytest.raises(MjdmcError) as err:
            stage.commit()
    assert str(err.value) == (f"--report {out}: another process has been putting its output in place for over "
                              f"0.2 s (it holds {lock}); try again once it is done")
    assert (out / "earlier").read_text() == "kept" and not lock.exists()
    stage.discard()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


@pytest.mark.parametrize("mask", [0o077, 0o002], ids=["077", "002"])
def test_outputs_follow_the_umask(user, mask):
    """New folders and files get the umask's modes: an empty private folder given as --out is replaced by a
    folder of the umask's mode, as any new folder would be (docs/cli.md)."""
    from mjdmc.apps.output import StagedFile

    (user / "empty").mkdir(mode=0o700)
    previous = os.umask(mask)
    try:
        run_ok([CASE2, "--duration", "0.1", "--out", "empty", "--rerun", "r.rrd"])
        video = StagedFile(user / "v.mp4", "--video", suffix=".mp4")
        video_mode = stat.S_IMODE(video.tmp.stat().st_mode)
        video.discard()
    finally:
        os.umask(previous)
    assert stat.S_IMODE((user / "empty").stat().st_mode) == 0o777 & ~mask
    for file in (user / "empty" / "metrics.json", user / "empty" / MARKER, user / "r.rrd"):
        assert stat.S_IMODE(file.stat().st_mode) == 0o666 & ~mask, file
    assert video_mode == 0o666 & ~mask


def _marked(folder: Path) -> Path:
    folder.mkdir()
    (folder / MARKER).write_text("an earlier output\n")
    return folder


def test_an_output_folder_that_cannot_be_moved_is_refused_before_simulating(user, capsys, no_simulation,
                                                                           monkeypatch):
    """The decision, with os.access answering as for a user without write permission on the folder (root
    may write anywhere: the test below needs another user)."""
    folder = _marked(user / "o")
    real = os.access

    def read_only(path, mode, **kwargs):
        if Path(path).resolve() == folder and mode & os.W_OK:
            return False
        return real(path, mode, **kwargs)

    monkeypatch.setattr(os, "access", read_only)
    fails_cleanly([CASE2, "--out", "o", "--quiet"], user, capsys, "--out o: is read-only, so it cannot be replaced")
    assert main(["campaign", "thesis/case2", "--seeds", "1-2", "--out", "o"]) == 2
    assert "--out o: is read-only, so it cannot be replaced" in capsys.readouterr().err


@pytest.mark.skipif(os.geteuid() == 0, reason="root may rename and empty a read-only folder; the decision is "
                    "tested as root by test_an_output_folder_that_cannot_be_moved_is_refused_before_simulating")
def test_a_read_only_output_folder_is_refused_before_simulating(user, capsys, no_simulation):
    folder = _marked(user / "o")
    folder.chmod(0o555)
    try:
        fails_cleanly([CASE2, "--out", "o", "--quiet"], user, capsys, "--out o: is read-only")
    finally:
        folder.chmod(0o755)


def test_an_output_folder_in_a_symbolic_link_loop_is_one_line_naming_the_loop(tmp_path):
    """Python resolves a link loop with a RuntimeError, which has no strerror: the message gives the error's own
    text."""
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    with pytest.raises(ConfigError) as err:
        check_output_folder(tmp_path / "a" / "o")
    assert str(err.value) == f"--out {tmp_path / 'a' / 'o'}: cannot be checked (Symlink loop from '{tmp_path / 'a' / 'o'}')"


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="the umask is read from /proc on Linux")
def test_the_umask_is_read_without_setting_it(monkeypatch):
    from mjdmc.apps import output

    mask = os.umask(0o027)
    os.umask(mask)

    def refuse(_):
        raise AssertionError("os.umask was called")

    monkeypatch.setattr(output.os, "umask", refuse)
    assert output.umask() == mask


def test_an_empty_output_folder_is_one_line_naming_its_key(user, no_simulation, capsys):
    """The command line refuses an empty path first; a caller of the output API (a campaign's or a report's
    folder given as "") gets the folder check's own line."""
    assert fails_cleanly([CASE2, "--out", "", "--quiet"], user, capsys, "--out") == \
        "mjdmc: error: argument --out: expected a path, got '' (see mjdmc run --help)\n"
    with pytest.raises(ConfigError) as err:
        check_output_folder("", key="--report")
    assert str(err.value) == "--report: expected a folder, got ''"


def test_the_umask_without_proc_is_read_by_setting_it_back_at_once(monkeypatch):
    """Where /proc cannot be read, `umask()` sets a umask, reads the one it replaced and puts it back."""
    import builtins

    from mjdmc.apps import output

    real_open = builtins.open

    def no_proc(file, *args, **kwargs):
        if str(file).startswith("/proc/"):
            raise OSError("no /proc here")
        return real_open(file, *args, **kwargs)

    previous = os.umask(0o027)
    try:
        monkeypatch.setattr(builtins, "open", no_proc)
        assert output.umask() == 0o027
        assert os.umask(0o027) == 0o027  # and it is still the process' umask
    finally:
        os.umask(previous)


def test_the_folder_lock_is_a_new_file_of_the_umasks_mode(tmp_path):
    from mjdmc.apps.output import FolderLock

    previous = os.umask(0o022)
    try:
        with FolderLock(tmp_path / "o") as lock:
            assert stat.S_IMODE(lock.file.stat().st_mode) == 0o644  # a file's 0666 less the umask, no x bits
    finally:
        os.umask(previous)
    assert not (tmp_path / ".o.lock").exists()


def test_a_staged_file_whose_folder_cannot_be_created_names_the_file_it_was_for(tmp_path):
    from mjdmc.apps.output import StagedFile

    (tmp_path / "a_file").write_text("")
    target = tmp_path / "a_file" / "sub" / "v.mp4"
    with pytest.raises(ConfigError) as err:
        StagedFile(target, "--video", suffix=".mp4")
    assert str(err.value) == (f"--video {target}: cannot create {tmp_path / 'a_file' / 'sub'} "
                              f"(Not a directory)")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_a_commit_whose_rename_fails_puts_the_earlier_folder_back_and_says_only_why(tmp_path, monkeypatch):
    """The stage cannot be renamed into place: the earlier folder, moved aside first, is put back, and the
    one-line message names the key and the reason only (nothing was left aside)."""
    from mjdmc.apps.output import StagedFolder

    out = tmp_path / "o"
    StagedFolder(out).commit()
    (out / "earlier").write_text("kept")
    stage = StagedFolder(out, key="--report")
    real = Path.rename

    def refuse_the_stage(self, target):
        if self == stage.tmp:
            raise OSError(28, "No space left on device")
        return real(self, target)

    monkeypatch.setattr(Path, "rename", refuse_the_stage)
    with pytest.raises(MjdmcError) as err:
        stage.commit()
    assert str(err.value) == f"--report {out}: could not be put in place (No space left on device)"
    assert (out / "earlier").read_text() == "kept"
    monkeypatch.setattr(Path, "rename", real)
    stage.discard()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]
