# Every target creates .venv from pyproject.toml when it is missing or stale, with what that target
# needs: the package alone (BASE), with the video extra for the demo (DEMO), with the test extra for the
# tests (STAMP: the tests' environment, everything they import).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
BASE := $(VENV)/.installed-base
DEMO := $(VENV)/.installed-video
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= disable

.PHONY: demo test test-slow check-wheel reproduce swarm-report swarm-report-short robustness bench bench-quick mutate mutate-sample clean

# the package and its dependencies; then the Numba kernels compiled into their cache (__pycache__ beside
# them): about 30 s of CPU once, so that no run pays it (BENCHMARKS.md, "Start-up")
$(BASE): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e .
	$(BIN)/python -c 'from mjdmc.control.dmc.coupled_assembly import warm_up; warm_up()'
	touch $(BASE)

$(DEMO): $(BASE)
	$(BIN)/python -m pip install --quiet -e '.[video]'
	touch $(DEMO)

$(STAMP): $(BASE)
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# the video needs EGL (or OSMesa): Debian's libegl1 libegl-mesa0 libgl1-mesa-dri (README, "Video");
# about 2 minutes of 200 s simulated on an idle machine, 5 under load (README)
demo: $(DEMO)
	tools/ensure_gl.sh
	$(BIN)/mjdmc run scenarios/thesis/case2.toml --out out/case2 --rerun out/case2.rrd --plots --video out/case2.mp4

# every thesis scenario; regenerates docs/reproduction.md (+ figures, metrics)
reproduce: $(BASE)
	$(BIN)/mjdmc reproduce --out out/reproduction --jobs 2 --doc docs/reproduction.md

# the grid of campaigns of tools/swarm_grid.toml; regenerates docs/swarm.md (+ figures); docs/campaigns.md
swarm-report: $(BASE)
	$(BIN)/mjdmc campaign-report tools/swarm_grid.toml --out out/swarm --doc docs/swarm.md

# the short grid (the separating rule, thesis geometries and N = 8, 16 swaps and boxes, 10 seeds, MuJoCo and the linear model)
swarm-report-short: $(BASE)
	$(BIN)/mjdmc campaign-report tools/swarm_grid_short.toml --out out/swarm_short --doc docs/swarm.md --jobs 2

# the robustness study (Case 2 under noise, delay, loss, wind, failed agents); regenerates docs/robustness.md (+ figures)
robustness: $(BASE)
	nice -n 10 $(BIN)/python tools/robustness.py --out out/robustness --doc docs/robustness.md --jobs 2

# every table of BENCHMARKS.md between its markers, and BENCHMARKS.json (installs the other QP solvers to
# compare): the closed loops, solvers and routes; the physics from 4 to 256 quads; what the outputs cost; the
# Rerun recordings (about an hour on two idle cores)
bench: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test,solvers,profile]'
	$(BIN)/mjdmc bench --json BENCHMARKS.json --markdown BENCHMARKS.md
	$(BIN)/python tools/bench_scene.py --markdown BENCHMARKS.md
	tools/ensure_gl.sh && $(BIN)/python tools/bench_outputs.py --markdown BENCHMARKS.md
	$(BIN)/python tools/bench_recording.py --markdown BENCHMARKS.md
	$(BIN)/python tools/bench_recording.py --agents 16 64 256 --markdown BENCHMARKS.md
	$(BIN)/python tools/bench_startup.py --markdown BENCHMARKS.md

bench-quick: $(STAMP)
	$(BIN)/mjdmc bench --quick

# the default suite on two processes (pytest-xdist; CI has 2 cores): `-n 0` runs it in one
test: $(STAMP)
	tools/ensure_gl.sh
	$(BIN)/python -m pytest -q -n 2

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

# mutation testing of every module of mjdmc/control, mjdmc/sim, mjdmc/plant, scenario.py, realism.py and
# apps/output.py ([tool.mutmut] in pyproject.toml), one process at a time and niced; incremental (mutants/
# keeps the results: delete it to start over); every mutant takes days: make mutate-sample; docs/testing.md
mutate: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test,mutate]'
	nice -n 15 $(BIN)/mutmut run --max-children 1
	$(BIN)/mutmut export-cicd-stats && cat mutants/mutmut-cicd-stats.json
	$(BIN)/mutmut results

# the score per module from a seeded, stratified sample (tools/mutate_sample.py: 1500 mutants, at least 12
# per module, seed 28, recorded in mutants/mutate_sample.json at the first run); resumable: run it again to
# go on (MUTATE_LIMIT=K tests at most K more mutants in this run, MUTATE_CHILDREN=2 two at once: mutmut's
# timeouts are CPU-time limits, so a loaded machine slows the run but times no mutant out); docs/testing.md
MUTATE_LIMIT ?=
MUTATE_CHILDREN ?= 1
mutate-sample: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test,mutate]'
	test -d mutants || nice -n 15 $(BIN)/mutmut run --max-children 1 nomatch || true
	nice -n 15 $(BIN)/python tools/mutate_sample.py run --children $(MUTATE_CHILDREN) $(if $(MUTATE_LIMIT),--limit $(MUTATE_LIMIT))
	$(BIN)/python tools/mutate_sample.py report

# a non-editable wheel in a fresh venv flies thesis/case2 from outside the checkout
check-wheel:
	PYTHON=$(PYTHON) tools/check_wheel.sh

clean:
	rm -rf $(VENV) out .pytest_cache mutants
