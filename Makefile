# make run   sets up a virtual environment and runs the default scenario (scenarios/moving.yaml)
# make test  sets up the same environment and runs ruff and the test suite (what .ci/run calls)
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
SCENARIO ?= scenarios/moving.yaml

.PHONY: setup run test bench clean

$(STAMP): pyproject.toml
	@echo "setup 1/3: Mesa's EGL for off-screen video (Debian: libegl1 libegl-mesa0 libgl1-mesa-dri), if missing"
	@bash scripts/sysdeps.sh
	@echo "setup 2/3: a virtual environment in $(VENV)"
	@$(PYTHON) -m venv $(VENV)
	@$(BIN)/python -m pip install -q --upgrade pip
	@echo "setup 3/3: mtg_mujoco and what it needs (MuJoCo, numpy, scipy, matplotlib, imageio, gymnasium, pettingzoo, ...) and its tests' tools (pytest, ruff, hypothesis, rerun-sdk, skrl on JAX): about 2-3 min"
	@$(BIN)/python -m pip install -q -e '.[test]'
	@touch $@
	@echo "setup done: $(VENV)"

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
