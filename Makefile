# make run   sets up a virtual environment and runs the default scenario (scenarios/moving.yaml)
# make test  sets up the same environment and runs ruff and the test suite (what .ci/run calls)
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
SCENARIO ?= scenarios/moving.yaml

.PHONY: setup run test bench clean

$(STAMP): pyproject.toml
	bash scripts/sysdeps.sh
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@

setup: $(STAMP)

run: $(STAMP)
	MUJOCO_GL=egl $(BIN)/python -m mtg_mujoco.run $(SCENARIO)

test: $(STAMP)
	$(BIN)/ruff check .
	MUJOCO_GL=egl $(BIN)/python -m pytest -q -n 2

bench: $(STAMP)
	MUJOCO_GL=egl $(BIN)/python benchmarks/bench.py

clean:
	rm -rf $(VENV) runs .pytest_cache .ruff_cache *.egg-info
