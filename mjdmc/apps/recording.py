"""Rerun recordings: every Rerun call of mjdmc lives in this module.

Entity paths (timeline `sim_time`, one row per control step):

- static: `world/ground` (MuJoCo only: the thesis' models have none);
  `world/obstacles` (the static spheres); `world/formation` (the slots: offsets
  o_i - o_bar around the start centroid, at each agent's z_d; the formation
  is leaderless, so this is where it would form if the team's centre stayed
  at the start centroid, as it does for a balanced graph); per quad `world/quad_i/body` (arms), `world/quad_i/rotors` (rotor
  discs), `world/quad_i/safety` (the r_s sphere), all in the body frame;
- per step: `world/moving/Ok` (a sphere that moves: its position c + v t,
  the sphere itself static in its frame), `world/quad_i` (pose from the plant), `world/trails/quad_i`
  (position; a visible time range on `world/trails` draws the trail),
  `world/predictions/quad_i` (the DMC's predicted x, y, z over the horizon);
- time series: pair distances with `plots/distance/safety` (2 r_s) and
  clearances (centre to obstacle surface) with `plots/clearance/safety`
  (r_s), below; `plots/input/<axis>/Qi` (axis command sent to the mixer)
  with `plots/input/<axis>/max` and `/min` (the Table 6.1 limits);
  `plots/angles/Qi/{roll,pitch,yaw}` [rad]; `plots/solve_time/Qi/<axis>`
  [ms]; `events/constraints/Qi` (a text entry each time an output
  constraint switches on or off, naming the axis).

Distances, so that a recording grows linearly in N: up to ALL_PAIRS_MAX
pairs (N <= 6), every pair under its label (`plots/distance/Q1-2`, ...,
`mjdmc.sim.distances.pair_label`).  Beyond, at each step the CLOSEST_SHOWN
pairs closest at that step, ranked: `plots/distance/closest_1` (the
closest-pair envelope: the least distance over all pairs) to
`closest_6`, and a text entry on `events/closest_pairs` naming them in
rank order whenever that list changes ("closest pairs: Q3-17, Q1-5, ...").
Clearances likewise: up to ALL_PAIRS_MAX agent-obstacle combinations every
one (`plots/clearance/Q1-O2`, ...); beyond, per obstacle the least
clearance over the agents (`plots/clearance/O1`, ...), the ranked
`plots/clearance/closest_1` .. `closest_6` and `events/closest_clearances`.
The figures (`mjdmc.apps.plots`) pick the pairs closest over the whole run
instead: a recording is streamed, so it can only rank the present.

Time series are buffered and sent with `send_columns` every `flush_every`
control steps (5 s of simulated time by default): the recording is streamed
while the run is simulated, at a fraction of the cost of one `log` call per
value.  Logging only reads the simulation; it never changes it (test).
"""

from __future__ import annotations

import os
import shutil
import socket
import sys
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from mjdmc.apps.display import check_display
from mjdmc.control.protocol import StepTelemetry
from mjdmc.errors import ConfigError, MjdmcError
from mjdmc.plant.linear_model import AXES
from mjdmc.plant.state import AgentStates, euler_to_quat_xyzw
from mjdmc.run import formation_slots
from mjdmc.sim.distances import (ALL_PAIRS_MAX, CLOSEST_SHOWN, obstacle_label, pair_distances, pair_label,
                                 surface_clearances)

PREDICTION_STRIDE = 10  # log every 10th predicted point (0.5 s apart)
DEFAULT_FLUSH_EVERY = 100  # control steps per batch (5 s of simulated time at delta = 0.05 s)
SPAWN_URL = "rerun+http://127.0.0.1:9876/proxy"


def blueprint() -> rrb.Blueprint:
    """3-D view beside the distance, control and angle panels (solve time and events in tabs)."""
    return rrb.Blueprint(rrb.Horizontal(
        rrb.Spatial3DView(origin="world", name="3-D"),
        rrb.Vertical(
            rrb.Tabs(rrb.TimeSeriesView(origin="plots/distance", name="pair distances [m]"),
                     rrb.TimeSeriesView(origin="plots/clearance", name="obstacle clearances [m]")),
            rrb.Tabs(*[rrb.TimeSeriesView(origin=f"plots/input/{a}", name=f"command {a}") for a in AXES]),
            rrb.Tabs(rrb.TimeSeriesView(origin="plots/angles", name="roll, pitch, yaw [rad]"),
                     rrb.TimeSeriesView(origin="plots/solve_time", name="solve time [ms]"),
                     rrb.TextLogView(origin="events", name="constraint events"))),
        column_shares=[3, 2]), collapse_panels=False)


FLUSH_TIMEOUT = 30.0  # [s] to deliver what is buffered to a viewer at the end


def _grpc_url(url: str) -> str:
    """Check `url` names a Rerun gRPC endpoint that accepts connections (else a one-line error)."""
    parsed = urlparse(check_connect_url(url))
    port = parsed.port or 9876
    try:
        socket.create_connection((parsed.hostname, port), timeout=2.0).close()
    except OSError as err:
        raise ConfigError(f"--connect: no Rerun viewer accepts connections at {parsed.hostname}:{port} "
                          f"({err.strerror or err})") from None
    return url


def _spawn_viewer(rec: rr.RecordingStream) -> None:
    """Start a Rerun viewer; the one installed with rerun-sdk beside this Python is found
    even when its folder is not on PATH."""
    check_display("--spawn")
    bin_dir = Path(sys.executable).parent
    if shutil.which("rerun") is None and (bin_dir / "rerun").exists():
        os.environ["PATH"] = f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}"
    try:
        rec.spawn(connect=False)
    except RuntimeError as err:
        raise MjdmcError(f"--spawn: could not start the Rerun viewer ({str(err).splitlines()[0]})") from None
    try:
        _grpc_url(SPAWN_URL)
    except ConfigError:
        raise MjdmcError(f"--spawn: the Rerun viewer started but does not listen at {SPAWN_URL}") from None


@dataclass(frozen=True)
class RerunTarget:
    """Where a run is streamed: an .rrd `path`, a viewer to `spawn`, a viewer URL to `connect` to."""

    path: Path | None = None
    spawn: bool = False
    connect: str | None = None

    def __post_init__(self) -> None:
        if self.connect is not None:
            check_connect_url(self.connect)


def check_connect_url(url: str) -> str:
    """`url` is a well-formed Rerun gRPC URL with a valid port (whether a viewer listens is checked
    when the recording starts); else a one-line ConfigError."""
    expected = "a Rerun URL like rerun+http://127.0.0.1:9876/proxy"
    try:
        parsed = urlparse(url)
        port = parsed.port
    except (TypeError, ValueError, AttributeError) as err:  # a bad IPv6 host, port out of range or not a number
        raise ConfigError(f"--connect: expected {expected}, got {url!r} ({err})") from None
    if parsed.scheme not in ("rerun", "rerun+http", "rerun+https") or not parsed.hostname:
        raise ConfigError(f"--connect: expected {expected}, got {url!r}")
    if port == 0:
        raise ConfigError(f"--connect: expected a port in 1..65535, got {url!r}")
    return url


class RerunRecorder:
    """Streams a run to Rerun as it is simulated: to an .rrd file (`path`), a viewer
    it spawns (`spawn`), and/or a running viewer at `connect` (a gRPC URL)."""

    def __init__(self, scene, formation_slots: np.ndarray, safety_radius: float, limits: np.ndarray,
                 path: Path | None = None, spawn: bool = False, connect: str | None = None,
                 flush_every: int = DEFAULT_FLUSH_EVERY, ground: bool = True):
        """`formation_slots` (N, 3): where the formation's slots are drawn [m]; `ground`: draw the ground
        (the thesis' models have none)."""
        if path is None and not spawn and connect is None:
            raise ConfigError("rerun: expected a file path, spawn or a connect URL")
        if flush_every < 1:
            raise ConfigError(f"rerun.flush_every: expected a positive integer, got {flush_every}")
        sinks = []
        if path is not None:
            sinks.append(rr.FileSink(str(path)))
        if connect is not None:
            sinks.append(rr.GrpcSink(_grpc_url(connect)))
        self.rec = rr.RecordingStream("mjdmc")
        if spawn:
            _spawn_viewer(self.rec)
            sinks.append(rr.GrpcSink(SPAWN_URL))
        self.rec.set_sinks(*sinks)
        self.rec.send_blueprint(blueprint())
        self.n = scene.n_agents
        self.limits = np.asarray(limits, dtype=float)
        self.flush_every = flush_every
        self.safety_distance = 2 * safety_radius
        self.safety_radius = safety_radius
        self._i, self._j = np.triu_indices(self.n, k=1)
        self._radii = scene.obstacle_radii
        self._centers_at = scene.obstacle_centers_at
        self._moving = scene.moving_obstacles
        self._pairs = _Ranked([pair_label(i + 1, j + 1) for i, j in zip(self._i, self._j)], "pairs")
        self._clearances = _Ranked([obstacle_label(i + 1, o + 1) for i in range(self.n)
                                    for o in range(len(self._radii))], "clearances")
        self._active = np.zeros((self.n, 3), dtype=bool)
        self._buffer: dict[str, list] = {k: [] for k in ("time", "position", "quat", "inputs", "euler", "solve",
                                                       "predicted", "obstacle_closest", "spheres")}
        self._log_static(scene, np.asarray(formation_slots, dtype=float), safety_radius, ground)

    def _log_static(self, scene, slots: np.ndarray, safety_radius: float, ground: bool) -> None:
        log = self.rec.log
        if ground:
            log("world/ground", rr.Boxes3D(centers=[[0, 0, -scene.quad.rest_height - 0.01]],
                                           half_sizes=[[60, 60, 0.01]], colors=[[90, 100, 110]],
                                           fill_mode="solid"), static=True)
        static = np.setdiff1d(np.arange(len(scene.obstacle_radii)), self._moving)
        if len(static):
            r = scene.obstacle_radii[static, None].repeat(3, axis=1)
            log("world/obstacles", rr.Ellipsoids3D(centers=scene.obstacle_centers[static], half_sizes=r,
                                                   colors=[[60, 180, 80]], fill_mode="solid",
                                                   labels=[f"O{k + 1}" for k in static]), static=True)
        for k in self._moving:
            r = float(scene.obstacle_radii[k])
            log(f"world/moving/O{k + 1}", rr.Ellipsoids3D(centers=[[0, 0, 0]], half_sizes=[[r, r, r]],
                                                          colors=[[60, 180, 80]], fill_mode="solid",
                                                          labels=[f"O{k + 1}"]), static=True)
        log("world/formation", rr.Points3D(slots, radii=0.15,
                                           colors=[[255, 255, 255]], labels=[f"slot {i + 1}" for i in range(self.n)]),
            static=True)
        rotors = scene.quad.rotor_positions
        arms = [[rotors[0], rotors[2]], [rotors[1], rotors[3]]]
        for i in range(self.n):
            base = f"world/quad_{i + 1}"
            log(f"{base}/body", rr.LineStrips3D(arms, colors=[[40, 90, 200]], radii=0.015), static=True)
            log(f"{base}/rotors", rr.Ellipsoids3D(centers=rotors, half_sizes=[[0.12, 0.12, 0.005]] * 4,
                                                  colors=[[220, 60, 60]]), static=True)
            log(f"{base}/safety", rr.Ellipsoids3D(centers=[[0, 0, 0]], half_sizes=[[safety_radius] * 3],
                                                  colors=[[255, 140, 0, 40]]), static=True)
        for k, axis in enumerate(AXES):
            for side in ("max", "min"):
                log(f"plots/input/{axis}/{side}", rr.SeriesLines(colors=[[200, 0, 0]], names=[f"limit {side}"]),
                    static=True)
        log("plots/distance/safety", rr.SeriesLines(colors=[[200, 0, 0]], names=["2 r_s"]), static=True)
        log("plots/clearance/safety", rr.SeriesLines(colors=[[0, 160, 0]], names=["r_s"]), static=True)

    def log_step(self, time: float, states: AgentStates, inputs: np.ndarray,
                 telemetry: StepTelemetry = StepTelemetry()) -> None:
        """Buffer one control step's sample and the controller's telemetry of it (constraint events go
        out at once; what the telemetry lacks is logged as NaN or not at all)."""
        rec = self.rec
        rec.set_time("sim_time", duration=time)
        pos = states.position
        active = self._active if telemetry.constraint_active is None else np.array(telemetry.constraint_active)
        for i, k in zip(*np.nonzero(active != self._active)):
            state = "on" if active[i, k] else "off"
            rec.log(f"events/constraints/Q{i + 1}", rr.TextLog(f"Q{i + 1} {AXES[k]} output constraint {state}",
                                                               level="INFO" if active[i, k] else "DEBUG"))
        self._active = active
        b = self._buffer
        b["time"].append(time)
        b["position"].append(pos.copy())
        b["quat"].append(euler_to_quat_xyzw(states.euler))
        b["inputs"].append(np.array(inputs, dtype=float))
        b["euler"].append(states.euler.copy())
        b["solve"].append(np.full((self.n, 4), np.nan) if telemetry.solve_time is None
                          else telemetry.solve_time * 1e3)
        self._pairs.add(time, pair_distances(pos, self._i, self._j))
        if telemetry.predictions is not None:  # (N, 3, n_p) -> (N, points, 3)
            b["predicted"].append(telemetry.predictions[:, :, ::PREDICTION_STRIDE].transpose(0, 2, 1))
        centers = self._centers_at(time)
        clearance = surface_clearances(pos, centers, self._radii)  # (N, M)
        self._clearances.add(time, clearance.reshape(-1))
        b["obstacle_closest"].append(clearance.min(axis=0, initial=np.inf))
        b["spheres"].append(centers[self._moving])
        if len(b["time"]) >= self.flush_every:
            self.flush()

    def flush(self) -> None:
        """Send the buffered time series as columns."""
        b = self._buffer
        if not b["time"]:
            return
        arr = {k: np.asarray(v) for k, v in b.items()}
        for v in b.values():
            v.clear()
        times = [rr.TimeColumn("sim_time", duration=arr["time"])]
        send = self.rec.send_columns
        steps = len(arr["time"])
        for i in range(self.n):
            q = f"Q{i + 1}"
            send(f"world/quad_{i + 1}", times,
                 rr.Transform3D.columns(translation=arr["position"][:, i], quaternion=arr["quat"][:, i]))
            send(f"world/trails/quad_{i + 1}", times, rr.Points3D.columns(positions=arr["position"][:, i]))
            if len(arr["predicted"]) == steps:
                send(f"world/predictions/quad_{i + 1}", times,
                     rr.LineStrips3D.columns(strips=list(arr["predicted"][:, i]), radii=np.full(steps, 0.01),
                                             colors=np.tile([200, 200, 0], (steps, 1))))
            for k, axis in enumerate(AXES):
                send(f"plots/input/{axis}/{q}", times, rr.Scalars.columns(scalars=arr["inputs"][:, i, k]))
                send(f"plots/solve_time/{q}/{axis}", times, rr.Scalars.columns(scalars=arr["solve"][:, i, k]))
            for k, name in enumerate(("roll", "pitch", "yaw")):
                send(f"plots/angles/{q}/{name}", times, rr.Scalars.columns(scalars=arr["euler"][:, i, k]))
        self._pairs.send(self.rec, "plots/distance", "events/closest_pairs", times)
        self._clearances.send(self.rec, "plots/clearance", "events/closest_clearances", times)
        if not self._clearances.every:
            for o in range(len(self._radii)):
                send(f"plots/clearance/O{o + 1}", times, rr.Scalars.columns(scalars=arr["obstacle_closest"][:, o]))
        for m, k in enumerate(self._moving):
            send(f"world/moving/O{k + 1}", times, rr.Transform3D.columns(translation=arr["spheres"][:, m]))
        if len(self._i):
            send("plots/distance/safety", times, rr.Scalars.columns(scalars=np.full(steps, self.safety_distance)))
        if len(self._radii):
            send("plots/clearance/safety", times, rr.Scalars.columns(scalars=np.full(steps, self.safety_radius)))
        for k, axis in enumerate(AXES):
            send(f"plots/input/{axis}/max", times, rr.Scalars.columns(scalars=np.full(steps, self.limits[k])))
            send(f"plots/input/{axis}/min", times, rr.Scalars.columns(scalars=np.full(steps, -self.limits[k])))

    def close(self) -> None:
        self.flush()
        try:
            self.rec.flush(timeout_sec=FLUSH_TIMEOUT)
        except RuntimeError as err:
            raise MjdmcError(f"rerun: the recording could not be delivered ({err})") from None
        finally:
            self.rec.disconnect()


class _Ranked:
    """One series per item up to ALL_PAIRS_MAX items (`labels`: pairs or agent-obstacle combinations);
    beyond, the CLOSEST_SHOWN smallest values of each step in rank order, with a text entry naming the
    items whenever their ranking changes.  `add` buffers a step, `send` sends the buffer as columns."""

    def __init__(self, labels: list[str], what: str):
        self.labels, self.what = labels, what
        self.every = len(labels) <= ALL_PAIRS_MAX
        self.shown = len(labels) if self.every else CLOSEST_SHOWN
        self._values: list[np.ndarray] = []
        self._events: list[tuple[float, str]] = []
        self._ranking: tuple[int, ...] = ()

    def add(self, time: float, values: np.ndarray) -> None:
        """Buffer one step's values (one per label)."""
        if self.every:
            self._values.append(values)
            return
        candidates = np.argpartition(values, self.shown - 1)[:self.shown]
        ranked = candidates[np.lexsort((candidates, values[candidates]))]  # by value, ties by label order
        self._values.append(values[ranked])
        ranking = tuple(int(k) for k in ranked)
        if ranking != self._ranking:
            self._ranking = ranking
            self._events.append((time, f"closest {self.what}: " + ", ".join(self.labels[k] for k in ranking)))

    def send(self, rec: rr.RecordingStream, series: str, events: str, times: list) -> None:
        if not self._values:
            return
        values = np.asarray(self._values)
        self._values.clear()
        for k in range(self.shown):
            name = self.labels[k] if self.every else f"closest_{k + 1}"
            rec.send_columns(f"{series}/{name}", times, rr.Scalars.columns(scalars=values[:, k]))
        if self._events:
            when, text = zip(*self._events)
            self._events.clear()
            rec.send_columns(events, [rr.TimeColumn("sim_time", duration=np.asarray(when))],
                             rr.TextLog.columns(text=list(text), level=["INFO"] * len(text)))


class RerunObserver:
    """Streams a run to `target` while it is simulated (a `mjdmc.run.RunObserver`)."""

    def __init__(self, target: RerunTarget, flush_every: int = DEFAULT_FLUSH_EVERY):
        if target.path is None and not target.spawn and target.connect is None:
            raise ConfigError("rerun: expected a file path, spawn or a connect URL")
        self.target, self.flush_every = target, flush_every
        self.recorder: RerunRecorder | None = None

    def start(self, scenario, scene, plant) -> None:
        t = self.target
        self.recorder = RerunRecorder(scene, formation_slots(scenario, scene.starts), scenario.avoidance.safety_radius,
                                      scenario.control.limits.per_axis, path=t.path, spawn=t.spawn, connect=t.connect,
                                      flush_every=self.flush_every, ground=plant.has_ground)

    def step(self, time: float, states: AgentStates, inputs: np.ndarray, telemetry: StepTelemetry) -> None:
        self.recorder.log_step(time, states, inputs, telemetry)

    def close(self) -> None:
        self.recorder.close()
