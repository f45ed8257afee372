# Two commands do everything on a fresh machine:
#   make run    - set up .venv, run the paper's fig6 scenario with both processes over MAVLink (logs/)
#   make test   - set up .venv, check the layering (import-linter), run the whole test suite
# For your own loop: make test-fast (no processes, no slow tests; about a minute).
#   make acceptance - the acceptance figures that need minutes of real time or many runs (not in CI)
#   make test-under-load - make test while another process keeps one core busy (the suite is a gate
#                          only if it passes on a busy machine); prints the wall time
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
SCENARIO ?= fig6
# e.g. make test-under-load PYTEST_ARGS=tests/fcs/law: a quick check of the target itself
PYTEST_ARGS ?=
MODE     ?= lockstep

.PHONY: run test acceptance test-fast test-under-load lint bench timing venv bytecode kernels clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	$(BIN)/pip install --quiet --no-deps MAVProxy==1.8.75   # headless: its vtk/opencv (map, camera) not needed
	$(BIN)/hsv kernels
	touch $(STAMP)

venv: $(STAMP)

# The law's and the plant's numba kernels compiled ahead (docs/kernels.md): about a minute after the
# kernels' sources change, a second from the cache otherwise; no process compiles at start-up.
kernels: $(STAMP)
	@$(BIN)/hsv kernels

# The project's own bytecode, compiled ahead (only what changed): every process of a run imports it,
# and without it a process start compiles about 10,000 lines (0.1-0.5 s, more on a busy machine;
# PYTHONDONTWRITEBYTECODE stops Python from caching it by itself).
bytecode: $(STAMP)
	@$(BIN)/python -m compileall -q -j 0 fcs sim_bridge > /dev/null

run: bytecode kernels
	$(BIN)/hsv run --scenario $(SCENARIO) --mode $(MODE)

lint: $(STAMP)
	$(BIN)/lint-imports

# Two passes: the tests that start no process on every core (pytest-xdist: they share nothing and time
# nothing), then those that start processes one at a time (real time: they must not load each other).
# Exit code 5 is "no test selected" (a PYTEST_ARGS that names only the other kind).
test: lint bytecode kernels
	@$(BIN)/pytest -q -n auto -m "not process and not acceptance" $(PYTEST_ARGS); rc=$$?; \
	  [ $$rc -eq 0 ] || [ $$rc -eq 5 ] || exit $$rc; \
	  $(BIN)/pytest -q --durations=15 -m "process and not acceptance" $(PYTEST_ARGS); rc=$$?; \
	  [ $$rc -eq 0 ] || [ $$rc -eq 5 ] || exit $$rc

# The acceptance figures that need minutes of real time or many runs (not in CI; see README, Tests).
acceptance: lint bytecode kernels
	$(BIN)/pytest -q --durations=30 -m acceptance $(PYTEST_ARGS)

test-fast: lint bytecode kernels
	$(BIN)/pytest -q -n auto -m "not process and not slow and not acceptance"

# `make test` with a busy loop on one core, stopped whatever happens (trap), and the wall time.
test-under-load: $(STAMP)
	@$(PYTHON) -c 'while True: pass' & busy=$$!; trap 'kill $$busy 2>/dev/null' EXIT INT TERM; \
	start=$$(date +%s); echo "test-under-load: busy loop pid $$busy keeps one core busy"; \
	$(MAKE) --no-print-directory test; rc=$$?; \
	echo "test-under-load: make test exited $$rc after $$(( $$(date +%s) - start )) s with one core busy"; \
	exit $$rc

bench: bytecode kernels
	$(BIN)/hsv bench

timing: bytecode kernels
	$(BIN)/hsv timing --duration 60 --rate 1000

clean:
	rm -rf $(VENV) build *.egg-info
