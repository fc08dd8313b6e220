"""Command line: `mjdmc run SCENARIO.toml`, `mjdmc reproduce`, `mjdmc bench`, `mjdmc campaign`, `mjdmc campaign-report`,
`mjdmc arena`, `mjdmc generate`.

Exit codes (docs/cli.md): 0 success, 2 bad input (one line naming the field,
before any simulation), 1 runtime failure, 130 / 143 interrupted by SIGINT /
SIGTERM (partial outputs removed; a campaign keeps its finished runs).  The commands that fly or list
(PLUGGED) import their plug-ins first: the entry points of `mjdmc.plugins`, then every `--plugin`
(`mjdmc.apps.plugins`).
"""

from __future__ import annotations

import argparse
import re
import signal
import sys
from pathlib import Path

from mjdmc.errors import ConfigError, MjdmcError
from mjdmc.interrupt import Stopped, catch_stop_signals, check_stop

DESCRIPTION = """MuJoCo testbed for multiple quadcopters flown by distributed dynamic matrix control (DMC),
reproducing the thesis "Distributed Model Predictive Control for Collision and Obstacle Avoidance of
Multiple Quadcopters".  Fly a scenario (`mjdmc run thesis/case2`), see what can be named (`mjdmc list`),
fly it over many seeds (`mjdmc campaign`), reproduce the thesis (`mjdmc reproduce`)."""

EPILOG = """exit status: 0 success; 2 bad input (one line naming the option or key, before any simulation);
1 a runtime failure; 130 / 143 stopped by SIGINT / SIGTERM (partial outputs removed, a campaign keeps
its finished runs).  `mjdmc COMMAND --help` for a command's options; docs/cli.md for the details."""

class _Parser(argparse.ArgumentParser):
    """argparse whose errors are one line, `mjdmc: error: ...`, exit 2 (no usage block)."""

    def error(self, message: str):
        choice = re.fullmatch(r"argument ([^:]+): invalid choice: (.*) \(choose from (.*)\)", str(message))
        if choice:  # in the words of every other error: the option, what was expected, what came
            option, got, allowed = choice.groups()
            message = f"{option.split('/')[-1]}: expected one of {allowed.replace(chr(39), '')}, got {got}"
        self.exit(2, f"mjdmc: error: {_one_line(message)} (see {self.prog} --help)\n")


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """argparse's help with each option's default appended, `(default: X)`, where it has one worth
    showing (not None, not a flag's False) and its help does not already say it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (default in (None, False, argparse.SUPPRESS) or isinstance(default, list) and not default
                or "default" in text or not action.option_strings):
            return text
        shown = " ".join(map(str, default)) if isinstance(default, (list, tuple)) else default
        return f"{text} (default: {shown})"


def _path(text: str) -> Path:
    """A command-line path; an empty one is an error (Path('') would be the current folder)."""
    if not text:
        raise argparse.ArgumentTypeError("expected a path, got ''")
    return Path(text)


def _one_line(message: str) -> str:
    return str(message).replace("\r", "\\r").replace("\n", "\\n")


#: the commands that fly or list what can be named: they load the plug-ins (`--plugin`, entry points) first
PLUGGED = ("run", "reproduce", "bench", "list", "campaign", "campaign-report", "arena")


def _plugin_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--plugin", dest="plugins", action="append", default=[], metavar="MODULE_OR_FILE",
                        help="import a plug-in first, a .py file or a module name such as my_pkg.rules, which "
                        "registers avoidance rules, controllers or plants (repeatable; docs/extending.md)")


def _parser() -> argparse.ArgumentParser:
    from mjdmc import __version__

    parser = _Parser(prog="mjdmc", description=DESCRIPTION, epilog=EPILOG, formatter_class=_Formatter)
    parser.add_argument("--version", action="version", version=f"mjdmc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, text: str) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=text, description=text[0].upper() + text[1:] + ".", formatter_class=_Formatter)

    run = command("run", "fly a scenario headless and write its outputs (metrics, time series, figures, "
                  "recording, video)")
    run.add_argument("scenario", type=_path, help="scenario file (TOML) or shipped name, e.g. thesis/case2 "
                     "(mjdmc list)")
    run.add_argument("--out", type=_path, help="output folder (default out/<scenario name>); an existing "
                     "folder is replaced only if mjdmc wrote it")
    run.add_argument("--duration", type=float, metavar="SECONDS", help="override the simulated seconds")
    run.add_argument("--seed", type=int, help="override the seed")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                     help="override a scenario key (repeatable); list items by 1-based number")
    run.add_argument("--rerun", type=_path, metavar="PATH.rrd", help="stream the run to a Rerun recording")
    run.add_argument("--spawn", action="store_true", help="stream the run to a Rerun viewer started for it "
                     "(needs a display)")
    run.add_argument("--connect", metavar="URL",
                     help="stream the run to a running Rerun viewer (e.g. rerun+http://127.0.0.1:9876/proxy)")
    run.add_argument("--viewer", action="store_true", help="watch the run live in MuJoCo's viewer, in real time "
                     "(needs a display; MuJoCo plant only)")
    run.add_argument("--viewer-speed", type=float, metavar="FACTOR",
                     help="with --viewer: simulated seconds per wall second (default 1: real time; 0: as fast "
                     "as it computes)")
    run.add_argument("--plots", action="store_true", help="write the thesis' figure set (PNG) in the output folder")
    run.add_argument("--video", type=_path, metavar="PATH.mp4",
                     help="render the run headless into an MP4 video (MuJoCo's renderer on EGL, else OSMesa)")
    run.add_argument("--video-fps", type=float, metavar="FPS",
                     help="frames per second of --video (default one per control period: 20 at delta = 0.05 s)")
    run.add_argument("--video-size", metavar="WxH", help="frame size of --video in pixels (default 640x480)")
    run.add_argument("--quiet", action="store_true", help="no progress or summary")
    _plugin_option(run)
    rep = command("reproduce", "fly every thesis scenario and write REPORT.md beside the thesis")
    rep.add_argument("--out", type=_path, default=Path("out") / "reproduction", help="output folder")
    rep.add_argument("--jobs", type=int, default=2, help="parallel processes")
    rep.add_argument("--only", nargs="+", metavar="NAME", help="only these scenarios of scenarios/thesis/ "
                     "(mjdmc list)")
    rep.add_argument("--duration", type=float, metavar="SECONDS",
                     help="override every scenario's simulated seconds (short checks)")
    rep.add_argument("--perturbed", type=int, default=2,
                     help="extra runs per scenario with jittered starts, to measure robustness")
    rep.add_argument("--jitter", type=float, default=0.001, metavar="SIGMA",
                     help="their start offsets' standard deviation [m]")
    rep.add_argument("--plants", nargs="+", metavar="PLANT", help="fly on these plants: some of mujoco and the "
                     "thesis' models, linear and nonlinear (default all)")
    rep.add_argument("--doc", type=_path, metavar="PATH.md",
                     help="also write the report there, with figures copied beside it")
    rep.add_argument("--quiet", action="store_true", help="no progress")
    _plugin_option(rep)
    bench = command("bench", "measure solver, controller and closed-loop speed (BENCHMARKS.md)")
    bench.add_argument("--quick", action="store_true", help="2 s runs, one repeat, 240 Hz only (under a minute)")
    bench.add_argument("--agents", type=int, nargs="+", metavar="N", help="team sizes (default 4 16 64)")
    bench.add_argument("--duration", type=float, metavar="SECONDS", help="simulated seconds per run (default 10)")
    bench.add_argument("--scene", dest="scenes", nargs="+", choices=["crowded", "spread", "swap"],
                       help="benchmark scenes (default all: the thesis' Case 2 rings crowded and spread, the "
                       "separating rule's swap; see mjdmc.apps.bench_scene)")
    bench.add_argument("--repeats", type=int, help="runs per measurement, the median is reported (default 3)")
    bench.add_argument("--solver", help="route of every problem of every closed loop, \"compiled\" or an installed "
                       "qpsolvers backend (default: the scenes' own, compiled)")
    bench.add_argument("--json", type=_path, default=Path("out") / "bench.json", help="results file")
    bench.add_argument("--markdown", type=_path, metavar="BENCHMARKS.md",
                       help="write the table between the bench markers of this file")
    _plugin_option(bench)
    listed = command("list", "the shipped scenarios, the avoidance rules, controllers and plants one can name, "
                     "with descriptions")
    _plugin_option(listed)
    camp = command("campaign", "fly a scenario once per seed (jittered starts) and write its success rates")
    camp.add_argument("scenario", type=_path, nargs="?", help="scenario file (TOML) or shipped name, e.g. "
                      "thesis/case2 (none with --sweep scenario=A,B)")
    _campaign_options(camp)
    camp.add_argument("--seeds", required=True, metavar="LIST",
                      help="the seeds, one run each: numbers and inclusive ranges, e.g. 1-20 or 1,5,9-12")
    camp.add_argument("--jitter", type=float, default=0.001, metavar="SIGMA",
                      help="standard deviation of the seeded x-y start offsets [m]")
    camp.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                      help="override a scenario key (repeatable), as for mjdmc run")
    camp.add_argument("--sweep", action="append", metavar="KEY=V1,V2,...",
                      help="fly the campaign for each value of a scenario key (scenario=A,B: for each scenario)")
    grid = command("campaign-report", "fly a grid of campaigns (GRID.toml) and write a Markdown report")
    grid.add_argument("grid", type=_path, metavar="GRID.toml", help="the grid: scenarios x methods x plants x seeds")
    _campaign_options(grid)
    grid.add_argument("--seeds", metavar="LIST", help="override the grid's seeds (short checks), e.g. 1-3 or 1,5")
    grid.add_argument("--doc", type=_path, metavar="PATH.md", help="also write the report there, figures beside it")
    arena = command("arena", "fly avoidance methods side by side on a suite of scenarios and write their "
                    "leaderboard (mjdmc.apps.arena)")
    arena.add_argument("suite", metavar="SUITE", help="a shipped suite (standard: scenarios/arena/), a folder of "
                       "scenario files, or a glob")
    arena.add_argument("--methods", required=True, metavar="M1,M2,...",
                       help="registered avoidance rules or controllers (mjdmc list), each flown where it applies")
    arena.add_argument("--seeds", required=True, metavar="LIST", help="the seeds, one run each per method and "
                       "scenario: numbers and inclusive ranges, e.g. 1-20 or 1,5,9-12")
    arena.add_argument("--jitter", type=float, default=0.001, metavar="SIGMA",
                       help="standard deviation of the seeded x-y start offsets [m]")
    _campaign_options(arena)
    gen = command("generate", "write a generated swarm scenario (swaps, random boxes, formation changes, an "
                  "obstacle forest, spheres crossing a formation; mjdmc.apps.generate)")
    gen.add_argument("kind", choices=["circle", "sphere", "box", "formation", "forest", "dense", "crossing"],
                     help="what to generate (see mjdmc.apps.generate)")
    gen.add_argument("--agents", type=int, required=True, metavar="N", help="team size")
    gen.add_argument("--seed", type=int, default=0, help="seed of the random kinds (box, dense, forest)")
    gen.add_argument("--radius", type=float, help="circle or sphere radius [m] (default from the team size)")
    gen.add_argument("--altitude", type=float, help="goal altitude (sphere: its centre's) [m] (default from the "
                     "kind)")
    gen.add_argument("--side", type=float, help="box side, forest length [m] (default from the team size)")
    gen.add_argument("--spacing", type=float, default=2.5, help="least distance between starts, between goals [m]")
    gen.add_argument("--obstacles", type=int, help="spheres of the forest (default 12) or the crossing (N / 4)")
    gen.add_argument("--duration", type=float, metavar="SECONDS", help="simulated seconds (default from the "
                     "longest path, cut to what fits in memory)")
    gen.add_argument("--method", default="separating", choices=["separating", "none"],
                     help="avoidance (none: the same scenario without avoidance)")
    gen.add_argument("--name", help="scenario name (default KIND<N>)")
    gen.add_argument("--solver", help="control.solver of the scenario: the per-axis problems' QP backend, an "
                     "installed qpsolvers backend or \"compiled\" (default: the DMC's, compiled)")
    gen.add_argument("--out", type=_path, required=True, metavar="FILE.toml", help="the scenario file to write")
    return parser


def _campaign_options(parser: argparse.ArgumentParser) -> None:
    """The options `mjdmc campaign` and `mjdmc campaign-report` share."""
    parser.add_argument("--out", type=_path, required=True, help="output folder; an existing folder is replaced "
                        "only if mjdmc wrote it")
    parser.add_argument("--duration", type=float, metavar="SECONDS",
                        help="override the simulated seconds of every run")
    parser.add_argument("--jobs", type=int, help="runs at once (default: one per core; on a Ray cluster: all); at "
                        "most one per core of this machine unless --force-jobs")
    parser.add_argument("--force-jobs", action="store_true", help="allow --jobs above the cores of this machine "
                        "(each run's process takes about 200 MB)")
    from mjdmc.apps.campaign_backends import BACKENDS

    parser.add_argument("--backend", default="local", choices=BACKENDS,
                        help="local processes or Ray tasks (Ray: .venv/bin/pip install -e '.[ray]' in the checkout)")
    parser.add_argument("--ray-address", metavar="ADDR", help="a running Ray cluster (auto, HOST:6379, "
                        "ray://HOST:10001); default: start a local Ray instance")
    parser.add_argument("--resume", action="store_true", help="continue the interrupted campaign in --out: fly "
                        "only the runs it has not finished (the same command: scenarios, seeds and settings)")
    parser.add_argument("--quiet", action="store_true", help="no progress or summary")
    _plugin_option(parser)


def main(argv: list[str] | None = None) -> int:
    """Run the command line `argv` (None: the process' own, `sys.argv[1:]`); returns the exit code.

    `mjdmc run`, `campaign` and `campaign-report` stop at their next safe point on SIGINT or
    SIGTERM (`mjdmc.interrupt`).  Called with `argv`, the signal handlers of before are put back
    on returning; for the process' own command line, a stop leaves the two signals ignored until
    the process has exited."""
    try:
        args = _parser().parse_args(argv)
    except SystemExit as done:  # --help, or a one-line usage error
        return done.code if isinstance(done.code, int) else 2
    if args.command in ("run", "campaign", "campaign-report", "arena"):
        with catch_stop_signals(restore=argv is not None):
            return _command(args, argv)  # its exception, and what that holds, freed inside the block
    return _command(args, argv)


def _command(args, argv) -> int:
    try:
        if args.command in PLUGGED:  # before anything is read or created
            from mjdmc.apps.plugins import activate

            args.plugins = activate(args.plugins)
        if args.command == "run":
            return _run(args)
        if args.command == "reproduce":
            return _reproduce(args)
        if args.command == "bench":
            return _bench(args, argv)
        if args.command == "list":
            return _list()
        if args.command in ("campaign", "campaign-report", "arena"):
            return _campaign(args, argv)
        if args.command == "generate":
            return _generate(args)
    except ConfigError as err:
        print(f"mjdmc: error: {_one_line(err)}", file=sys.stderr)
        return 2
    except MjdmcError as err:
        print(f"mjdmc: failed: {_one_line(err)}", file=sys.stderr)
        return 1
    except (Stopped, KeyboardInterrupt) as stop:
        signum = stop.signum if isinstance(stop, Stopped) else signal.SIGINT
        print(f"mjdmc: interrupted by {signal.Signals(signum).name}; partial outputs removed", file=sys.stderr)
        return 128 + signum
    return 0


def _run(args) -> int:
    from mjdmc.apps.output import StagedFile, StagedFolder, check_distinct, check_output_file, check_output_folder
    from mjdmc.apps.progress import Progress
    from mjdmc.apps.run_files import write_output_files
    from mjdmc.resources import resolve_scenario
    from mjdmc.run import load_scenario, simulate

    _check_windows(args)  # needs no scenario: before one is read
    overrides = list(args.overrides)
    if args.duration is not None:
        overrides.append(f"duration={args.duration!r}")
    if args.seed is not None:
        overrides.append(f"seed={args.seed}")
    scenario = load_scenario(args.scenario, overrides)
    source = resolve_scenario(args.scenario)  # the file read (a shipped scenario's, for a name)
    out = args.out if args.out is not None else Path("out") / scenario.name
    # every output target is checked before anything is created, and created before the simulation
    check_output_folder(out, protected=[source])
    if args.rerun is not None:
        check_output_file(args.rerun, ".rrd", "--rerun")
    video_size = _check_video(args, scenario.control.sample_time)
    files = {key: path for key, path in (("--rerun", args.rerun), ("--video", args.video)) if path is not None}
    if files:
        check_distinct(out, files)
    recorded = args.rerun is not None or args.spawn or args.connect is not None
    if recorded:  # Rerun is imported only for a run that records
        from mjdmc.apps.recording import RerunObserver, RerunTarget, check_connect_url

        if args.connect is not None:
            check_connect_url(args.connect)
    staged = []  # in the order created: removed in the reverse order, with the parents made for them
    video = None
    try:
        folder = StagedFolder(out, protected=[source])
        staged.append(folder)
        recording = StagedFile(args.rerun, "--rerun") if args.rerun is not None else None
        if recording is not None:
            staged.append(recording)
        video_file = StagedFile(args.video, "--video", suffix=".mp4") if args.video is not None else None
        if video_file is not None:
            staged.append(video_file)
        observers = []
        if recorded:
            observers.append(RerunObserver(RerunTarget(path=recording.tmp if recording else None, spawn=args.spawn,
                                                       connect=args.connect)))
        if args.viewer:
            from mjdmc.apps.viewer import ViewerObserver

            observers.append(ViewerObserver(args.viewer_speed if args.viewer_speed is not None else 1.0))
        if video_file is not None:
            from mjdmc.apps.video import VideoObserver

            video = VideoObserver(video_file.tmp, video_size, args.video_fps)
            observers.append(video)
        period = scenario.control.sample_time
        with Progress(round(scenario.duration / period), scenario.name, "s", quiet=args.quiet, scale=period,
                      rate_label="x real time") as progress:
            result = simulate(scenario, on_step=progress.update, observers=observers)
        write_output_files(folder.tmp, result, plots=args.plots)
        check_stop()  # the last point where a signal stops the run: after it, the outputs are put in place
        for stage in reversed(staged):  # the recording and the video, then the folder
            stage.commit()
    except BaseException:
        if video is not None:
            video.discard()
        for stage in reversed(staged):
            stage.discard()
        raise
    if not args.quiet:
        print(summary_table(result.metrics))
        print(f"wrote {out}/metrics.json, {out}/timeseries.npz, {out}/scenario.json"
              + (", figures *.png" if args.plots else "")
              + (f", {args.video}" if args.video else "")
              + (f" and {args.rerun} (open with: {_rerun_viewer()} {args.rerun})" if args.rerun else ""))
    return 0


def _list() -> int:
    """`mjdmc list`: what a scenario can name, a table per group in natural order (mjdmc.apps.listing)."""
    from mjdmc.apps.listing import listing

    print(listing())
    return 0


def _check_windows(args) -> None:
    """--viewer, --viewer-speed and --spawn checked before anything is created: each window needs a display."""
    from mjdmc.apps.display import check_display
    from mjdmc.apps.viewer import check_speed

    if args.viewer_speed is not None and not args.viewer:
        raise ConfigError("--viewer-speed: needs --viewer")
    if args.viewer:
        check_speed(args.viewer_speed)
        check_display("--viewer")
    if args.spawn:  # before Rerun is imported
        check_display("--spawn")


def _check_video(args, control_period: float) -> tuple[int, int] | None:
    """The --video options checked before anything is created (size, fps, file, encoder, GL backend):
    the frame size, or None without --video."""
    if args.video is None:
        for option, value in (("--video-size", args.video_size), ("--video-fps", args.video_fps)):
            if value is not None:
                raise ConfigError(f"{option}: needs --video PATH.mp4")
        return None
    from mjdmc.apps.output import check_output_file
    from mjdmc.apps.video import DEFAULT_SIZE, check_encoder, check_fps, gl_backend, parse_size

    check_output_file(args.video, ".mp4", "--video")
    size = parse_size(args.video_size) if args.video_size is not None else DEFAULT_SIZE
    check_fps(args.video_fps, control_period)
    check_encoder()
    gl_backend()
    return size


def _rerun_viewer() -> str:
    """How to call the Rerun viewer installed with rerun-sdk: `rerun` if on PATH, else its full path."""
    import shutil

    if shutil.which("rerun"):
        return "rerun"
    beside = Path(sys.executable).parent / "rerun"
    return str(beside) if beside.exists() else "rerun"


def _reproduce(args) -> int:
    from mjdmc.apps.reproduce import failed_runs, reproduce

    results = reproduce(args.out, jobs=args.jobs, only=args.only, duration=args.duration, doc=args.doc,
                        perturbed=args.perturbed, jitter=args.jitter, quiet=args.quiet, plugins=args.plugins,
                        plants=tuple(args.plants) if args.plants is not None else None)
    failed = failed_runs(results)
    print(f"wrote {args.out}/REPORT.md ({len(results)} scenarios" + (f", {len(failed)} failed" if failed else "")
          + ")" + (f" and {args.doc}" if args.doc else ""))
    if failed:
        print(f"mjdmc: failed: {', '.join(failed)} (see {args.out}/REPORT.md)", file=sys.stderr)
        return 1
    return 0


def _bench(args, argv) -> int:
    from mjdmc.apps.bench import QUICK, BenchConfig, markdown, run_bench, update_markdown, with_overrides
    from mjdmc.apps.output import write_json

    config = with_overrides(QUICK if args.quick else BenchConfig(), args.agents, args.duration, args.repeats,
                            args.scenes, args.solver)
    results = run_bench(config)
    results["command"] = "mjdmc " + " ".join(argv if argv is not None else sys.argv[1:])
    args.json.parent.mkdir(parents=True, exist_ok=True)
    write_json(args.json, results)
    section = markdown(results, results["command"])
    if args.markdown is not None:
        update_markdown(args.markdown, section)
    print(section)
    return 0


def _campaign(args, argv) -> int:
    """`mjdmc campaign`, `campaign-report` and `arena`: 0 when every run was flown (failed runs are results), else
    the finished runs are kept and the exit is 130 / 143 (a signal) or 1 (a worker died)."""
    import shlex

    from mjdmc.apps.campaign_backends import Backend

    backend = Backend(args.backend, args.jobs, args.ray_address, force_jobs=args.force_jobs)
    command = shlex.join(["mjdmc", *(argv if argv is not None else sys.argv[1:])])
    if args.command == "campaign":
        from mjdmc.apps.campaign import one_line_summary, run_campaign, sweep_table

        if args.sweep is not None and len(args.sweep) > 1:
            raise ConfigError("--sweep: expected one KEY=V1,V2,... (a grid of several keys: mjdmc campaign-report)")
        outcome = run_campaign(args.scenario, args.seeds, args.out, args.jitter, args.duration, args.overrides,
                               args.sweep[0] if args.sweep else None, backend, command, args.quiet,
                               resume=args.resume, plugins=args.plugins)
        wrote = "runs.csv, runs.jsonl, summary.json, closest_approach.png" + (", safe_rate.png" if args.sweep else "")
    elif args.command == "arena":
        from mjdmc.apps.arena import run_arena

        outcome = run_arena(args.suite, args.methods, args.seeds, args.out, args.jitter, args.duration, backend,
                            command, args.quiet, resume=args.resume, plugins=args.plugins)
        wrote = "leaderboard.json, leaderboard.md, safe_rate.png, time_to_goal.png, runs.csv, runs.jsonl, summary.json"
    else:
        from mjdmc.apps.campaign_report import run_report

        outcome = run_report(args.grid, args.out, args.doc, args.seeds, args.duration, backend, command, args.quiet,
                             resume=args.resume, plugins=args.plugins)
        wrote = "REPORT.md, runs.csv, runs.jsonl, summary.json, figures" + \
            (f" and {args.doc}" if args.doc and outcome.stopped is None else "")
    done = len(outcome.records)
    kept = f"kept {done} finished run{'' if done == 1 else 's'} of {outcome.planned} in {args.out}"
    if outcome.stop_signal is not None:
        print(f"mjdmc: interrupted by {signal.Signals(outcome.stop_signal).name}; {kept} (summary.json: "
              f'"interrupted": true)', file=sys.stderr)
        return 128 + outcome.stop_signal
    if outcome.stopped is not None:
        print(f"mjdmc: failed: {_one_line(outcome.stopped)}; {kept} (summary.json: \"interrupted\": true)",
              file=sys.stderr)
        return 1
    if not args.quiet:
        print(f"wrote {args.out}: {wrote}")
        if args.command == "campaign":
            if "sweep" in outcome.summary:
                print(sweep_table(outcome.summary))
            print(one_line_summary(outcome.summary))
    return 0


def _generate(args) -> int:
    from mjdmc.apps.generate import Options, duration_cut, write_scenario

    options = Options(kind=args.kind, agents=args.agents, seed=args.seed, radius=args.radius, altitude=args.altitude,
                      side=args.side, spacing=args.spacing, obstacles=args.obstacles, duration=args.duration,
                      method=args.method, name=args.name, solver=args.solver)
    tree = write_scenario(options, args.out)
    print(f"wrote {args.out}: {tree['name']}, {args.agents} agents, {len(tree['obstacles'])} obstacles, "
          f"{tree['duration']:g} s" + (f" ({duration_cut(tree)}; --duration to choose)" if duration_cut(tree) else ""))
    return 0


def summary_table(metrics: dict) -> str:
    """The scalar metrics as an aligned two-column table."""
    from mjdmc.sim.distances import pair_label

    rows = [(k, pair_label(*v) if k == "min_pair" and v else v) for k, v in metrics.items() if not isinstance(v, dict)]
    if metrics.get("method_defaults"):
        rows.append(("method_defaults", ", ".join(f"{k} = {v}" for k, v in metrics["method_defaults"].items())))
    rows += [(f"solve_time_ms.{a}", f"mean {s['mean']:.3f}  p50 {s['p50']:.3f}  p99 {s['p99']:.3f}")
             for a, s in (metrics.get("solve_time_ms") or {}).items()]
    rows += [(f"off its slot: Q{a['agent']}", f"{a['verdict']}, {a['slot_error_m']:.2f} m off "
              f"({a['slot_error_before_m']:.2f} m {a['window_s']:.0f} s before), {a['mean_speed_mps']:.2f} m/s"
              + (f", nearest Q{a['nearest_agent']} at {a['nearest_agent_m']:.2f} m" if a["nearest_agent"] else ""))
             for a in (metrics.get("completion") or {}).get("agents", [])]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {_fmt(v)}" for k, v in rows)


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return "null" if v is None else str(v)


if __name__ == "__main__":
    sys.exit(main())
