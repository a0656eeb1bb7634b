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

.PHONY: run test lint fast clean app app-stm32 app-fuzz kernels

# The BEAVIS app (firmware_bridge/app): one portable core in C, built three ways. Here two of them:
# the host's shared library the emulator loads (and a build of it with the sanitizers, fuzzed in
# the suite), and the STM32 check build of the core and the firmware glue (the third, the real
# firmware image, is `make -C firmware_bridge/app CRAZYFLIE_BASE=...`: its README).
APP := firmware_bridge/app
APP_CORE := $(APP)/src/beavis_core.c $(APP)/src/thermal.c $(APP)/src/mlx90640.c
APP_DEPS := $(APP_CORE) $(wildcard $(APP)/src/*.h) $(APP)/host/beavis_host.c
APP_CFLAGS := -std=c99 -Wall -Wextra -Werror -I$(APP)/src
APPLIB := $(APP)/build/host/libbeavis.so
APPLIB_SANITIZED := $(APP)/build/host-sanitized/libbeavis.so
ARM_CC := arm-none-eabi-gcc
ARM_CFLAGS := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -Os -ffunction-sections -fdata-sections
APP_STM32 := $(APP)/build/stm32/libbeavis.a

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e .
	touch $@

$(TEST_STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@ $(STAMP)

# The main job: the ground-station service on the emulated vehicle (prints its URL).
run: $(STAMP) $(APPLIB) kernels
	$(BIN)/beavis-gs serve

# The plant's and the flight core's numba kernels compiled into numba's cache (beside their
# modules, in __pycache__) once, before the processes that use them start: a second or two when
# they are cached, 15-30 s on a clean clone.
kernels: $(STAMP)
	$(BIN)/python -c "from groundstation.programs.lockstep.harness import compile_kernels; compile_kernels()"

# Lint and types first: a finding fails the suite like a failing test. The UI tests drive Debian's
# Chromium, installed here when it is missing (CI runs as root on a clean machine); the detector's
# tests read Debian's photographs of people, fetched here too. The tiers run in two parts, both
# always: unit and service two at a time (a station under test takes about 0.7 of a core: two
# fit on 2 cores, three starved each other's vehicles and failed flights), then, one at a time,
# the service tests that need the machine to themselves (marked `alone`) and the browser tier
# (software WebGL takes what cores it gets).
test: lint kernels app-stm32 app-fuzz /usr/bin/chromium $(PHOTOS)
	@status=0; \
	$(BIN)/python -m pytest tests/unit tests/service -m "not alone" -n 2 --dist worksteal || status=$$?; \
	$(BIN)/python -m pytest tests/service tests/browser -m "alone or browser" || status=$$?; \
	exit $$status

/usr/bin/chromium:
	apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium

$(PHOTOS):
	mkdir -p .cache/opencv-doc
	cd .cache/opencv-doc && { apt-get download -q opencv-doc || { apt-get update -q && apt-get download -q opencv-doc; }; }
	cd .cache/opencv-doc && dpkg-deb --fsys-tarfile opencv-doc_*.deb | tar -x ./$(PHOTO_DATA)/basketball1.png \
		./$(PHOTO_DATA)/basketball2.png ./$(PHOTO_DATA)/vtest.avi && rm -f opencv-doc_*.deb

app: $(APPLIB)

$(APPLIB): $(APP_DEPS)
	@command -v $(CC) >/dev/null || { apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q gcc libc6-dev; }
	mkdir -p $(@D)
	$(CC) $(APP_CFLAGS) -O2 -fPIC -shared -o $@ $(APP_CORE) $(APP)/host/beavis_host.c -lm

# The same library with AddressSanitizer and UndefinedBehaviorSanitizer, any finding fatal: the
# fuzz test loads it into a Python started with the sanitizer's runtime preloaded.
$(APPLIB_SANITIZED): $(APP_DEPS) $(APPLIB)
	mkdir -p $(@D)
	$(CC) $(APP_CFLAGS) -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all \
		-fPIC -shared -o $@ $(APP_CORE) $(APP)/host/beavis_host.c -lm

# The app's own tests (its fuzzing among them) again on the sanitized library, in a Python started
# with the sanitizer's runtime preloaded (libstdc++ too: matplotlib's C++ throws, which the sanitizer
# must find to intercept). Run alone, before the tiers: the sanitizers' cost would starve their flights.
SANITIZER_RUNTIME = $(shell $(CC) -print-file-name=libasan.so) $(shell $(CC) -print-file-name=libstdc++.so)
app-fuzz: $(APPLIB_SANITIZED) $(TEST_STAMP)
	grep -q __asan_report_load $(APPLIB_SANITIZED) && grep -q __ubsan_handle $(APPLIB_SANITIZED)
	BEAVIS_APP_LIBRARY=$(CURDIR)/$(APPLIB_SANITIZED) LD_PRELOAD="$(SANITIZER_RUNTIME)" \
		ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
		$(BIN)/python -m pytest -q -p no:cacheprovider tests/unit/firmware_bridge/test_app_core.py \
		tests/unit/firmware_bridge/test_mlx90640.py

# The core and the firmware's glue for the Crazyflie's STM32F405, warnings as errors; the glue
# compiled against the project's declarations of the firmware functions it calls ($(APP)/check).
app-stm32: $(APP_STM32)

$(APP_STM32): $(APP_DEPS) $(APP)/src/beavis_app.c $(wildcard $(APP)/check/include/*.h)
	@command -v $(ARM_CC) >/dev/null || { apt-get update -q && \
		DEBIAN_FRONTEND=noninteractive apt-get install -y -q gcc-arm-none-eabi libnewlib-arm-none-eabi; }
	mkdir -p $(@D)
	cd $(@D) && $(ARM_CC) $(APP_CFLAGS:-I%=-I$(CURDIR)/%) -I$(CURDIR)/$(APP)/check/include $(ARM_CFLAGS) -c \
		$(addprefix $(CURDIR)/,$(APP_CORE) $(APP)/src/beavis_app.c)
	arm-none-eabi-ar rcs $@ $(@D)/*.o
	arm-none-eabi-size -t $@

lint: $(TEST_STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy

# The fast loop: the unit tier (in-process only), two at a time, work-stealing so that the tier's
# few long flights (the lockstep holds and walks, 5-9 s each) cannot leave one worker idle at the end.
fast: lint kernels $(APPLIB)
	$(BIN)/python -m pytest tests/unit -n 2 --dist worksteal

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .cache build *.egg-info $(APP)/build
