# Two entry points (see README): `make demo` and `make test`.
# Each creates .venv with the interpreter below and installs the package if needed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: demo test build validate clean bench

$(STAMP): pyproject.toml
	@$(PYTHON) -m venv $(VENV) || { echo "python3 -m venv failed; installing python3-venv"; \
	  apt-get update -q && apt-get install -y -q python3-venv && $(PYTHON) -m venv $(VENV); }
	@$(BIN)/python -c "import pathlib, sys, sysconfig; \
	  lib = pathlib.Path(sysconfig.get_config_var('LIBDIR') or '') / (sysconfig.get_config_var('INSTSONAME') or ''); \
	  sys.exit(0 if lib.is_file() else 1)" || { \
	  v=$$($(BIN)/python -c 'import sys; print("%d.%d" % sys.version_info[:2])'); \
	  echo "the FMUs' C wrapper needs the shared libpython$$v: installing libpython$$v"; \
	  apt-get update -q && apt-get install -y -q libpython$$v; }
	@$(BIN)/python -c "import pathlib, sys, sysconfig; \
	  sys.exit(0 if (pathlib.Path(sysconfig.get_paths()['include']) / 'Python.h').is_file() else 1)" || { \
	  v=$$($(BIN)/python -c 'import sys; print("%d.%d" % sys.version_info[:2])'); \
	  echo "the FMUs' C wrapper needs the Python headers (Python.h): installing libpython$$v-dev"; \
	  apt-get update -q && apt-get install -y -q libpython$$v-dev; }
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	@touch $(STAMP)

build: $(STAMP)
	$(BIN)/quadfmu build

validate: build
	$(BIN)/quadfmu validate

demo: build
	$(BIN)/quadfmu reproduce --out out/reproduce

test: build
	$(BIN)/quadfmu validate
	$(BIN)/mkdocs build --strict --quiet
	$(BIN)/python -m pytest -n 2 -q

# the whole co-simulation's benchmark (issue 8; not part of the tests): a table and benchmarks/results/latest.json
bench: build
	$(BIN)/python benchmarks/run.py

clean:
	rm -rf build out .pytest_cache
