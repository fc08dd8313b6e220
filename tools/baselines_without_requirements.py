"""A plug-in for control runs: the baselines (orca, cbf, bvc) without their requirements, so that a scenario's
own readings (e.g. the thesis' `control.initial_input = "zero"`, `avoidance.bound = "moves"`) fly with them.

    .venv/bin/mjdmc run arena/thesis_case2 --set avoidance.method=cbf --plugin tools/baselines_without_requirements.py

Not for results: docs/arena.md, "What they need", shows what these readings do to the baselines.
"""

import dataclasses

import mjdmc.control.avoidance.baselines  # noqa: F401  (registers the baselines)
from mjdmc.control.avoidance import rules

for name in ("orca", "cbf", "bvc"):
    rules._RULES.add(name, dataclasses.replace(rules._RULES.get(name), requires=None), replace=True)
