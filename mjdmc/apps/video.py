"""An MP4 video of a run (`mjdmc run ... --video PATH.mp4`): MuJoCo's renderer, headless.

- **GL**: `mujoco.Renderer` needs an OpenGL context without a display: EGL, else OSMesa
  (`gl_backend`): MUJOCO_GL itself when it names one (egl, osmesa, glfw, glx), else EGL then
  OSMesa, each probed in a child process before the simulation (a failed EGL start cannot be
  undone in this process); the first that renders is made this process's (`use_gl_backend`).
  None: a one-line ConfigError naming MUJOCO_GL and the Debian packages that bring EGL.
  Choosing sets MUJOCO_GL (and PYOPENGL_PLATFORM) in this process's environment, on purpose (MuJoCo
  reads them); only `gl_backend` does so, called when something renders: a run with `--video`
  (before it flies) and a `FrameRenderer` (the video, an environment's `render_mode="rgb_array"`).
  Nothing else in mjdmc writes os.environ (`mjdmc.plant.scene.pymjcf`).
- **Camera**: a free camera aimed at the centre of the agents' bounding box from a fixed
  azimuth and elevation, far enough that the sphere around all agents (their safety spheres
  included) fits in the narrower of the two fields of view (`TrackingCamera`), every frame.
- **Scene**: the run's own MuJoCo scene, posed from the states the run recorded (every plant:
  the thesis' models too); the r_s safety spheres are the scene's (geom group 1); each agent's
  trail since the start is drawn as line geoms added to the `MjvScene` (at most
  `TRAIL_SEGMENTS` per agent, evenly thinned).
- **Frames**: frame k shows the state of the last control instant at or before k / fps, so a
  run of T seconds has ceil(T * fps) frames; the default fps is one frame per control period.
- **File**: H.264 in MP4 (yuv420p) by the ffmpeg that imageio-ffmpeg ships, written to the
  staged file (`mjdmc.apps.output.StagedFile`) and renamed into place with the other outputs.

Rendering only reads the run; it never changes it (test).  It sets the scene model's offscreen
buffer size (`vis.global_.offwidth`/`offheight`, nothing the physics reads).
"""

from __future__ import annotations

import importlib
import math
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from mjdmc.apps.posing import PosedScene
from mjdmc.control.protocol import StepTelemetry
from mjdmc.errors import ConfigError, MjdmcError
from mjdmc.extras import install_hint
from mjdmc.plant.state import AgentStates

if TYPE_CHECKING:
    from mjdmc.plant.scene import Scene
    from mjdmc.scenario import Scenario
    from mjdmc.sim.plant import Plant

DEFAULT_SIZE = (640, 480)  # [px]
MAX_SIDE = 4096  # [px]
MAX_FPS = 240.0
AZIMUTH, ELEVATION = 135.0, -35.0  # [deg] the camera's fixed direction
MIN_VIEW_RADIUS = 3.0  # [m] the camera never closes in further than this around the agents
TRAIL_SEGMENTS = 240  # per agent
TRAIL_WIDTH = 2.0  # [px]
GROUND_GRID = 10.0  # [m] grid spacing the ground is drawn with
DROP_COLOR = np.array([0.8, 0.8, 0.8, 0.35], dtype=np.float32)  # the line from each agent down to the ground
QUALITY = 6  # imageio-ffmpeg's 1..10 (libx264 CRF 20)
GL_BACKENDS = ("egl", "osmesa")
NAMED_BACKENDS = ("egl", "osmesa", "glfw", "glx")
DEBIAN_GL_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 (or libosmesa6)"
PROBE_TIMEOUT = 120.0  # [s]
COLORS = np.array([[0.12, 0.47, 0.71], [1.0, 0.5, 0.05], [0.17, 0.63, 0.17], [0.84, 0.15, 0.16],
                   [0.58, 0.4, 0.74], [0.55, 0.34, 0.29], [0.89, 0.47, 0.76], [0.5, 0.5, 0.5],
                   [0.74, 0.74, 0.13], [0.09, 0.75, 0.81]])  # one per agent, in turn

_PROBE = ("import mujoco\n"
          "m = mujoco.MjModel.from_xml_string('<mujoco/>')\n"
          "r = mujoco.Renderer(m, 16, 16)\n"
          "r.update_scene(mujoco.MjData(m))\n"
          "r.render()\n"
          "r.close()\n")
_ZERO, _IDENTITY = np.zeros(3), np.eye(3).reshape(-1)
_active: str | None = None  # the backend this process renders with, once chosen


def parse_size(text: str) -> tuple[int, int]:
    """`WxH` (e.g. 640x480) as (width, height) [px]: even numbers in [16, MAX_SIDE] (H.264 in
    yuv420p needs even sides); else a one-line ConfigError naming --video-size."""
    match = re.fullmatch(r"\s*(\d{1,6})\s*[xX]\s*(\d{1,6})\s*", str(text))
    if match is None:
        raise ConfigError(f"--video-size: expected WIDTHxHEIGHT in pixels like 640x480, got {str(text)!r:.40}")
    width, height = int(match[1]), int(match[2])
    for name, side in (("width", width), ("height", height)):
        if not 16 <= side <= MAX_SIDE or side % 2:
            raise ConfigError(f"--video-size: expected an even {name} in [16, {MAX_SIDE}] pixels, got {side}")
    return width, height


def check_fps(fps: float | None, control_period: float) -> float:
    """Frames per second of the video: `fps`, or one frame per control period when None; a
    one-line ConfigError naming --video-fps unless it is in (0, MAX_FPS]."""
    if fps is None:
        return 1.0 / control_period
    if not (math.isfinite(fps) and 0 < fps <= MAX_FPS):
        raise ConfigError(f"--video-fps: expected a number of frames per second in (0, {MAX_FPS:g}], got {fps}")
    return float(fps)


def check_encoder() -> None:
    """imageio-ffmpeg and its ffmpeg are there (else a one-line ConfigError naming --video)."""
    try:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError) as err:
        raise ConfigError(f"--video: needs imageio-ffmpeg and its ffmpeg ({_first_line(err)}); install them with "
                          f"{install_hint('video')}") from None


def _first_line(err: object) -> str:
    lines = [line for line in str(err).splitlines() if line.strip()]
    return lines[-1].strip() if lines else type(err).__name__


def _probe(backend: str) -> str | None:
    """None if a child process renders with MUJOCO_GL=`backend`, else why not (one line)."""
    env = dict(os.environ, MUJOCO_GL=backend)
    if backend in GL_BACKENDS:
        env["PYOPENGL_PLATFORM"] = backend
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True,
                              timeout=PROBE_TIMEOUT, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.TimeoutExpired) as err:
        return _first_line(err)
    return None if proc.returncode == 0 else _first_line(proc.stderr or f"exit status {proc.returncode}")


def gl_backend() -> str:
    """The OpenGL backend this process renders with, chosen and made current on the first call
    (module docstring); a one-line ConfigError naming MUJOCO_GL when none works."""
    global _active
    if _active is not None:
        return _active
    asked = os.environ.get("MUJOCO_GL", "").strip().lower()
    candidates = (asked,) if asked in NAMED_BACKENDS else GL_BACKENDS
    failures = []
    for backend in candidates:
        reason = _probe(backend)
        if reason is None:
            use_gl_backend(backend)
            _active = backend
            return backend
        failures.append(f"MUJOCO_GL={backend}: {reason}")
    raise ConfigError(f"--video: no OpenGL backend renders headless ({'; '.join(failures)}); install EGL (Debian: "
                      f"{DEBIAN_GL_PACKAGES}) or set MUJOCO_GL to a backend that works here")


def use_gl_backend(backend: str) -> None:
    """Make `mujoco.Renderer` create its contexts with `backend` in this process: MUJOCO_GL (and
    PyOpenGL's platform) set, and MuJoCo's GL-context module read again (it reads MUJOCO_GL once,
    when imported)."""
    platform = os.environ.get("PYOPENGL_PLATFORM")
    if backend in GL_BACKENDS:
        if platform and platform.lower() != backend and "OpenGL" in sys.modules:
            raise ConfigError(f"--video: PyOpenGL already runs on PYOPENGL_PLATFORM={platform} in this process; "
                              f"MUJOCO_GL={backend} needs {backend}")
        os.environ["PYOPENGL_PLATFORM"] = backend
    os.environ["MUJOCO_GL"] = backend
    renderer_module = sys.modules[mujoco.Renderer.__module__]
    importlib.reload(renderer_module.gl_context)


def _add_line(scene: mujoco.MjvScene, start, end, rgba: np.ndarray, width: float) -> None:
    """Append a line geom from `start` to `end` [m], `width` [px], unlit, to `scene`."""
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_LINE, _ZERO, _ZERO, _IDENTITY, rgba)
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, width, np.asarray(start, float), np.asarray(end, float))
    geom.emission = 1.0
    scene.ngeom += 1


def _render_model(model: mujoco.MjModel, width: int, height: int) -> mujoco.MjModel:
    """A copy of the run's model to render with (the run's stays untouched): an offscreen buffer of
    at least `width` x `height`, no multisampling, the ground drawn as a coarse grid (software GL
    renders each grid cell; the physics does not read that size)."""
    model = model.__copy__()
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    model.vis.quality.offsamples = 0
    planes = model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE
    model.geom_size[planes, 2] = np.maximum(model.geom_size[planes, 2], GROUND_GRID)
    return model


def frames_before(step: int, control_period: float, fps: float) -> int:
    """How many frames fall before control instant `step` (frame k at k / fps [s])."""
    return max(0, math.ceil(step * control_period * fps - 1e-9))


class TrackingCamera:
    """A free camera that keeps a set of points (and a margin around each) in view."""

    def __init__(self, fovy_deg: float, aspect: float, margin: float):
        half = math.radians(fovy_deg) / 2
        self.half_angle = min(half, math.atan(math.tan(half) * aspect))  # the narrower field of view
        self.margin = margin
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.azimuth, self.camera.elevation = AZIMUTH, ELEVATION

    def aim(self, points: np.ndarray) -> mujoco.MjvCamera:
        """The camera aimed at (K, 3) `points` [m]: their bounding sphere fits in view."""
        low, high = points.min(axis=0), points.max(axis=0)
        radius = max(float(np.linalg.norm(high - low)) / 2 + self.margin, MIN_VIEW_RADIUS)
        self.camera.lookat[:] = (low + high) / 2
        self.camera.distance = radius / math.sin(self.half_angle)
        return self.camera


class FrameRenderer:
    """Frames of a run's MuJoCo scene posed at given states (module docstring: GL, camera, scene, trails):
    `render(states, time)` the (height, width, 3) uint8 frame, with each agent's trail through the positions
    added by `add_trail`.  Used by the video and by the environments' `render()`."""

    def __init__(self, scene: Scene, safety_radius: float | None, size: tuple[int, int] = DEFAULT_SIZE,
                 what: str = "--video"):
        """`what` names the renderer's user in its errors (an option, `render_mode`)."""
        gl_backend()
        self.width, self.height = size
        self.model = model = _render_model(scene.model, self.width, self.height)
        self._posed = PosedScene(scene, model)
        try:
            self._renderer = mujoco.Renderer(model, height=self.height, width=self.width)
        except Exception as err:  # noqa: BLE001 - MuJoCo's and the GL libraries' errors, reported in one line
            raise MjdmcError(f"{what}: MuJoCo's renderer could not start on MUJOCO_GL={gl_backend()} "
                             f"({_first_line(err)})") from None
        self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False  # 3x the cost of a frame on llvmpipe
        margin = (safety_radius or 0.0) + scene.quad.radius
        self._camera = TrackingCamera(model.vis.global_.fovy, self.width / self.height, margin)
        self._colors = np.column_stack([COLORS[np.arange(scene.n_agents) % len(COLORS)],
                                        np.ones(scene.n_agents)]).astype(np.float32)
        self._ground = -scene.quad.rest_height  # [m] where the ground plane is
        self._trail: list[np.ndarray] = []

    def add_trail(self, position: np.ndarray) -> None:
        """Extend every agent's trail to `position` (N, 3) [m]."""
        self._trail.append(np.array(position, dtype=float))

    def clear_trail(self) -> None:
        self._trail = []

    def render(self, states: AgentStates, time: float) -> np.ndarray:
        """(height, width, 3) uint8: the scene posed at `states` and the moving spheres where they are
        at `time` [s], with the trails so far."""
        self._posed.pose(states, time)
        renderer = self._renderer
        renderer.update_scene(self._posed.data, self._camera.aim(states.position))
        if self._trail:
            self._draw_trails(renderer.scene)
        return renderer.render()

    def _draw_trails(self, scene: mujoco.MjvScene) -> None:
        """Each agent's trail since the start (thinned to `TRAIL_SEGMENTS`) and a line from it down to
        the ground, as line geoms after the model's."""
        trail = np.asarray(self._trail)  # (T, N, 3)
        n_agents = trail.shape[1]
        for i, p in enumerate(trail[-1]):
            if scene.ngeom < scene.maxgeom:
                _add_line(scene, p, [p[0], p[1], self._ground], DROP_COLOR, 1.0)
        stride = max(1, math.ceil((len(trail) - 1) / TRAIL_SEGMENTS))
        points = trail[::stride]
        if (len(trail) - 1) % stride:
            points = np.concatenate([points, trail[-1:]])
        segments = min(len(points) - 1, (scene.maxgeom - scene.ngeom) // n_agents)
        if segments < 1:
            return
        points = points[len(points) - 1 - segments:]
        for i in range(n_agents):
            for k in range(segments):
                _add_line(scene, points[k, i], points[k + 1, i], self._colors[i], TRAIL_WIDTH)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class VideoObserver:
    """A `mjdmc.run.RunObserver` that renders every frame of a run and writes it as an MP4.

    `path`: the file ffmpeg writes (the staged `.partial` of `mjdmc run`); `size` (width, height)
    [px]; `fps` frames per second (None: one per control period).  Call `gl_backend()` and
    `check_encoder()` before the run to fail before the simulation; `discard()` stops the encoder
    of a run that failed."""

    def __init__(self, path: Path, size: tuple[int, int] = DEFAULT_SIZE, fps: float | None = None):
        self.path = Path(path)
        self.width, self.height = size
        self.fps = fps
        self.frames = 0
        self._writer = None
        self._frames: FrameRenderer | None = None

    def start(self, scenario: Scenario, scene: Scene, plant: Plant) -> None:
        import imageio_ffmpeg

        gl_backend()
        self.period = plant.control_period
        self.fps = check_fps(self.fps, self.period)
        self.expected = frames_before(round(scenario.duration / self.period), self.period, self.fps)
        self._frames = FrameRenderer(scene, scenario.avoidance.safety_radius, (self.width, self.height))
        self.model = self._frames.model
        self._step = 0
        self._writer = imageio_ffmpeg.write_frames(
            str(self.path), (self.width, self.height), fps=self.fps, codec="libx264", quality=QUALITY,
            macro_block_size=1, pix_fmt_out="yuv420p", output_params=["-f", "mp4"])
        self._writer.send(None)  # starts ffmpeg

    def step(self, time: float, states: AgentStates, inputs: np.ndarray, telemetry: StepTelemetry) -> None:
        self._frames.add_trail(states.position)
        count = (frames_before(self._step + 1, self.period, self.fps)
                 - frames_before(self._step, self.period, self.fps))
        self._step += 1
        if count <= 0:
            return
        frame = self.render(states, time)
        for _ in range(count):
            self._writer.send(frame)
            self.frames += 1

    def render(self, states: AgentStates, time: float) -> np.ndarray:
        """(height, width, 3) uint8: the scene posed at `states` and `time` [s], with the trails so far."""
        return self._frames.render(states, time)

    def close(self) -> None:
        """Finish the file: every frame encoded (a MjdmcError if ffmpeg failed or frames are missing)."""
        writer, self._writer = self._writer, None
        self._free_renderer()
        if writer is None:
            return
        try:
            writer.close()
        except (OSError, RuntimeError) as err:
            raise MjdmcError(f"--video {self.path}: ffmpeg failed ({_first_line(err)})") from None
        if self.frames != self.expected:
            raise MjdmcError(f"--video {self.path}: wrote {self.frames} frames, expected {self.expected}")

    def discard(self) -> None:
        """Stop the encoder and the renderer of a run that did not complete (the file is the caller's to remove)."""
        writer, self._writer = self._writer, None
        self._free_renderer()
        if writer is not None:
            try:
                writer.close()
            except Exception:  # noqa: BLE001 - cleaning up after a failure: the failure is what matters
                pass

    def _free_renderer(self) -> None:
        if self._frames is not None:
            self._frames.close()
            self._frames = None
