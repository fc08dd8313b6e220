"""Collision and obstacle avoidance: rules (plug-ins) that turn what an agent knows into output rows.

Importing this package registers the thesis' Cases 1-4 (`thesis_cases`), our
separating rule (`separating`) and the field's baselines (`baselines`: "orca",
"cbf", "bvc").
"""

from mjdmc.control.avoidance import separating, thesis_cases  # noqa: F401  (register "separating", "case1" .. "case4")
from mjdmc.control.avoidance import baselines  # noqa: F401  (register "orca", "cbf", "bvc"), after separating
from mjdmc.control.avoidance.config import CASE_METHODS, AvoidanceConfig
from mjdmc.control.avoidance.rules import (AvoidanceRule, Knowledge, MovingSpheres, OutputRows, RuleContext,
                                           avoidance_rule, avoidance_rule_names, register_avoidance_rule)

__all__ = ["CASE_METHODS", "AvoidanceConfig", "AvoidanceRule", "Knowledge", "MovingSpheres", "OutputRows",
           "RuleContext", "avoidance_rule", "avoidance_rule_names", "register_avoidance_rule"]
