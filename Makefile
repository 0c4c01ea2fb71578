# Set-up and common jobs. `make demo` and `make test` create .venv themselves.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# the runtime and the explorer only (what `make demo` needs); the full stamp implies it
RUNTIME := $(VENV)/.runtime

.PHONY: demo test docs bench paper renders clean

# --no-compile: pip would byte-compile all ~8000 modules of the dependencies (26 s on 2 cores);
# precompile --bytecode writes the .pyc of the ~1650 that mjgait's commands import (3 s)
$(RUNTIME): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q --no-compile -e '.[explore]'
	$(BIN)/python -m mjgait.cli.precompile --bytecode
	touch $(RUNTIME)

# OpenSim wheels exist for some Python versions and platforms only; without one, tests/test_opensim.py skips
$(STAMP): $(RUNTIME)
	$(BIN)/python -m pip install -q -e '.[test,docs]'
	$(BIN)/python -m pip install -q -e '.[opensim]' || echo 'make: no opensim wheel for this Python; OpenSim tests will skip'
	touch $(STAMP)

demo: $(RUNTIME)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/python -m mjgait.run --crouch 22.5 --render renders/demo.mp4

# the strict docs build first: a broken link, figure or API target fails the test run
test: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet --site-dir site
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/python -m pytest -q --durations=15

# the documentation site (docs/, mkdocs.yml) into site/
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir site

bench: $(STAMP)
	$(BIN)/python -m mjgait bench --json -

paper: $(STAMP)
	$(BIN)/python -m mjgait paper --out paper_out

renders: $(STAMP)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/python -m mjgait.viz.assets renders

clean:
	rm -rf $(VENV) build *.egg-info
