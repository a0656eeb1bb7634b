"""The emulated vehicle runs the BEAVIS app's C core, and that core survives fuzzing built with
AddressSanitizer and UndefinedBehaviorSanitizer (`make test` builds both libraries)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from firmware_bridge import app_core
from tests.stations import Pilot, follow, served, sitl

HERE = Path(__file__).resolve().parents[2]
SANITIZED = HERE / "firmware_bridge" / "app" / "build" / "host-sanitized" / "libbeavis.so"
# The app's own unit tests, the fuzzing ones among them, run again against the sanitized library.
FUZZED = ["tests/unit/firmware_bridge/test_app_core.py", "tests/unit/firmware_bridge/test_firmware.py"]


def test_the_emulators_process_has_the_apps_library_loaded() -> None:
    with sitl() as vehicle:
        maps = Path(f"/proc/{vehicle.proc.pid}/maps").read_text()
    assert str(app_core.LIBRARY) in maps


def _runtime(name: str) -> str:
    return subprocess.run(["cc", f"-print-file-name={name}"], capture_output=True, text=True, check=True).stdout.strip()


def test_the_apps_core_survives_fuzzing_under_the_sanitizers() -> None:
    assert SANITIZED.exists(), f"{SANITIZED} is not built: `make test` builds it"
    assert b"__asan_report_load" in SANITIZED.read_bytes() and b"__ubsan_handle" in SANITIZED.read_bytes()
    env = dict(os.environ, **{
        app_core.LIBRARY_ENV: str(SANITIZED),
        # (libstdc++ first too: matplotlib's C++ throws, which the sanitizer must find to intercept)
        "LD_PRELOAD": f"{_runtime('libasan.so')} {_runtime('libstdc++.so')}",
        "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=1",  # (Python's own allocations outlive it by design)
        "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1",
    })
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          "-x", *FUZZED], cwd=HERE, env=env, capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert " passed" in run.stdout


def test_a_camera_broken_from_power_on_is_shown_by_the_station_and_the_vehicle_still_arms(tmp_path: Path) -> None:
    with served(tmp_path, "--sim-thermal", "bad-eeprom") as (url, _):
        pilot = Pilot(url)
        with pilot.stream("/vehicle/app,/camera/thermal") as ws:
            seen = follow(ws, lambda m: m["topic"] == "/vehicle/app" and m["data"]["thermal"] == "bad_eeprom", 20.0)
        assert not [m for m in seen if m["topic"] == "/camera/thermal"]  # no frame it did not measure
        pilot.wait_calibrated()
        assert pilot.ok("POST", "/commands/arm")["state"] == "armed"  # (the camera is no reason to stay down)
