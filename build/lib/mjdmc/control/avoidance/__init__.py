"""Collision and obstacle avoidance: rules (plug-ins) that turn what an agent knows into output rows.

Importing this package registers the thesis' Cases 1-4 (`thesis_cases`).
"""

from mjdmc.control.avoidance import thesis_cases  # noqa: F401  (registers "case1" .. "case4")
from mjdmc.control.avoidance.config import CASE_METHODS, AvoidanceConfig
from mjdmc.control.avoidance.rules import (AvoidanceRule, Knowledge, OutputRows, RuleContext, avoidance_rule,
                                           avoidance_rule_names, register_avoidance_rule)

__all__ = ["CASE_METHODS", "AvoidanceConfig", "AvoidanceRule", "Knowledge", "OutputRows", "RuleContext",
           "avoidance_rule", "avoidance_rule_names", "register_avoidance_rule"]
