"""The emulated vehicle runs the BEAVIS app's C core from its library, and what the app says of a
broken camera reaches the station. (The app's own tests run again on a build with AddressSanitizer and
UndefinedBehaviorSanitizer in `make test`, on their own: `make app-fuzz`.)"""

from __future__ import annotations

from pathlib import Path

from firmware_bridge import app_core
from tests.stations import Pilot, follow, served, sitl


def test_the_emulators_process_has_the_apps_library_loaded() -> None:
    with sitl() as vehicle:
        maps = Path(f"/proc/{vehicle.proc.pid}/maps").read_text()
    assert str(app_core.LIBRARY) in maps


def test_a_camera_broken_from_power_on_is_shown_by_the_station_and_the_vehicle_still_arms(tmp_path: Path) -> None:
    with served(tmp_path, "--sim-thermal", "bad-eeprom") as (url, _):
        pilot = Pilot(url)
        with pilot.stream("/vehicle/app,/camera/thermal") as ws:
            seen = follow(ws, lambda m: m["topic"] == "/vehicle/app" and m["data"]["thermal"] == "bad_eeprom", 20.0)
        assert not [m for m in seen if m["topic"] == "/camera/thermal"]  # no frame it did not measure
        pilot.wait_calibrated()
        assert pilot.ok("POST", "/commands/arm")["state"] == "armed"  # (the camera is no reason to stay down)
