"""Generated swarm scenarios (`mjdmc generate KIND --agents N --out FILE.toml`), as in `scenarios/swarm/`.

Every kind starts the agents at rest on the ground (z = 0, psi = 0), as the
thesis' agents start, and sends each to an absolute goal (`[formation] shape
= "goals"`: no consensus, `mjdmc.control.multiagent.formation`).  Kinds:

- "circle": antipodal swap on a circle: agent i starts on the ground at
  angle 2 pi i / N on a circle of `radius`, its goal is the opposite point
  of the circle at `altitude`, so every path crosses the centre;
- "sphere": antipodal swap on a sphere of `radius` centred at `altitude`:
  N points spread over the sphere (a Fibonacci lattice), goal of agent i
  the antipode of point i; it starts on the ground at point i's image under
  the Lambert azimuthal equal-area map (a disc of radius 2 `radius`, so the
  starts are as evenly spread as the points);
- "box": random starts on the ground and random goals in a box of side
  `side` (20 m; its ground square times [altitude, altitude + side]), each
  set at least `spacing` apart (rejection sampling from `seed`); the starts
  in that square, or in a wider one (half-side 0.8 spacing sqrt(N)) where N
  starts do not fit; which agent goes to which goal is the draw, a random
  assignment;
- "formation": a formation change: starts on a square grid on the ground,
  goals on a ring at `altitude`, agent i taking the slot opposite its grid
  position's angle (the assignment that makes the paths cross);
- "forest": the agents start on a line on the ground and fly across a
  forest of `obstacles` random spheres (radius 1 to 2 m) to goals on a
  parallel line `side` metres away, at `altitude`;
- "crossing": a formation crossed by spheres: goals on a square grid at
  `altitude` (8 m), `4 spacing / 2.5` apart (4 m), each agent starting on the
  ground below its goal; `obstacles` spheres (default N / 4, at least 2;
  radius 1 to 1.5 m) move at constant velocity (1 to 2 m/s, horizontal, a
  random heading) through a random point of the formation's square, at the
  goals' altitude +- 1 m, one every CROSSING_GAP seconds from the time the
  formation stands (its climb at 0.8 m/s plus 10 s);
- "dense": "box" at the density of the anchor of Luis et al. (2020), 30
  agents in 18 m^3, scaled to our safety radius: their agents keep
  r_min = 0.3 m between centres (Crazyflies), ours 2 r_s = 1.5 m, so lengths
  scale by 5 and volumes by 125: 75 m^3 per agent, goals in a cube of side
  (75 N)^(1/3) (13.1 m for N = 30; the starts, on the ground, need the
  wider square of "box").

The scenario names its avoidance method and nothing else of it: the
separating rule brings its own settings (range sensing, the tilt rows, the
attitude-first mixer: `mjdmc.control.avoidance.separating.IMPLIED`,
docs/avoidance.md); `--method none` writes the same scenario without
avoidance; `--solver` sets `control.solver`, the route of the
per-axis problems (the compiled kernel by default; the coupled x-y-z problems of the separating rule have
their own, `control.coupled_solver`, the compiled kernel by default:
`mjdmc.control.optimization.compiled`).  The topology (required by the schema) is the
undirected ring: with absolute goals and range sensing nobody uses it.  The
duration is the longest straight path at 0.8 m/s plus 30 s, in whole tens of
seconds (the swaps' jams at the centre take most of the extra time); a
crossing lasts at least until its last sphere has left the formation's
square, plus 30 s.  Where that asks more than fits in memory
(`mjdmc.scenario.max_duration`: 250 s for 400 agents, 190 s for 512) the
duration is cut to the whole tens of seconds that fit; the file's
description then says so (`duration_cut`), and `mjdmc generate` prints it.
`--duration` over that limit is an error naming the limit.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjdmc.bounds import MAX_MAGNITUDE
from mjdmc.errors import ConfigError

KINDS = ("circle", "sphere", "box", "formation", "forest", "dense", "crossing")
GENERATED = "generated: mjdmc generate"  # how a generated file's description starts
#: the description line of a generated file: `mjdmc generate` replaces only such files
GENERATED_MARK = f'description = "{GENERATED}'
#: "crossing": seconds between two spheres' passages through the formation
CROSSING_GAP = 6.0
#: Luis et al. (2020): 30 agents in 18 m^3 with r_min = 0.3 m; our 2 r_s = 1.5 m
ANCHOR_VOLUME_PER_AGENT = 18.0 / 30 * (1.5 / 0.3) ** 3  # [m^3]
MIN_SPACING = 2.5  # [m] between starts and between goals: more than the separating rule's deadlock distance
SAMPLE_TIME = 0.05  # [s] the control period of every generated scenario (the DMC's default)
CUT = "duration cut to"  # how the description notes a default duration cut to the memory limit


@dataclass(frozen=True)
class Options:
    """What a generated scenario is made of (lengths [m], duration [s]); None: the kind's default."""

    kind: str
    agents: int
    seed: int = 0
    radius: float | None = None
    altitude: float | None = None
    side: float | None = None
    spacing: float = MIN_SPACING
    obstacles: int | None = None  # None: the kind's default (forest 12, crossing N / 4, at least 2)
    duration: float | None = None
    method: str = "separating"
    name: str | None = None
    solver: str | None = None

    def validate(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(f"generate: expected a kind among {KINDS}, got {self.kind!r}")
        if not 2 <= self.agents <= 512:
            raise ConfigError(f"--agents: expected 2 to 512 agents, got {self.agents}")
        if self.seed < 0:
            raise ConfigError(f"--seed: expected an integer >= 0, got {self.seed}")
        for key in ("radius", "altitude", "side", "duration"):
            value = getattr(self, key)
            if value is not None and not (np.isfinite(value) and value > 0):
                raise ConfigError(f"--{key}: expected a positive number, got {value}")
        if self.duration is not None and self.duration > _most_duration(self.agents):
            raise ConfigError(f"--duration: expected at most {_most_duration(self.agents):g} s for {self.agents} "
                              f"agents (their time series must fit in memory, docs/cli.md), got {self.duration:g}")
        if not (np.isfinite(self.spacing) and self.spacing >= 2 * 0.75):
            raise ConfigError(f"--spacing: expected at least the safety distance 1.5 m, got {self.spacing}")
        for key in ("radius", "altitude", "side", "spacing"):
            value = getattr(self, key)
            if value is not None and value > MAX_MAGNITUDE:
                raise ConfigError(f"--{key}: expected at most {MAX_MAGNITUDE:g} m (the arena bound, docs/cli.md), "
                                  f"got {value:g}")
        if self.obstacles is not None and self.obstacles < 0:
            raise ConfigError(f"--obstacles: expected an integer >= 0, got {self.obstacles}")
        if self.method not in ("separating", "none"):
            raise ConfigError(f"--method: expected 'separating' or 'none', got {self.method!r}")


def _ring_spacing_radius(n: int, spacing: float) -> float:
    """The radius [m] of a circle on which n evenly spaced points are `spacing` apart (chord)."""
    return spacing / (2 * np.sin(np.pi / n))


def _fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) unit vectors spread evenly over the sphere (the Fibonacci lattice)."""
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    azimuth = np.pi * (1 + 5 ** 0.5) * k
    r = np.sqrt(1 - z * z)
    return np.column_stack([r * np.cos(azimuth), r * np.sin(azimuth), z])


def _spread(rng: np.random.Generator, n: int, low: np.ndarray, high: np.ndarray, spacing: float,
            what: str) -> np.ndarray:
    """(n, d) points uniform in the box [low, high], each `spacing` from the others (rejection)."""
    points: list[np.ndarray] = []
    for _ in range(200 * n):
        p = rng.uniform(low, high)
        if all(np.linalg.norm(p - q) >= spacing for q in points):
            points.append(p)
            if len(points) == n:
                return np.array(points)
    raise ConfigError(f"generate: cannot place {n} {what} {spacing} m apart in a box of "
                      f"{np.round(high - low, 2).tolist()} m (pass a larger --side or a smaller --spacing)")


def _crossing(o: Options, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, list[tuple]]:
    """The "crossing" kind: (starts (N, 2), goals (N, 3), spheres [(centre at t = 0, radius, velocity)])."""
    n = o.agents
    side = int(np.ceil(np.sqrt(n)))
    grid = np.array([(i % side, i // side) for i in range(n)], dtype=float) * o.spacing * 1.6
    grid -= grid.mean(axis=0)
    altitude = o.altitude or 8.0
    half = float(np.abs(grid).max())  # the formation's square is [-half, half]^2
    stands = altitude / 0.8 + 10.0  # [s] when the formation stands
    count = max(2, n // 4) if o.obstacles is None else o.obstacles
    spheres = []
    for k in range(count):
        radius, speed, heading = float(rng.uniform(1.0, 1.5)), float(rng.uniform(1.0, 2.0)), rng.uniform(0, 2 * np.pi)
        through = np.array([*rng.uniform(-half, half, 2), altitude + rng.uniform(-1.0, 1.0)])
        velocity = speed * np.array([np.cos(heading), np.sin(heading), 0.0])
        spheres.append(([float(v) for v in through - velocity * (stands + k * CROSSING_GAP)], radius,
                        [float(v) for v in velocity]))
    return grid, np.column_stack([grid, np.full(n, altitude)]), spheres


def _crossing_end(spheres: list[tuple], goals: np.ndarray) -> float:
    """[s] when the last sphere has left the formation's square (its centre beyond every goal by its
    radius plus the sensing range)."""
    end = 0.0
    for center, radius, velocity in spheres:
        c, v = np.array(center), np.array(velocity)
        speed = float(np.linalg.norm(v))
        ahead = (goals - c) @ v / speed  # [m] along the path to each goal
        end = max(end, (float(ahead.max()) + radius + 12.0) / speed)
    return end


def layout(o: Options) -> tuple[np.ndarray, np.ndarray, list[tuple]]:
    """(starts (N, 2) on the ground, goals (N, 3), obstacles [(centre, radius)] or, moving, [(centre at
    t = 0, radius, velocity)]) of the options [m, m/s]."""
    n, rng = o.agents, np.random.default_rng(o.seed)
    obstacles: list[tuple] = []
    if o.kind == "crossing":
        return _crossing(o, rng)
    if o.kind == "circle":
        radius = o.radius or max(8.0, _ring_spacing_radius(n, o.spacing))
        angle = 2 * np.pi * np.arange(n) / n
        ring = radius * np.column_stack([np.cos(angle), np.sin(angle)])
        return ring, np.column_stack([-ring, np.full(n, o.altitude or 10.0)]), obstacles
    if o.kind == "sphere":
        # points spacing apart on the sphere: area 4 pi R^2 over n discs of the spacing's diameter
        radius = o.radius or max(6.0, o.spacing * np.sqrt(n / (4 * np.pi)) * 1.1)
        unit = _fibonacci_sphere(n)
        centre = np.array([0.0, 0.0, o.altitude or radius + 3.0])
        if centre[2] - radius < 1.0:
            raise ConfigError(f"--altitude: the sphere's lowest goal must be above 1 m, got {centre[2] - radius:.2f} m")
        # Lambert azimuthal equal-area map from the top pole: a disc of radius 2 R
        planar = np.linalg.norm(unit[:, :2], axis=1)
        scale = np.where(planar > 0, radius * np.sqrt(2 * (1 - unit[:, 2])) / np.where(planar > 0, planar, 1), 0.0)
        starts = unit[:, :2] * scale[:, None]
        starts *= max(1.0, o.spacing / _min_distance(starts))
        return starts, centre - radius * unit, obstacles
    if o.kind == "formation":
        side = int(np.ceil(np.sqrt(n)))
        grid = np.array([(i % side, i // side) for i in range(n)], dtype=float) * o.spacing * 1.2
        grid -= grid.mean(axis=0)
        radius = o.radius or max(6.0, _ring_spacing_radius(n, o.spacing))
        order = np.argsort(np.arctan2(grid[:, 1], grid[:, 0]) + 1e-9 * np.arange(n), kind="stable")
        angle = np.empty(n)
        angle[order] = 2 * np.pi * np.arange(n) / n + np.pi  # the slot opposite the agent's bearing
        ring = radius * np.column_stack([np.cos(angle), np.sin(angle)])
        return grid, np.column_stack([ring, np.full(n, o.altitude or 8.0)]), obstacles
    if o.kind == "forest":
        width = max(8.0, (n - 1) * o.spacing)
        length = o.side or 24.0
        y = np.linspace(-width / 2, width / 2, n)
        starts = np.column_stack([np.full(n, -length / 2), y])
        goals = np.column_stack([np.full(n, length / 2), y, np.full(n, o.altitude or 6.0)])
        count = 12 if o.obstacles is None else o.obstacles
        for _ in range(200 * max(count, 1)):
            if len(obstacles) == count:
                break
            r = float(rng.uniform(1.0, 2.0))
            c = rng.uniform([-length / 2 + 4, -width / 2, r + 1.0], [length / 2 - 4, width / 2, 2 * (o.altitude or 6.0)])
            if all(np.linalg.norm(c - np.array(q)) >= r + s + 2.0 for q, s in obstacles):
                obstacles.append(([float(v) for v in c], r))
        if len(obstacles) < count:
            raise ConfigError(f"--obstacles: cannot place {count} spheres apart in the forest; pass fewer")
        return starts, goals, obstacles
    side = o.side or (float(np.cbrt(ANCHOR_VOLUME_PER_AGENT * n)) if o.kind == "dense" else 20.0)
    altitude = o.altitude or 2.0
    half = side / 2
    ground = max(half, 0.8 * o.spacing * np.sqrt(n))  # room for n starts `spacing` apart on the ground
    starts = _spread(rng, n, np.array([-ground, -ground]), np.array([ground, ground]), o.spacing, "starts")
    goals = _spread(rng, n, np.array([-half, -half, altitude]), np.array([half, half, altitude + side]), o.spacing,
                    "goals")
    return starts, goals, obstacles


def _min_distance(points: np.ndarray) -> float:
    gap = points[:, None] - points[None]
    d = np.linalg.norm(gap, axis=-1)
    return float(d[np.triu_indices(len(points), 1)].min())


def scenario_tree(o: Options) -> dict:
    """The scenario of the options as a TOML tree (validated by `mjdmc.scenario.scenario_from_tree`)."""
    o.validate()
    starts, goals, obstacles = layout(o)
    n = o.agents
    ring = np.zeros((n, n), dtype=int)
    for i in range(n):
        ring[i, (i - 1) % n] = ring[i, (i + 1) % n] = 1
    travel = float(np.max(np.linalg.norm(goals - np.column_stack([starts, np.zeros(n)]), axis=1)))
    name = o.name or f"{o.kind}{n}" + ("" if o.method == "separating" else "_none")
    seconds = travel / 0.8
    if o.kind == "crossing":
        seconds = max(seconds, _crossing_end(obstacles, goals))
    duration, cut = _duration(o, seconds)
    tree = {
        "name": name,
        "description": f"{GENERATED} {o.kind} --agents {n} --seed {o.seed} (mjdmc.apps.generate){cut}",
        "duration": duration,
        "seed": o.seed,
        "control": {"solver": o.solver} if o.solver else {},
        "formation": {"shape": "goals", "goals": [[round(float(v), 3) for v in g] for g in goals]},
        "topology": {"adjacency": ring.tolist()},
        "avoidance": {"method": o.method},  # the method brings its own settings (module docstring)
        "agents": [{"start": [round(float(x), 3), round(float(y), 3), 0.0, 0.0]} for x, y in starts],
        "obstacles": [{"center": [round(v, 3) for v in c], "radius": round(r, 3),
                       **({"velocity": [round(v, 3) for v in rest[0]]} if rest else {})} for c, r, *rest in obstacles],
    }
    if not tree["control"]:
        del tree["control"]
    return tree


def _most_duration(agents: int) -> float:
    """The longest run [s] of `agents` generated agents whose time series fit in memory."""
    from mjdmc.scenario import max_duration

    return max_duration(agents, SAMPLE_TIME)


def _duration(o: Options, seconds: float) -> tuple[float, str]:
    """The scenario's duration [s] for paths that take `seconds` [s], and the description's note when the
    default was cut to the memory limit ("" otherwise)."""
    if o.duration is not None:
        return o.duration, ""
    most = _most_duration(o.agents)
    wanted = float(10 * np.ceil((seconds + 30) / 10))
    if wanted <= most:
        return wanted, ""
    cut = float(10 * np.floor(most / 10))
    return cut, (f"; {CUT} {cut:g} s: the paths ask {wanted:g} s, but at most {most:g} s of {o.agents} agents "
                 f"fit in memory")


def duration_cut(tree: dict) -> str | None:
    """The note of a generated scenario whose default duration was cut to the memory limit (None: not cut)."""
    description = tree.get("description", "")
    return description[description.index(CUT):] if CUT in description else None


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def to_toml(tree: dict) -> str:
    """A scenario tree as TOML text: scalars, then tables, then arrays of tables."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in tree.items() if not isinstance(v, (dict, list))]
    for key, table in tree.items():
        if isinstance(table, dict):
            lines += ["", f"[{key}]"]
            for k, v in table.items():
                if k == "adjacency" or k == "goals":
                    lines.append(f"{k} = [\n" + ",\n".join(f"  {_toml_value(row)}" for row in v) + ",\n]")
                else:
                    lines.append(f"{k} = {_toml_value(v)}")
    for key, items in tree.items():
        if isinstance(items, list):
            for item in items:
                lines += ["", f"[[{key}]]"] + [f"{k} = {_toml_value(v)}" for k, v in item.items()]
    return "\n".join(lines) + "\n"


def write_scenario(o: Options, out: Path) -> dict:
    """Generate, validate and write the scenario of `o` to `out` (a .toml file); returns its tree."""
    from mjdmc.scenario import scenario_from_tree

    if out.suffix != ".toml":
        raise ConfigError(f"--out: expected a .toml file, got {out}")
    tree = scenario_tree(o)
    text = to_toml(tree)
    import tomllib

    scenario_from_tree(tomllib.loads(text))  # what is written reads back as a valid scenario
    if out.is_dir():
        raise ConfigError(f"--out {out}: is a folder; expected a .toml file")
    if out.exists():
        try:
            with open(out, "rb") as f:  # the first lines only: a read without bound of a device could fill memory
                head = f.read(4096).decode("utf-8", errors="replace").splitlines()[:2]
        except OSError as err:
            raise ConfigError(f"--out {out}: cannot be read to check it ({err.strerror or err})") from None
        if not any(line.startswith(GENERATED_MARK) for line in head):
            raise ConfigError(f"--out {out}: exists and was not written by mjdmc generate, so it is not replaced")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(name, 0o644)
        Path(name).replace(out)  # atomic: the old file or the new one, never half of one
    except OSError as err:
        raise ConfigError(f"--out {out}: cannot be written ({err.strerror or err})") from None
    return tree
