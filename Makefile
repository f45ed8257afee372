# Two commands do everything on a fresh machine:
#   make run    - set up .venv, run the paper's fig6 scenario with both processes over MAVLink (logs/)
#   make test   - set up .venv, run the test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
SCENARIO ?= fig6
MODE     ?= lockstep

.PHONY: run test bench timing venv clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

run: $(STAMP)
	$(BIN)/hsv run --scenario $(SCENARIO) --mode $(MODE)

test: $(STAMP)
	$(BIN)/pytest -q

bench: $(STAMP)
	$(BIN)/hsv bench

timing: $(STAMP)
	$(BIN)/hsv timing --duration 60 --rate 1000

clean:
	rm -rf $(VENV) build *.egg-info
