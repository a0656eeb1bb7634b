# The two commands a newcomer needs (run, test) and the contributor's loop (lint, fast). Each
# creates .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test
# Real photographs of people for the person detector's tests (Debian's opencv-doc example data),
# fetched as Chromium is: only these files are taken out of the package, nothing is installed.
PHOTO_DATA := usr/share/doc/opencv-doc/examples/data
PHOTOS := .cache/opencv-doc/$(PHOTO_DATA)/vtest.avi

.PHONY: run test lint fast clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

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
# Chromium, installed here when it is missing (CI runs as root on a clean machine); the detector's
# tests read Debian's photographs of people, fetched here too. The tiers run
# in two parts, both always: unit and service three at a time on 2 cores (most service tests wait
# on flights in real time: the service tier took 6:41 three at a time against 7:52 two at a time,
# the machine still 14 % idle), then the browser tier one at a time (software WebGL takes what
# cores it gets).
test: lint /usr/bin/chromium $(PHOTOS)
	@status=0; \
	$(BIN)/python -m pytest tests/unit tests/service -n 3 --dist worksteal || status=$$?; \
	$(BIN)/python -m pytest tests/browser || status=$$?; \
	exit $$status

/usr/bin/chromium:
	apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium

$(PHOTOS):
	mkdir -p .cache/opencv-doc
	cd .cache/opencv-doc && { apt-get download -q opencv-doc || { apt-get update -q && apt-get download -q opencv-doc; }; }
	cd .cache/opencv-doc && dpkg-deb --fsys-tarfile opencv-doc_*.deb | tar -x ./$(PHOTO_DATA)/basketball1.png \
		./$(PHOTO_DATA)/basketball2.png ./$(PHOTO_DATA)/vtest.avi && rm -f opencv-doc_*.deb

lint: $(TEST_STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy

# The fast loop: the unit tier (in-process only), two at a time, in under a minute.
fast: lint
	$(BIN)/python -m pytest tests/unit -n 2

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .cache build *.egg-info
