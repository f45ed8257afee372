# Two commands do everything on a fresh machine:
#   make run    - set up .venv, run the paper's fig6 scenario with both processes over MAVLink (logs/)
#   make test   - set up .venv, check the layering (import-linter), run the whole test suite
# For your own loop: make test-fast (no processes, no slow tests; about a minute).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
SCENARIO ?= fig6
MODE     ?= lockstep

.PHONY: run test test-fast lint bench timing venv clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	$(BIN)/pip install --quiet --no-deps MAVProxy==1.8.75   # headless: its vtk/opencv (map, camera) not needed
	touch $(STAMP)

venv: $(STAMP)

run: $(STAMP)
	$(BIN)/hsv run --scenario $(SCENARIO) --mode $(MODE)

lint: $(STAMP)
	$(BIN)/lint-imports

test: lint
	$(BIN)/pytest -q

test-fast: lint
	$(BIN)/pytest -q -m "not process and not slow"

bench: $(STAMP)
	$(BIN)/hsv bench

timing: $(STAMP)
	$(BIN)/hsv timing --duration 60 --rate 1000

clean:
	rm -rf $(VENV) build *.egg-info
