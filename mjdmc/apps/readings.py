"""The readings sweep: combinations of the thesis' open readings flown on its scenarios, scored by its items.

A *reading* is a scenario key whose values are defensible readings of an open passage of the thesis
(`READING_KEYS`; docs/readings.md).  A *combination* gives every reading a value.  A run is one thesis
scenario flown with the readings that can change it (`relevant`): Case 1's `ground_row` changes nothing
without Case 1, `rows` nothing outside Cases 2 and 4, `bound` nothing without avoidance.  Runs are
therefore shared by the combinations that agree on their relevant readings, and each is flown once.

Runs go through the campaign machinery (`mjdmc.apps.campaign_backends`: local processes or Ray) and are
appended, one JSON line each and synced, to a store file: a sweep that is stopped resumes where it
left off.  `scored(...)` gathers a combination's runs and scores them (`mjdmc.apps.thesis_items`).
"""

from __future__ import annotations

import itertools
import json
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from mjdmc.apps import strict_json
from mjdmc.apps.thesis_items import quantities
from mjdmc.errors import ConfigError

#: reading -> its scenario key
READING_KEYS = {"consensus": "control.consensus", "move_suppression_form": "control.move_suppression_form",
                "step_response": "control.step_response", "rate_bounds": "control.rate_bounds",
                "setpoint_start": "control.setpoint_start", "correction": "control.correction",
                "initial_input": "control.initial_input", "ground_row": "avoidance.ground_row",
                "bound": "avoidance.bound", "rows": "avoidance.rows"}
#: the avoidance readings and the rules they can change (None: every rule)
AVOIDANCE_READINGS = {"ground_row": ("case1",), "rows": ("case2", "case4"), "bound": None}
#: formation error bands [m] at which the consensus time is also reported (Table 6.2's is not defined)
CONSENSUS_TOLERANCES = (0.05, 0.01, 1e-3, 1e-4, 1e-6)


def grid_values() -> dict[str, tuple[str, ...]]:
    """Every value of every reading, the package's default first."""
    from mjdmc.control.avoidance.config import BOUNDS, ROW_STEPS
    from mjdmc.control.dmc.config import CONSENSUS_READINGS, READINGS

    values = {"consensus": CONSENSUS_READINGS, **READINGS, "ground_row": ("false", "true"), "bound": BOUNDS,
              "rows": ROW_STEPS}
    defaults = default_readings()
    return {k: (defaults[k], *(v for v in values[k] if v != defaults[k])) for k in READING_KEYS}


def default_readings() -> dict[str, str]:
    """The package's value of every reading (as the scenario would write it)."""
    from mjdmc.control.avoidance import AvoidanceConfig
    from mjdmc.control.dmc.config import DmcConfig

    control, avoidance = DmcConfig(), AvoidanceConfig()
    out = {}
    for reading, key in READING_KEYS.items():
        owner = control if key.startswith("control.") else avoidance
        value = getattr(owner, reading)
        out[reading] = str(value).lower() if isinstance(value, bool) else value
    return out


def package_readings() -> list[str]:
    """The package's default readings as `--set` overrides (`KEY=VALUE`), e.g. to fly a thesis file, which
    writes the readings of docs/readings.md, under the defaults."""
    return [f"{READING_KEYS[k]}={v}" for k, v in default_readings().items()]


def parse_grid(texts: Iterable[str], base: dict[str, str] | None = None) -> dict[str, tuple[str, ...]]:
    """`READING=V1,V2` texts into a grid; readings not named keep `base`'s value (default: the package's).
    A one-line ConfigError names an unknown reading or value."""
    values = grid_values()
    base = default_readings() if base is None else base
    grid = {k: (base[k],) for k in READING_KEYS}
    for text in texts:
        reading, sep, raw = text.partition("=")
        if reading not in values or not sep:
            raise ConfigError(f"--grid: expected READING=V1,V2,... with READING one of {sorted(values)}, got {text!r}")
        chosen = tuple(v for v in raw.split(",") if v)
        bad = [v for v in chosen if v not in values[reading]]
        if bad or not chosen:
            raise ConfigError(f"--grid: {reading}: expected values among {values[reading]}, got {raw!r}")
        grid[reading] = chosen
    return grid


def equivalent(combo: dict[str, str]) -> bool:
    """Whether `combo` flies exactly like another combination of a full grid, so it need not be flown: the
    normalised step response only changes the decision variable's unit unless R = lambda I or the bounds
    are applied in mixed units (tests/test_readings.py), and "mixed_units" is "command" in the input's
    unit."""
    if combo.get("step_response") == "normalised":
        return combo.get("move_suppression_form") != "identity" and combo.get("rate_bounds") != "mixed_units"
    return combo.get("rate_bounds") == "mixed_units"


def combinations(grid: dict[str, tuple[str, ...]]) -> list[dict[str, str]]:
    """Every combination of `grid`, without those `equivalent` to another one of it (when the grid holds
    the combination each is equivalent to)."""
    keys = list(grid)
    every = [dict(zip(keys, values)) for values in itertools.product(*(grid[k] for k in keys))]
    full = set(grid.get("step_response", ())) >= {"input", "normalised"}
    return [c for c in every if not (full and equivalent(c))] if full else every


def relevant(combo: dict[str, str], method: str) -> dict[str, str]:
    """The readings of `combo` that can change a scenario flown with avoidance rule `method`."""
    out = {}
    for reading, value in combo.items():
        rules = AVOIDANCE_READINGS.get(reading, ())
        if reading not in AVOIDANCE_READINGS or (method != "none" and (rules is None or method in rules)):
            out[reading] = value
    return out


@dataclass(frozen=True)
class RunSpec:
    """One run of the sweep: a thesis scenario, its relevant readings, the plant, the duration [s]
    (None: the scenario's own)."""

    scenario: str
    readings: tuple[tuple[str, str], ...]
    plant: str
    duration: float | None

    @property
    def key(self) -> str:
        return strict_json.dumps({"scenario": self.scenario, "readings": dict(self.readings), "plant": self.plant,
                                  "duration": self.duration}, sort_keys=True)

    def overrides(self) -> list[str]:
        out = [f"{READING_KEYS[k]}={v}" for k, v in self.readings] + [f"plant={self.plant}"]
        return out + ([] if self.duration is None else [f"duration={self.duration!r}"])


def scenario_method(name: str) -> str:
    """The avoidance rule thesis scenario `name` flies."""
    from mjdmc.scenario import load_scenario

    return load_scenario(f"thesis/{name}").avoidance.method


def run_specs(combos: Iterable[dict[str, str]], scenarios: Iterable[str], plant: str,
              durations: dict[str, float | None]) -> dict[tuple[int, str], RunSpec]:
    """(combination index, scenario) -> its run (shared where the relevant readings agree)."""
    methods = {name: scenario_method(name) for name in scenarios}
    out = {}
    for index, combo in enumerate(combos):
        for name, method in methods.items():
            out[(index, name)] = RunSpec(name, tuple(sorted(relevant(combo, method).items())), plant,
                                         durations.get(name))
    return out


def fly(spec: RunSpec) -> dict:
    """Worker: fly one run; the quantities the items need (or the error), its consensus time at several
    tolerances and its wall time [s]."""
    from mjdmc.errors import MjdmcError
    from mjdmc.run import load_scenario, simulate
    from mjdmc.sim.metrics import consensus_time, formation_error

    tic = time.perf_counter()
    try:
        result = simulate(load_scenario(f"thesis/{spec.scenario}", spec.overrides()))
    except MjdmcError as err:
        return {"error": " ".join(str(err).split())}
    out = quantities(result.metrics)
    traj, scenario = result.trajectory, result.scenario
    n = traj["position"].shape[1]
    error = formation_error(traj["position"], scenario.formation.slot_offsets(n), scenario.formation.altitudes(n))
    out["consensus_time_at"] = {str(tol): consensus_time(traj["time"], error, tol) for tol in CONSENSUS_TOLERANCES}
    out["wall_s"] = time.perf_counter() - tic
    return out


class RunStore:
    """Finished runs, one JSON line each ({"key": RunSpec.key, "result": ...}), appended and synced."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.results: dict[str, dict] = {}
        if self.path.exists():
            with self.path.open(encoding="utf-8") as f:
                for number, line in enumerate(f, 1):
                    if not line.strip():
                        continue
                    try:
                        entry = json.loads(line)
                        self.results[entry["key"]] = entry["result"]
                    except (ValueError, KeyError, TypeError):
                        if line.endswith("\n"):
                            raise ConfigError(f"{self.path}: line {number} is not a stored run") from None
                        # a last line cut off by a stop: it is flown again

    def add(self, spec: RunSpec, result: dict) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("a", encoding="utf-8") as f:
            f.write(strict_json.dumps({"key": spec.key, "result": result}) + "\n")
            f.flush()
            os.fsync(f.fileno())
        self.results[spec.key] = result


def sweep(specs: Iterable[RunSpec], store: RunStore, backend=None,
          progress: Callable[[int, int], None] | None = None) -> int:
    """Fly every run of `specs` not in `store` on `backend` (`mjdmc.apps.campaign_backends.Backend`; None: local
    processes), adding each to the store as it finishes; returns how many were flown."""
    from mjdmc.apps.campaign_backends import Backend, open_backend

    todo = sorted({s for s in specs if s.key not in store.results}, key=lambda s: s.key)
    if not todo:
        return 0
    backend = backend or Backend()
    backend.check()
    with open_backend(backend) as session:
        for done, (index, result) in enumerate(session.run_all(fly, todo), 1):
            store.add(todo[index], result)
            if progress is not None:
                progress(done, len(todo))
    return len(todo)


def gathered(combos: list[dict[str, str]], specs: dict[tuple[int, str], RunSpec],
             results: dict[str, dict]) -> list[dict[str, dict]]:
    """Per combination, {scenario: result} of the runs in `results` (missing runs left out)."""
    out = [{} for _ in combos]
    for (index, name), spec in specs.items():
        if spec.key in results:
            out[index][name] = results[spec.key]
    return out


def label(combo: dict[str, str], base: dict[str, str] | None = None) -> str:
    """The readings of `combo` that differ from `base` (default: the package's), or "defaults"."""
    base = default_readings() if base is None else base
    changed = [f"{k}={v}" for k, v in combo.items() if base.get(k) != v]
    return ", ".join(changed) or "defaults"


# -- plans: stages of a sweep, each flying a grid or the best combinations of an earlier stage -----------

@dataclass(frozen=True)
class Stage:
    """One stage of a plan (`tools/readings_plan.toml`).

    Attributes:
        name: the stage's name.
        plant: "linear", "nonlinear" or "mujoco".
        scenarios: thesis scenarios to fly.
        durations: scenario -> seconds ("*": every other scenario; absent: the scenario's own).
        grid: reading -> values (the combinations of this stage), or None with `start`.
        start: the stage whose best combinations this stage flies (None with `grid`).
        top: how many of them, per value of `per` (None: over all).
        per: a reading (e.g. "consensus") whose every value keeps its own `top`.
        vary: reading -> values flown with each of those combinations (their product).
        ignore: items left out of this stage's ranking (e.g. those its durations cannot decide).
        include: further combinations flown in this stage, each given by the readings in which it differs
            from `base` (e.g. `base` itself, {}, as the reference).
        base: every reading's value where the grid or an included combination names none (the plan's
            `[base]` table: a plan keeps its meaning when the package's defaults change).
    """

    name: str
    plant: str
    scenarios: tuple[str, ...]
    durations: dict[str, float]
    grid: dict[str, tuple[str, ...]] | None = None
    start: str | None = None
    top: int = 10
    per: str | None = None
    vary: dict[str, tuple[str, ...]] | None = None
    ignore: tuple[str, ...] = ()
    include: tuple[dict[str, str], ...] = ()
    base: dict[str, str] | None = None

    def duration(self, scenario: str) -> float | None:
        return self.durations.get(scenario, self.durations.get("*"))


def load_plan(path: Path) -> list[Stage]:
    """The stages of a plan file (TOML: `[[stage]]` tables with the fields of `Stage`, `from` for `start`);
    one-line ConfigErrors name the stage and the field."""
    import tomllib

    try:
        tree = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise ConfigError(f"{path}: expected a readable TOML plan, got {' '.join(str(err).split())}") from None
    stages, names = [], set()
    values = grid_values()
    base = dict(tree.get("base", {}))
    missing = sorted(set(READING_KEYS) - set(base))
    unknown = sorted(k for k, v in base.items() if k not in values or v not in values[k])
    if missing or unknown:
        raise ConfigError(f"{path}: base: expected a value for every reading {sorted(READING_KEYS)}, "
                          f"got {'no ' + missing[0] if missing else repr(unknown[0]) + ' = ' + repr(base[unknown[0]])}")
    for number, raw in enumerate(tree.get("stage", []), 1):
        raw = dict(raw)
        where = f"{path}: stage {number}"
        name = raw.pop("name", None)
        if not isinstance(name, str) or not name or name in names:
            raise ConfigError(f"{where}: name: expected a new stage name, got {name!r}")
        start = raw.pop("from", None)
        if start is not None and start not in names:
            raise ConfigError(f"{where}: from: expected an earlier stage, got {start!r}")
        grid = raw.pop("grid", None)
        if (grid is None) == (start is None):
            raise ConfigError(f"{where}: expected either grid or from")
        vary = raw.pop("vary", None)
        for field, table in (("grid", grid), ("vary", vary)):
            for reading, chosen in (table or {}).items():
                if reading not in values or not chosen or any(v not in values[reading] for v in chosen):
                    raise ConfigError(f"{where}: {field}.{reading}: expected values among {values.get(reading)}, "
                                      f"got {chosen!r}")
        include = raw.pop("include", [])
        for extra in include:
            for reading, value in extra.items():
                if reading not in values or value not in values[reading]:
                    raise ConfigError(f"{where}: include.{reading}: expected one of {values.get(reading)}, "
                                      f"got {value!r}")
        per = raw.pop("per", None)
        if per is not None and per not in values:
            raise ConfigError(f"{where}: per: expected a reading among {sorted(values)}, got {per!r}")
        try:
            stage = Stage(name=name, plant=raw.pop("plant"), scenarios=tuple(raw.pop("scenarios")),
                          durations={k: float(v) for k, v in raw.pop("durations", {}).items()},
                          grid=None if grid is None else {k: tuple(v) for k, v in grid.items()}, start=start,
                          top=int(raw.pop("top", 10)), per=per,
                          vary=None if vary is None else {k: tuple(v) for k, v in vary.items()},
                          ignore=tuple(raw.pop("ignore", ())), include=tuple(dict(e) for e in include),
                          base=base)
        except KeyError as err:
            raise ConfigError(f"{where}: {err.args[0]}: required") from None
        if raw:
            raise ConfigError(f"{where}: {sorted(raw)[0]}: unknown field")
        if stage.plant not in ("linear", "nonlinear", "mujoco"):
            raise ConfigError(f"{where}: plant: expected linear, nonlinear or mujoco, got {stage.plant!r}")
        stages.append(stage)
        names.add(name)
    if not stages:
        raise ConfigError(f"{path}: expected [[stage]] tables")
    return stages


@dataclass
class StageResult:
    """A stage's combinations, their runs ({scenario: result}) and their ranking (best first)."""

    stage: Stage
    combos: list[dict[str, str]]
    runs: list[dict[str, dict]]
    ranking: list[int]


def rank(runs: list[dict[str, dict]], ignore: Iterable[str] = ()) -> list[int]:
    """Indices of the combinations, best first: most items reproduced (of those scored), then the largest
    mean share of the groups, then the index (the grid's order)."""
    from mjdmc.apps.thesis_items import score, shares

    ignore = set(ignore)

    def key(index: int):
        items = {k: v for k, v in score(runs[index]).items() if k not in ignore}
        reproduced = sum(1 for _, ok in items.values() if ok)
        groups = [k / n for k, n in shares(items).values() if n]
        return -reproduced, -(sum(groups) / len(groups) if groups else 0.0), index

    return sorted(range(len(runs)), key=key)


def stage_combinations(stage: Stage, done: dict[str, StageResult]) -> list[dict[str, str]]:
    """The combinations a stage flies: its grid, or the best of its `start` stage times its `vary`."""
    base = stage.base or default_readings()
    extra = [{**base, **e} for e in stage.include]
    if stage.grid is not None:
        return _unique(combinations({k: stage.grid.get(k, (base[k],)) for k in READING_KEYS}) + extra)
    earlier = done[stage.start]
    chosen, kept = [], {}
    for index in earlier.ranking:
        group = earlier.combos[index].get(stage.per) if stage.per else None
        if kept.get(group, 0) < stage.top:
            kept[group] = kept.get(group, 0) + 1
            chosen.append(earlier.combos[index])
    varied = [{**combo, **dict(zip(stage.vary or {}, values))} for combo in chosen
              for values in itertools.product(*(stage.vary or {}).values())]
    return _unique(varied + extra)


def _unique(combos: list[dict[str, str]]) -> list[dict[str, str]]:
    out, seen = [], set()
    for combo in combos:
        marker = strict_json.dumps(combo, sort_keys=True)
        if marker not in seen:
            seen.add(marker)
            out.append(combo)
    return out


def run_plan(stages: list[Stage], store_dir: Path, backend=None, only: Iterable[str] | None = None,
             fly_runs: bool = True, progress: Callable[[str, int, int], None] | None = None) -> dict[str, StageResult]:
    """Every stage in order (the runs of each in `store_dir/<plant>.jsonl`); with `fly_runs` False, only what
    is stored (a report of a sweep flown before).  `only`: the stages to fly (the others are read)."""
    only = None if only is None else set(only)
    done: dict[str, StageResult] = {}
    stores: dict[str, RunStore] = {}
    for stage in stages:
        combos = stage_combinations(stage, done)
        specs = run_specs(combos, stage.scenarios, stage.plant, {n: stage.duration(n) for n in stage.scenarios})
        store = stores.setdefault(stage.plant, RunStore(Path(store_dir) / f"{stage.plant}.jsonl"))
        if fly_runs and (only is None or stage.name in only):
            sweep(specs.values(), store, backend,
                  None if progress is None else (lambda k, n, name=stage.name: progress(name, k, n)))
        runs = gathered(combos, specs, store.results)
        done[stage.name] = StageResult(stage, combos, runs, rank(runs, stage.ignore))
    return done
