# Two entry points (see README): `make demo` and `make test`.
# Each creates .venv with the interpreter below and installs the package if needed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: demo test build validate clean bench tools-build tools-test

# Optional tools, installed when missing (Debian's apt-get, as root; elsewhere a warning and the
# work goes on without them): the mingw-w64 cross compiler builds the native FMUs' Windows
# binaries (without it they list linux64 only, and `quadfmu build` says so); Wine runs them in
# tests/test_win64.py (without it that test skips, saying why).
MINGW_CC := x86_64-w64-mingw32-gcc
MINGW_PKG := gcc-mingw-w64-x86-64
WINE_PKG := wine wine64
# $(call install_missing,PACKAGES,WHAT): one apt-get update and install; a failure only warns
install_missing = { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 && \
	  echo "installing $(1) ($(2))" && apt-get update -q >/dev/null && \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $(1) >/dev/null; } || \
	  echo "warning: could not install $(1) (needs root and apt-get): no $(2)"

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

tools-build:
	@command -v $(MINGW_CC) >/dev/null 2>&1 || $(call install_missing,$(MINGW_PKG),Windows binaries)

tools-test:
	@pkgs=""; command -v $(MINGW_CC) >/dev/null 2>&1 || pkgs="$(MINGW_PKG)"; \
	  command -v wine >/dev/null 2>&1 || pkgs="$$pkgs $(WINE_PKG)"; \
	  [ -z "$$pkgs" ] || $(call install_missing,$$pkgs,Windows binaries or their test under Wine)

build: $(STAMP) tools-build
	$(BIN)/quadfmu build

validate: build
	$(BIN)/quadfmu validate

demo: build
	$(BIN)/quadfmu reproduce --out out/reproduce

test: tools-test build
	$(BIN)/quadfmu validate
	$(BIN)/mkdocs build --strict --quiet
	$(BIN)/python -m pytest -n 2 -q

# the whole co-simulation's benchmark (issue 8; not part of the tests): a table and benchmarks/results/latest.json
bench: build
	$(BIN)/python benchmarks/run.py

clean:
	rm -rf build out .pytest_cache
