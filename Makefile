# SPDX-License-Identifier: Apache-2.0
# kinodyn workspace. `make demo` and `make test` do all the set-up on a fresh machine:
# a .venv/ with the pinned dependencies, then `colcon build` into install/.
SHELL := /bin/bash
.SHELLFLAGS := -e -o pipefail -c
.DEFAULT_GOAL := help

PYTHON ?= python3
VENV := .venv
DEPS_STAMP := $(VENV)/.kinodyn-deps
BUILD_STAMP := install/.kinodyn-build
SOURCES := $(shell find src -type f -not -name '*.pyc' -not -path '*/__pycache__/*' -not -path 'src/kinodyn/test/*') $(wildcard config/*.yaml config/*.xml) colcon.meta
# Run a command inside the workspace environment (venv + built workspace).
IN_ENV := . tools/env.sh &&
# Hard bounds: a process stuck in rclpy's C++ can ignore SIGTERM.
TEST_TIMEOUT ?= 900
# test, demo and bench run tagged: afterwards tools/run_tagged.py stops the processes that carry
# this run's KINODYN_RUN_TAG in their environment (node processes it left behind, in their own
# sessions) and nothing else, so nodes a user started with `make run` are never touched.
RUN_TAGGED := python tools/run_tagged.py

.PHONY: help venv build test demo run run-sim bench soak clean distclean

help:
	@echo 'make demo   set up, build, and run the sample IK queries and dynamics trajectory'
	@echo 'make test   set up, build, and run the whole test suite'
	@echo 'make run    start rrp_ik and ppr_dynamics on config/*.yaml in the foreground (Ctrl-C stops)'
	@echo 'make run-sim  the same plus the PPR simulator ppr_sim feeding ppr_dynamics'
	@echo 'make bench  run the benchmarks in bench/ (see BENCHMARKS.md)'
	@echo 'make soak   10 minutes of 1 kHz joint states and service calls (SOAK_MINUTES=N)'
	@echo 'make clean  remove build/, install/, log/ (make distclean also removes .venv/)'

venv: $(DEPS_STAMP)
$(DEPS_STAMP): requirements.txt requirements-test.txt requirements-nodeps.txt constraints.txt tools/repair_wheel_cmake.py
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --disable-pip-version-check \
	    -c constraints.txt -r requirements.txt -r requirements-test.txt
	$(VENV)/bin/python -m pip install --quiet --disable-pip-version-check --no-deps \
	    -c constraints.txt -r requirements-nodeps.txt
	$(VENV)/bin/python tools/repair_wheel_cmake.py
	touch $@

build: $(BUILD_STAMP)
$(BUILD_STAMP): $(DEPS_STAMP) $(SOURCES)
	$(IN_ENV) colcon build --event-handlers console_direct- summary+
	touch $@

test: $(BUILD_STAMP)
	@$(IN_ENV) $(RUN_TAGGED) timeout -s KILL $(TEST_TIMEOUT) python -m pytest -n 2 --dist loadfile

demo: $(BUILD_STAMP)
	@$(IN_ENV) $(RUN_TAGGED) timeout -s KILL 120 python -m kinodyn.tools.demo --ik-config config/rrp_ik.yaml --dynamics-config config/ppr_dynamics.yaml

run: $(BUILD_STAMP)
	$(IN_ENV) tools/run_nodes.sh

run-sim: $(BUILD_STAMP)
	$(IN_ENV) tools/run_nodes.sh --sim

# Benchmarks measure the installed package; do not run them beside make test or make demo
# (they would measure each other's load).
bench: $(BUILD_STAMP)
	$(IN_ENV) $(RUN_TAGGED) timeout -s KILL 1200 python bench/run.py $(BENCH_ARGS)

SOAK_MINUTES ?= 10
soak: $(BUILD_STAMP)
	$(IN_ENV) $(RUN_TAGGED) timeout -s KILL $$(python -c "print(int($(SOAK_MINUTES) * 60 + 300))") \
	    python bench/soak.py --minutes $(SOAK_MINUTES)

clean:
	rm -rf build install log

distclean: clean
	rm -rf $(VENV)
