"""Resuming an interrupted campaign: the same command with `--resume` flies only the runs it lacks.

A campaign's folder (`--out DIR`) holds PLAN, the digest of every run it
planned (`plan_digest`: each scenario flown, as resolved, and each run's
labels and seed) on its first line and the plug-ins it was flown with
(`mjdmc.apps.plugins`, a `plugin ID` line each, `plan_text`), beside its
finished runs (`runs.jsonl`).  With `--resume`,
a campaign whose own plan has DIR's digest, and whose summary.json says
`"interrupted": true`, reads DIR's finished runs back and flies the others
only; the folder it writes is the one the campaign would have written
uninterrupted (the runs are deterministic: only the measured times differ;
`wall_time_s` is the last session's).  Any other DIR is a one-line
ConfigError naming --resume; so is a resume with other `--plugin` values
than the campaign's (`check_plugins`, before any scenario is read): the
plug-ins define what the scenarios' names mean.  How many runs fly at once
(`--jobs`, `--backend`) may differ between the sessions.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Sequence
from pathlib import Path

from mjdmc.errors import ConfigError

PLAN = "plan.sha256"


def _plain(value):
    """JSON for what `dataclasses.asdict` leaves (numpy values, paths)."""
    return value.tolist() if hasattr(value, "tolist") else repr(value)


def plan_digest(tasks: Sequence) -> str:
    """sha256 (hex) of what `tasks` (`mjdmc.apps.campaign.Task`) fly: each distinct scenario, and each task's
    labels, seed and scenario, in order."""
    digest = hashlib.sha256()
    numbers: dict[int, int] = {}  # id of a task's base scenario -> its number
    for task in tasks:
        number = numbers.get(id(task.base))
        if number is None:
            number = numbers[id(task.base)] = len(numbers)
            digest.update(json.dumps(dataclasses.asdict(task.base), sort_keys=True, default=_plain).encode())
        digest.update(f"\n{task.labels!r} {task.seed} {number}".encode())
    return digest.hexdigest()


def plan_text(digest: str, plugins: Sequence[str] = ()) -> str:
    """PLAN's contents: the digest, then a `plugin ID` line per plug-in (`mjdmc.apps.plugins.plugin_id`)."""
    return "".join(f"{line}\n" for line in [digest, *(f"plugin {p}" for p in plugins)])


def _read_plan(out: Path) -> tuple[str, tuple[str, ...]]:
    """(digest, plug-ins) of the campaign in `out`; a one-line ConfigError naming --resume."""
    try:
        lines = (out / PLAN).read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise ConfigError(f"--resume {out}: is not the folder of a campaign ({PLAN} missing); expected the --out "
                          f"of an interrupted campaign") from None
    except (OSError, ValueError) as err:
        raise ConfigError(f"--resume {out}: cannot be read ({getattr(err, 'strerror', None) or err})") from None
    return (lines[0].strip() if lines else ""), tuple(line.removeprefix("plugin ") for line in lines[1:]
                                                      if line.startswith("plugin "))


def check_plugins(out: Path, plugins: Sequence[str]) -> None:
    """A one-line ConfigError naming --resume unless the campaign in `out` was flown with the plug-ins
    `plugins` (ids, in order)."""
    _, planned = _read_plan(Path(out))
    if tuple(planned) != tuple(plugins):
        def shown(ids):
            return " ".join(f"--plugin {p}" for p in ids) or "no --plugin"

        raise ConfigError(f"--resume {out}: the campaign was flown with {shown(planned)}; expected the same "
                          f"plug-ins, got {shown(plugins)}")


def finished_runs(out: Path, tasks: Sequence, digest: str) -> list[dict]:
    """The records of the runs that the interrupted campaign in `out` finished, if it planned the runs of
    `tasks` (whose `plan_digest` is `digest`); else a one-line ConfigError naming --resume."""
    out = Path(out)
    planned, _ = _read_plan(out)
    try:
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
        lines = (out / "runs.jsonl").read_text(encoding="utf-8").splitlines()
    except FileNotFoundError as err:
        raise ConfigError(f"--resume {out}: is not the folder of a campaign ({Path(err.filename).name} missing); "
                          f"expected the --out of an interrupted campaign") from None
    except (OSError, ValueError) as err:
        raise ConfigError(f"--resume {out}: cannot be read ({getattr(err, 'strerror', None) or err})") from None
    if planned != digest:
        raise ConfigError(f"--resume {out}: holds another campaign (other scenarios, seeds or settings); expected "
                          f"the command of the interrupted campaign")
    if summary.get("interrupted") is not True:
        raise ConfigError(f"--resume {out}: holds a complete campaign (summary.json: \"interrupted\": false); "
                          f"nothing to fly")
    records = []
    for number, line in enumerate(lines, 1):
        try:
            record = json.loads(line)
            task = tasks[record["index"]]
            ours = record["seed"] == task.seed and record["labels"] == dict(task.labels)
        except (ValueError, KeyError, IndexError, TypeError):
            ours = False
        if not ours:
            raise ConfigError(f"--resume {out}: runs.jsonl line {number} is not a run of this campaign")
        records.append(record)
    return records
