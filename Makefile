# Quick start: `make demo` (sets up .venv if needed, then runs the main experiment)
# and `make test` (the whole suite; .ci/run calls it).

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
BENCHMARKS := $(wildcard benchmarks/*.py)

.PHONY: venv demo test bench clean distclean

venv: $(STAMP)

# Re-install only when the install script changes. setuptools >= 70.1 builds wheels
# without the separate `wheel` package; colcon-core requires setuptools < 80.
$(STAMP): setup.py
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip 'setuptools>=70.1,<80'
	$(BIN)/python -m pip install -e '.[test]'
	touch $@

demo: venv
	$(BIN)/lwa4 experiment --out out/experiment

test: venv
	$(BIN)/python -m pytest -q test

bench: venv
	@if [ -z "$(BENCHMARKS)" ]; then echo "no benchmarks/*.py yet"; fi
	@set -e; for script in $(BENCHMARKS); do \
		echo "== $$script"; $(BIN)/python $$script; \
	done

clean:
	rm -rf build install log out .pytest_cache .hypothesis *.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)
