# Quick start: `make demo` (sets up .venv if needed, then runs the whole system: nodes over
# DDS, recorded and analysed) and `make test` (the whole suite; .ci/run calls it).

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# every benchmark script but results.py, the writer they share
BENCHMARKS := $(filter-out benchmarks/results.py,$(wildcard benchmarks/*.py))

.PHONY: venv demo experiment test test-under-load test-py312 bench clean distclean

venv: $(STAMP)

# Re-install only when the install script changes. setuptools >= 70.1 builds wheels
# without the separate `wheel` package; colcon-core requires setuptools < 80. pip's output
# goes to $(INSTALL_LOG) (its tail is shown if it fails). The warm-up compiles the numba
# kernels once (tens of seconds, announced), so later processes load them.
INSTALL_LOG := $(VENV)/install.log
$(STAMP): setup.py
	@echo "installing into $(VENV) (pip's output: $(INSTALL_LOG)) …"
	@mkdir -p $(VENV) && : > $(INSTALL_LOG); \
	{ { test -x $(BIN)/python || $(PYTHON) -m venv $(VENV); } \
	  && $(BIN)/python -m pip install --upgrade pip 'setuptools>=70.1,<80' \
	  && $(BIN)/python -m pip install -e '.[test,validation,robots]'; } >> $(INSTALL_LOG) 2>&1 \
	|| { echo "installing failed; the end of $(INSTALL_LOG):"; tail -n 25 $(INSTALL_LOG); exit 1; }
	@$(BIN)/python -m lwa4_posture_control.core.offline.warmup
	@touch $@

demo: venv
	@$(BIN)/lwa4 demo

experiment: venv
	$(BIN)/lwa4 experiment --out out/experiment

# Two pytest-xdist workers (the machine's two cores): the suite's tests wait on processes and
# DDS much of the time. test/conftest.py keeps a file's tests, and the folders whose session
# fixtures are costly, in one worker. TEST_WORKERS=0 runs it in one process.
TEST_WORKERS ?= 2
TEST_SUITE := $(BIN)/python -m pytest -q test $(if $(filter 0,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadgroup)

test: venv
	$(TEST_SUITE)

# The same suite with a CPU hog of one busy process per core (`nproc`), as CI machines and a
# shared 2-core box are: the hog runs in its own session/process group and is always killed
# (trap on exit, Ctrl-C, TERM); the suite's exit code is the target's.
test-under-load: venv
	@setsid sh -c 'for i in $$(seq $$(nproc)); do sh -c "while :; do :; done" & done; wait' \
	  >/dev/null 2>&1 & hog=$$!; \
	trap 'kill -TERM -'$$hog' 2>/dev/null' EXIT; trap 'exit 130' INT TERM; \
	echo "test-under-load: $$(nproc) busy process(es) in process group $$hog"; \
	$(TEST_SUITE); code=$$?; echo "test-under-load: suite exit code $$code"; exit $$code

# The core suite once more under Python 3.12 (Ubuntu 24.04's, Jazzy's), when one is found.
PY312 ?= $(shell for c in python3.12 $$HOME/.pyenv/versions/3.12*/bin/python3.12; do \
	  $$c -c "" 2>/dev/null && { command -v $$c || echo $$c; } && break; done)
VENV312 := .venv312
test-py312:
	@if [ -z "$(PY312)" ]; then echo "test-py312: no python3.12 found, skipped"; exit 0; fi; \
	set -e; test -x $(VENV312)/bin/python || $(PY312) -m venv $(VENV312); \
	$(VENV312)/bin/python -m pip install -q --upgrade pip 'setuptools>=70.1,<80'; \
	$(VENV312)/bin/python -m pip install -q -e '.[test,validation]'; \
	$(VENV312)/bin/python -m lwa4_posture_control.core.offline.warmup; \
	$(VENV312)/bin/python -m pytest -q -p no:cacheprovider test/core test/test_urdf.py test/test_resources.py

bench: venv
	@if [ -z "$(BENCHMARKS)" ]; then echo "no benchmarks/*.py yet"; fi
	@set -e; for script in $(BENCHMARKS); do \
		echo "== $$script"; $(BIN)/python $$script; \
	done

clean:
	rm -rf build install log out .pytest_cache .hypothesis *.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV) $(VENV312)
