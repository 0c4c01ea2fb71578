# Set-up and common jobs. `make demo` and `make test` create .venv themselves.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench paper renders clean

# OpenSim wheels exist for some Python versions and platforms only; without one, tests/test_opensim.py skips
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	$(BIN)/python -m pip install -q -e '.[opensim]' || echo 'make: no opensim wheel for this Python; OpenSim tests will skip'
	$(BIN)/python -m mjgait.precompile
	touch $(STAMP)

demo: $(STAMP)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/python -m mjgait.run --crouch 22.5 --render renders/demo.mp4

test: $(STAMP)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python -m mjgait.bench --json -

paper: $(STAMP)
	$(BIN)/python -m mjgait.paper --out paper_out

renders: $(STAMP)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/python -m mjgait.viz.assets renders

clean:
	rm -rf $(VENV) build *.egg-info
