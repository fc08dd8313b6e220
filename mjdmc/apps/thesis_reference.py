"""What the thesis reports, per study: the values of `thesis_reference.toml` as `ThesisValues`."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources


@dataclass(frozen=True)
class ThesisValues:
    """What the thesis reports for one study (None: not reported).

    consensus_s: Table 6.2 [s]; solve_ms: Table 6.2 per axis x, y, z, psi [ms];
    min_pair_m / min_obstacle_m: closest distance quoted in the text [m];
    max_roll / max_pitch: largest angles quoted [rad]; safe: whether the
    thesis reports the study free of safety violations; note: its words."""

    consensus_s: float | None = None
    solve_ms: tuple[float, float, float, float] | None = None
    min_pair_m: float | None = None
    min_obstacle_m: float | None = None
    max_roll: float | None = None
    max_pitch: float | None = None
    safe: bool | None = None
    note: str = ""


def _load() -> dict:
    """The thesis' reported values and the cause wordings (`mjdmc/apps/thesis_reference.toml`)."""
    return tomllib.loads((resources.files("mjdmc.apps") / "thesis_reference.toml").read_text(encoding="utf-8"))


REFERENCE = _load()
THESIS = {name: ThesisValues(**{k: (tuple(v) if k == "solve_ms" else v) for k, v in values.items()})
          for name, values in REFERENCE["studies"].items()}
