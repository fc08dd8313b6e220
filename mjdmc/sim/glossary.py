"""What every key of a run's `metrics.json` means, with its unit: the source of docs/metrics.md.

    .venv/bin/python -m mjdmc.sim.glossary > docs/metrics.md

`METRICS` holds the keys `mjdmc.run.simulate` writes (`mjdmc.sim.metrics.summarise`, the run, and
`mjdmc.realism`), `ENV_METRICS` those the environments add (`mjdmc.envs.parallel.MjdmcParallelEnv.metrics`),
`RENAMED` the keys of files written by earlier versions.  A test keeps all three true: every key a
run writes is described here, and docs/metrics.md is this module's output.
"""

from __future__ import annotations

#: key: (unit, meaning); a nested table's fields are described with it
METRICS: dict[str, tuple[str, str]] = {
    "scenario": ("-", "the scenario's `name`"),
    "plant": ("-", "what flew it: `mujoco`, the thesis' `linear` or `nonlinear` model, or another registered plant "
                   "(docs/plant.md)"),
    "n_agents": ("-", "agents in the team"),
    "duration_s": ("s", "simulated time flown (whole control periods)"),
    "consensus_tolerance_m": ("m", "the formation error under which the formation counts as formed (0.05)"),
    "consensus_time_s": ("s", "the first control instant after which the formation error stays within the "
                              "tolerance to the end; null: never (`mjdmc.sim.metrics`)"),
    "min_pair_distance_m": ("m", "the closest approach of any two agents' centres, at the physics rate; null "
                                 "with one agent"),
    "min_pair": ("-", "the agents of that pair, 1-based `[i, j]` (its label is `Qi-j`)"),
    "min_pair_time_s": ("s", "when that pair was closest"),
    "pair_min_distance_m": ("m", "per pair `Qi-j` (`mjdmc.sim.distances.pair_label`), its closest approach"),
    "pair_min_time_s": ("s", "per pair `Qi-j`, when it was closest"),
    "safety_violation_s": ("s", "time during which some pair was closer than 2 r_s (physics rate)"),
    "min_obstacle_clearance_m": ("m", "the least distance from an agent's centre to an obstacle's surface; null "
                                      "without obstacles"),
    "obstacle_violation_s": ("s", "time during which some agent was closer than r_s to an obstacle's surface"),
    "min_altitude_m": ("m", "the lowest altitude of any agent (0: standing on the ground)"),
    "quad_contacts": ("physics steps", "steps with a MuJoCo contact between two quads"),
    "obstacle_contacts": ("physics steps", "steps with a MuJoCo contact between a quad and an obstacle"),
    "max_abs_roll_rad": ("rad", "the largest |roll| of any agent at a control sample"),
    "max_abs_pitch_rad": ("rad", "the largest |pitch| of any agent at a control sample"),
    "flipped_agents": ("-", "1-based agents whose |roll| or |pitch| exceeded pi/2 (turned upside down)"),
    "last_constraint_active_s": ("s", "the last control instant at which some agent had an active output "
                                      "constraint; null: never"),
    "final_formation_error_m": ("m", "the formation error at the end (a campaign's run is completed below 0.1 m)"),
    "time_to_goal_s": ("s", "the first control instant after which the formation error stays below the completion "
                            "tolerance (0.1 m) to the end; null: never"),
    "path_ratio": ("-", "the median over agents of the path flown (control-rate samples) over the straight line "
                        "from its start to its end; agents ending within 1 m of their start left out (null: all)"),
    "final_yaw_rad": ("rad", "each agent's yaw at the end"),
    "half_altitude_time_s": ("s", "per agent, the first control instant above half its slot's altitude; null: "
                                  "never (Case 1's narrative, `mjdmc.apps.thesis_items`)"),
    "max_abs_input": ("rad/s^2, N", "per axis x, y, z, psi, the largest |axis command| (u_x, u_y, u_psi in "
                                    "rad/s^2, u_z in N)"),
    "softened_problems": ("problems", "move problems whose output constraints were infeasible and were relaxed "
                                      "by the least uniform relaxation (solver status `softened`); null: the "
                                      "controller does not count them"),
    "constrained_problems": ("problems", "move problems that carried output rows (avoidance or tilt); null: the "
                                         "controller does not count them"),
    "softened_share": ("-", "`softened_problems` / `constrained_problems`: the share of constrained problems that "
                            "were infeasible (the thesis reports none); null: no constrained problem"),
    "qp_failures": ("problems", "move problems in which a solve failed (a QP, or the Newton system), the last "
                                "feasible iterate kept: status `inexact`, or softened problems that failed so; "
                                "null: the controller does not count them"),
    "deadlocks": ("-", "deadlocks the avoidance rule detected and broke (the separating rule); null: the rule "
                       "detects none"),
    "saturated_rotor_commands": ("commands", "rotor force requests outside [0, f_max], clipped by the mixer"),
    "solve_time_ms": ("ms", "per axis x, y, z, psi: `mean`, `p50`, `p99` of the computation time per agent and "
                            "control step; null: not reported"),
    "wall_time_s": ("s", "wall time of the simulation (measured: differs between two runs)"),
    "realtime_factor": ("-", "simulated seconds per wall second"),
    "controller": ("-", "the team controller (`dmc`, or a registered one; `env` in the environments)"),
    "seed": ("-", "the scenario's seed"),
    "method_defaults": ("-", "each setting the avoidance rule brought where the scenario wrote none, by its "
                             "dotted key (`--set` names), with its value; empty: none "
                             "(docs/avoidance.md, \"What the method sets\")"),
    "completion": ("m, m/s, s", "the agents off their slots at the end (`agents_off_slot`), counted per verdict "
                                "(`near`, `approaching`, `stuck`, `circling`), and per agent (`agents`): "
                                "`agent`, `verdict`, `slot_error_m` (at the end), `slot_error_before_m` (`window_s` before), "
                                "`mean_speed_mps`, `nearest_agent`, `nearest_agent_m`, `nearest_obstacle`, "
                                "`nearest_obstacle_m` (null for a lone agent, resp. without obstacles; "
                                "`mjdmc.sim.metrics.completion_report`)"),
    "start_jitter_m": ("m", "standard deviation of the seeded x-y start offsets (0: the file's starts)"),
    "estimation_error": ("m, m/s, rad", "with `[sensing]`: `position_rms_m`, `position_max_m`, "
                                        "`velocity_rms_mps`, `velocity_max_mps`, `attitude_rms_rad`, "
                                        "`attitude_max_rad` of the estimate against the plant; 0 without"),
    "messages": ("-", "the radio: `sent`, `delivered`, `lost`, `out_of_range`, `silenced` (messages), `age_mean_s`, "
                      "`age_max_s` [s], `edge_steps_without_message`; `range_sensed`, the same for the range "
                      "sensing's channel; null: the controller sends none"),
    "faults": ("-", "each `[[faults]]` entry: `agent`, `time_s`, `kind`, `applied` (its time came within the run)"),
    "ground_contacts": ("physics steps", "steps with a quad touching the ground after a fault"),
    "fallen_agents": ("-", "1-based agents that fell to the ground after a fault"),
    "largest_downwash_n": ("N", "the largest downwash force on an agent; null with `physics.downwash` off"),
    "flying": ("m, s, pairs", "`min_pair_distance_m`, `safety_violation_s`, `obstacle_violation_s` among the "
                              "agents still flying (an agent with a `motor_out` fault is left out from its fault "
                              "on), and `quad_contacts`, `obstacle_contacts`: the quad pairs and agent-sphere "
                              "pairs whose first MuJoCo contact came while their agents still flew"),
    "safe_among_flying": ("-", "no violation and no contact among the agents still flying (a campaign's *safe*)"),
}

#: what the environments' `metrics()` adds (`controller` is "env" there)
ENV_METRICS: dict[str, tuple[str, str]] = {
    "action": ("-", "the caller agents' action kind, `axis` or `rotor`"),
    "dmc_agents": ("-", "the agents flown by our DMC (`q2`, ...)"),
    "caller_agents": ("-", "the agents left to the caller"),
}

#: a key of the metrics files of earlier versions: what it holds, under its name in these
RENAMED: dict[str, str] = {
    "qp_failures": "in a file without a `softened_problems` key, `qp_failures` counts the softened problems: it is "
                   "that file's `softened_problems`",
    "qp_inexact": "in such a file, the QPs the solver failed on: that file's `qp_failures`",
}


def markdown() -> str:
    """docs/metrics.md."""
    lines = ["# Metrics: what `metrics.json` holds", "",
             "Generated from `mjdmc/sim/glossary.py` (`.venv/bin/python -m mjdmc.sim.glossary > docs/metrics.md`; a "
             "test keeps the two equal, and every key a run writes described). Distances and times at the physics "
             "rate unless said; agents are numbered from 1, pairs labelled `Qi-j`, an agent and an obstacle "
             "`Qi-Oo` (docs/cli.md). `mjdmc campaign` adds per run `safe`, `completed`, `not_completed`, "
             "`max_tilt_rad` and `solve_ms_per_agent_step` (docs/campaigns.md).", "",
             "| key | unit | meaning |", "|---|---|---|"]
    lines += [f"| `{key}` | {unit} | {text} |" for key, (unit, text) in METRICS.items()]
    lines += ["", "## Added by the environments (`env.metrics()`, docs/envs.md)", "", "| key | unit | meaning |",
              "|---|---|---|"]
    lines += [f"| `{key}` | {unit} | {text} |" for key, (unit, text) in ENV_METRICS.items()]
    lines += ["", "## Files written by earlier versions", ""]
    lines += [f"- `{key}`: {text}." for key, text in RENAMED.items()]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(markdown(), end="")
