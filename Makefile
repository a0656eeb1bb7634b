# The two commands a newcomer needs (run, test) and the contributor's loop (lint, fast). Each
# creates .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test

.PHONY: run test lint fast clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e .
	touch $@

$(TEST_STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@ $(STAMP)

# The main job: the ground-station service on the emulated vehicle (prints its URL).
run: $(STAMP)
	$(BIN)/beavis-gs serve

# Lint and types first: a finding fails the suite like a failing test. The UI tests drive Debian's
# Chromium, installed here when it is missing (CI runs as root on a clean machine). The suite runs
# in two parts, both always: the tests without a browser two at a time (most wait on flights in
# real time), then those drawing in Chromium one at a time (software WebGL takes what cores it gets).
test: lint /usr/bin/chromium
	@status=0; \
	$(BIN)/python -m pytest -m "not browser" -n 2 --dist worksteal || status=$$?; \
	$(BIN)/python -m pytest -m browser || status=$$?; \
	exit $$status

/usr/bin/chromium:
	apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium

lint: $(TEST_STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy

# The fast loop: everything that does not fly in real time, two at a time (about 2 minutes).
fast: lint
	$(BIN)/python -m pytest -m "not realtime" -n 2

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache build *.egg-info
