"""Configuration of collision and obstacle avoidance: which rule, and its distances."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mjdmc.control.avoidance.rules import avoidance_rule, check_no_params
from mjdmc.errors import ConfigError
from mjdmc.settings import BOOLEAN, INTEGERS, NUMBER, STRING, STRINGS, TABLE, check_fields, setting

#: the thesis' cases by number: the scenario key `avoidance.case` is an alias of `avoidance.method`
CASE_METHODS = {0: "none", 1: "case1", 2: "case2", 3: "case3", 4: "case4"}
#: whom an agent's avoidance rule knows of (`AvoidanceConfig.neighbours`)
NEIGHBOURS = ("graph", "range")
#: readings of (5.4)-(5.5) (docs/readings.md): what the rows bound (`AvoidanceConfig.bound`) and at which
#: horizon steps (`AvoidanceConfig.rows`); default first
BOUNDS = ("prediction", "moves")
ROW_STEPS = ("horizon", "conflict", "from_conflict")
#: Cases 2 and 4: how a bound's side is chosen (`AvoidanceConfig.rule`)
SIDE_RULES = ("shape", "side")


@dataclass(frozen=True)
class AvoidanceConfig:
    """Which avoidance rule, and its parameters.

    Attributes:
        method: "none" or a registered rule (`mjdmc.control.avoidance.rules`): the thesis'
            "case1" .. "case4" (Algorithms 1-4) or one registered by the user.
        safety_radius: r_s [m]; the pair safety distance is 2 r_s.
        distance: avoidance distance r_a [m], > 2 r_s.
        directions: Case 2, one of "x", "y", "z" per agent.
        evasion: Case 3, +1 (up) or -1 (down) per agent; Case 1 (ours, optional): the same signs,
            +1 evading up by z_min = z_i + z_e (5.13) instead of down by (5.12) (None: the thesis,
            every agent down).
        rule: Cases 2 and 4, how a bound's side is chosen: "shape" (the
            thesis' Table 5.1: against the predicted motion) or "side"
            (our variant: against the other body, i.e. the agent may not
            come closer along that axis but may always move away).
        evasion_floor: Cases 1 and 3, our variant: z_max of (5.12)/(5.14)
            is never set below this altitude [m] (None: the thesis, no floor).
        ground_row: Case 1, a reading: with z_max of (5.12) also the complementary
            z_min = 0 that the thesis gives (5.14) ("in all cases, the complementary
            constraint ... z_min = 0") and every z cap of Table 5.1.
        bound: a reading of (5.4)-(5.5), G du <= x_max - x_sp + e_x: "prediction" (e_x the
            prediction error (4.5), so the rows bound x_hat = f + G du) or "moves" (e_x the
            error at the current instant, x_sp - x_m, so the rows bound the moves' own effect from
            the measured output, x_m + G du).
        rows: Cases 2 and 4, the horizon steps that carry the rows: "horizon" (every step, k = 1..
            n_p), "conflict" (only the earliest step where (5.3) holds, the step of sigma_1 of
            Table 5.1) or "from_conflict" (that step to n_p).  Cases 1 and 3 decide from the actual
            distance (5.1), with no conflict step on the horizon: their rows hold over the whole
            horizon under every value.
        params: the rule's own parameters (a TOML table; the rule's validator checks them, and a rule
            registered without one, like "none", takes none).
        neighbours: whom an agent's rule knows of: "graph" (the thesis' reading: its consensus
            in-neighbours' messages) or "range" (every agent within `sensing_range` of it,
            whatever the graph; `mjdmc.control.multiagent.network`).  Consensus always uses the graph.
        sensing_range: [m] the range of "range" sensing (and of the separating rule's neighbours
            and obstacles), > 2 r_s.  The default, 12 m, senses every pair of the generated swarms
            before the separating rule needs its rows (docs/avoidance.md, "Range sensing").
    """

    method: str = setting("none", STRING, "the avoidance rule: \"none\", the thesis' \"case1\" .. \"case4\", "
                          "\"separating\" (ours) or a registered rule", rule="a registered rule")
    safety_radius: float = setting(0.75, NUMBER, "r_s; the pair safety distance is 2 r_s", unit="m", range="(0, inf)",
                                   magnitude=True)
    distance: float = setting(7.0, NUMBER, "r_a, the avoidance distance", unit="m", magnitude=True,
                              rule="> 2 r_s where a rule is on")
    directions: tuple[str, ...] | None = setting(None, STRINGS, "Case 2: the direction of each agent's bounds",
                                                 rule="one of \"x\", \"y\", \"z\" per agent (Case 2)")
    evasion: tuple[int, ...] | None = setting(None, INTEGERS, "Case 3: up (+1) or down (-1) per agent; Case 1 "
                                              "(ours): the same, where the thesis evades every agent down",
                                              rule="one of +1 / -1 per agent (Case 3; optional in Case 1)")
    rule: str = setting("shape", STRING, "Cases 2 and 4: a bound's side against the predicted motion (Table 5.1) "
                        "or against the other body (ours)", choices=SIDE_RULES)
    evasion_floor: float | None = setting(None, NUMBER, "Cases 1 and 3 (ours): z_max never below this altitude",
                                          unit="m", range="[0, inf)", magnitude=True)
    ground_row: bool = setting(False, BOOLEAN, "Case 1: with z_max (5.12) also the complementary z_min = 0")
    params: dict[str, Any] = setting(kind=TABLE, doc="the rule's own parameters (docs/avoidance.md, docs/extending.md)",
                                     rule="the rule's keys only; no NaN or infinity", default_factory=dict)
    neighbours: str = setting("graph", STRING, "whom the rule knows of: the consensus in-neighbours, or every agent "
                              "within sensing_range", choices=NEIGHBOURS)
    sensing_range: float = setting(12.0, NUMBER, "the range of \"range\" sensing and of the separating rule",
                                   unit="m", magnitude=True, rule="> 2 r_s")
    bound: str = setting("prediction", STRING, "a reading of (5.4)-(5.5): the rows bound the prediction, or the "
                         "moves' own effect", choices=BOUNDS)
    rows: str = setting("horizon", STRING, "Cases 2 and 4, a reading: the horizon steps that carry the rows",
                        choices=ROW_STEPS)

    @property
    def enabled(self) -> bool:
        return self.method != "none"

    def validate(self, n_agents: int) -> None:
        """Raise `ConfigError` (naming the dotted key) unless this configuration can fly n_agents."""
        if not isinstance(self.method, str):
            raise ConfigError(f"avoidance.method: expected a string, got {self.method!r}")
        check_fields(self, "avoidance")
        if not (np.isfinite(self.sensing_range) and self.sensing_range > 2 * self.safety_radius):
            raise ConfigError(f"avoidance.sensing_range: expected a number of metres > 2 r_s = "
                              f"{2 * self.safety_radius}, got {self.sensing_range}")
        if not self.enabled:
            check_no_params(self)
            return
        spec = avoidance_rule(self.method)
        if spec.validate is None:
            check_no_params(self)
        if not (np.isfinite(self.distance) and self.distance > 2 * self.safety_radius):
            raise ConfigError(f"avoidance.distance: expected r_a > 2 r_s = {2 * self.safety_radius}, "
                              f"got {self.distance}")
        if spec.validate is not None:
            spec.validate(self, n_agents)
