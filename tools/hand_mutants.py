"""Hand-written mutants that look like real bugs, and the tests that must kill them (docs/testing.md).

    .venv/bin/python tools/hand_mutants.py [NAME ...]            # each mutant against its guard
    .venv/bin/python tools/hand_mutants.py --missed-by [NAME ...]  # each against the files that missed it

Each mutant replaces one snippet of one file, runs pytest (one process, `-x`) and restores the file
(also on an interruption).  Against its guard, KILLED is the verdict wanted; with `--missed-by` the
mutant is run against the default-suite files that test the code it changes and that passed on it
before its guard was written (SURVIVED there is what the table records).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutant:
    """`snippet` of `file` replaced by `replacement`; `guard` the pytest arguments of the tests that
    kill it; `missed_by` the test files that it passed (none for a mutant of the test code: the old check)."""

    name: str
    file: str
    snippet: str
    replacement: str
    guard: tuple[str, ...]
    missed_by: tuple[str, ...] = ()


def _kalman(name: str, snippet: str, replacement: str) -> Mutant:
    """A mutant of the Kalman estimator, which its textbook twin kills and test_realism.py's RMS bounds missed."""
    return Mutant(name, "mjdmc/control/estimation.py", snippet, replacement, ("tests/test_estimator_reference.py",),
                  ("tests/test_realism.py",))


MUTANTS = [
    Mutant("free-off-by-one", "mjdmc/control/dmc/prediction.py",
           "return self.values[agents, :, 1:]", "return self.values[agents, :, :-1]",
           ("tests/test_dmc_reference.py", "-k", "textbook"),
           ("tests/test_dmc_core.py", "tests/test_readings.py")),
    Mutant("shift-before-apply", "mjdmc/control/dmc/agents.py",
           "            self.predictions.apply(agents, moves)  # (4.13)\n            self.predictions.shift(agents)\n",
           "            self.predictions.shift(agents)\n            self.predictions.apply(agents, moves)  # (4.13)\n",
           ("tests/test_dmc_reference.py", "-k", "textbook"),
           ("tests/test_dmc_core.py", "tests/test_readings.py")),
    Mutant("root-start-by-batch-index", "mjdmc/control/multiagent/team.py",
           "= self.start[np.ix_(agents[roots], [0, 1, 3])]", "= self.start[np.ix_(roots, [0, 1, 3])]",
           ("tests/test_dmc_reference.py", "-k", "root"),
           ("tests/test_dmc_core.py",
            "tests/test_dmc_flight.py::test_spanning_tree_root_holds_and_the_others_form_the_ring_around_it")),
    Mutant("barrier-gradient-without-mu", "mjdmc/control/optimization/kernel.py",
           "grad = matvec(H, x) + c + mu * (inv_up - inv_low)", "grad = matvec(H, x) + c + (inv_up - inv_low)",
           ("tests/test_barrier_weight.py",),
           ("tests/test_dmc_core.py", "tests/test_compiled_kernel.py", "tests/test_kernel_guesses.py")),
    Mutant("barrier-hessian-without-mu", "mjdmc/control/optimization/kernel.py",
           "add_to_diagonal(hess, mu * (inv_up * inv_up + inv_low * inv_low))",
           "add_to_diagonal(hess, inv_up * inv_up + inv_low * inv_low)",
           ("tests/test_barrier_weight.py",),
           ("tests/test_dmc_core.py", "tests/test_compiled_kernel.py", "tests/test_kernel_guesses.py")),
    Mutant("barrier-line-search-without-mu", "mjdmc/control/optimization/kernel.py",
           "row_sum(c * z) - mu * row_sum(", "row_sum(c * z) - row_sum(",
           ("tests/test_barrier_weight.py",),
           ("tests/test_dmc_core.py", "tests/test_compiled_kernel.py", "tests/test_kernel_guesses.py")),
    Mutant("compiled-hessian-without-mu", "mjdmc/control/optimization/compiled.py",
           "hess[i, i] += mu * (inv_up * inv_up + inv_low * inv_low)",
           "hess[i, i] += inv_up * inv_up + inv_low * inv_low",
           ("tests/test_barrier_weight.py",), ("tests/test_compiled_kernel.py",)),
    Mutant("plan-in-input-units", "mjdmc/control/dmc/agents.py",
           "G = self.design.G_decision  # the planned moves", "G = self.design.G  # the planned moves",
           ("tests/test_dmc_reference.py", "-k", "textbook"),
           ("tests/test_dmc_core.py", "tests/test_readings.py", "tests/test_separating.py",
            "tests/test_separating_geometry.py")),
    Mutant("separating-first-neighbour-only", "mjdmc/control/avoidance/separating.py",
           "        e = np.flatnonzero(near)\n",
           "        e = np.flatnonzero(near)[np.unique(inbox.receiver[near], return_index=True)[1]]\n",
           ("tests/test_separating_neighbours.py",),
           ("tests/test_separating.py", "tests/test_separating_geometry.py", "tests/test_avoidance_rules.py")),
    Mutant("monitor-pair-from-the-last-sample", "mjdmc/sim/distances.py",
           "                k = int(pair[s])\n", "                k = int(pair[-1])\n",
           ("tests/test_monitors.py", "-k", "distance or closest"), ("tests/test_fast_path.py", "-k", "monitor")),
    Mutant("monitor-violation-per-pair", "mjdmc/sim/distances.py",
           "np.count_nonzero(closest < self.safety_distance)", "np.count_nonzero(d < self.safety_distance)",
           ("tests/test_monitors.py", "-k", "distance or closest"), ("tests/test_fast_path.py", "-k", "monitor")),
    Mutant("ground-contact-before-flying", "mjdmc/sim/contacts.py",
           "landed = [int(i) for i in on_ground if i >= 0 and self._flown[i]]",
           "landed = [int(i) for i in on_ground if i >= 0]",
           ("tests/test_monitors.py", "-k", "ground"), ("tests/test_contacts.py", "tests/test_realism.py")),
    Mutant("flown-frozen-after-the-first-flyer", "mjdmc/sim/contacts.py",
           "self._all_flown = bool(self._flown.all())", "self._all_flown = bool(self._flown.any())",
           ("tests/test_monitors.py", "-k", "ground"), ("tests/test_contacts.py", "tests/test_realism.py")),
    _kalman("kalman-position-variance-unsquared", "self.r_position = max(noise.position ** 2, VARIANCE_FLOOR)",
            "self.r_position = max(noise.position, VARIANCE_FLOOR)"),
    _kalman("kalman-input-not-averaged", "a = 0.5 * (self._accel + accel)", "a = accel"),
    _kalman("kalman-tilt-noise-on-z", "self.q = np.array([base + tilt, base + tilt, base])",
            "self.q = np.array([base + tilt] * 3)"),
    _kalman("kalman-attitude-innovation-unwrapped", "gain * wrap_angle(readings.attitude - self.eta)",
            "gain * (readings.attitude - self.eta)"),
    _kalman("kalman-attitude-noise-per-second", "ATTITUDE_MODEL_NOISE ** 2) * self.dt ** 2",
            "ATTITUDE_MODEL_NOISE ** 2) * self.dt"),
    Mutant("meeting-rows-last-wins", "mjdmc/control/dmc/problems.py",
           "lo[i, a, steps] = np.maximum(lo[i, a, steps], low[r])", "lo[i, a, steps] = low[r]",
           ("tests/test_problem_rows.py",), ("tests/test_avoidance_rules.py", "tests/test_tilt_rows.py")),
    Mutant("meeting-whole-rows-last-wins", "mjdmc/control/dmc/problems.py",
           "np.minimum.at(hi_c, (rows.agent[whole], axis[whole]), high[whole])",
           "hi_c[rows.agent[whole], axis[whole]] = high[whole]",
           ("tests/test_problem_rows.py",), ("tests/test_avoidance_rules.py", "tests/test_tilt_rows.py")),
    Mutant("deadlock-turn-leaves-vertical-planes", "mjdmc/control/avoidance/separating.py",
           "    tipped = 0.1 * z * z  # a = (tipped, 0, 1)\n", "    tipped = 0.0 * z * z  # a = (tipped, 0, 1)\n",
           ("tests/test_separating.py", "tests/test_separating_geometry.py", "-k", "above or whole_angle"),
           ("tests/test_separating_neighbours.py", "tests/test_avoidance_rules.py")),
    Mutant("bvc-late-position-against-its-own-now", "mjdmc/control/avoidance/baselines/bvc.py",
           "        mine[late] = self.own.values[slot, knowledge.agents[inbox.receiver[late]]]", "        pass",
           ("tests/test_baselines.py", "-k", "late"), ("tests/test_arena.py",)),
    Mutant("stamped-history-takes-a-stale-slot", "mjdmc/control/avoidance/stamped.py",
           "        kept = self.period[slot, agent[late]] == sent\n", "        kept = self.period[slot, agent[late]] >= 0\n",
           ("tests/test_baselines.py", "-k", "stale"), ("tests/test_arena.py",)),
    Mutant("bvc-moving-sphere-where-it-is-now", "mjdmc/control/avoidance/baselines/bvc.py",
           "predicted = center[:, None, :] + velocity[:, None, :] * self.ahead[None, :, None]",
           "predicted = center[:, None, :] + 0.0 * velocity[:, None, :] * self.ahead[None, :, None]",
           ("tests/test_baselines.py", "-k", "moving"), ("tests/test_arena.py",)),
    Mutant("softened-qp-failure-uncounted", "mjdmc/control/optimization/kernel.py",
           "                            out.failed[p] = True\n", "",
           ("tests/test_kernel_guesses.py", "-k", "softened_problem_whose"),
           ("tests/test_compiled_kernel.py", "tests/test_metrics.py")),
    Mutant("xfail-accepts-a-subset", "tests/test_avoidance_flight.py",
           "    if expected and failed != expected:\n",
           "    if expected and failed - expected:\n",
           ("tests/test_avoidance_flight.py::test_an_expected_failure_needs_exactly_its_checks_to_fail",)),
]


def _pytest(args: tuple[str, ...]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-n", "0", "-p", "no:cacheprovider", *args],
                          capture_output=True, text=True, cwd=ROOT)


def run_mutant(file: str, snippet: str, replacement: str, args: tuple[str, ...]) -> tuple[bool, str]:
    """(killed, pytest's last line) of the mutant run against `pytest args`."""
    path = ROOT / file
    original = path.read_text()
    if original.count(snippet) != 1:
        return False, f"the snippet is not in {file} exactly once: update this mutant"
    path.write_text(original.replace(snippet, replacement))
    try:
        run = _pytest(args)
    finally:
        path.write_text(original)
    lines = run.stdout.strip().splitlines()
    return run.returncode != 0, lines[-1][:100] if lines else run.stderr.strip()[-100:]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="mutants to run (default: all)")
    parser.add_argument("--missed-by", action="store_true", help="run against the files that missed the mutant")
    args = parser.parse_args(argv)
    unknown = set(args.names) - {m.name for m in MUTANTS}
    if unknown:
        parser.error(f"unknown mutants: {sorted(unknown)}")
    wrong = 0
    for m in MUTANTS:
        if args.names and m.name not in args.names:
            continue
        tests = m.missed_by if args.missed_by else m.guard
        if not tests:  # a mutant of the test code itself: nothing else to run it against
            continue
        killed, last = run_mutant(m.file, m.snippet, m.replacement, tests)
        wrong += killed == args.missed_by
        print(f"{m.name:28s} {'KILLED' if killed else 'SURVIVED':8s} {last}", flush=True)
    return 1 if wrong else 0


if __name__ == "__main__":
    sys.exit(main())
