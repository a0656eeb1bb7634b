"""The pre-flight checklist (QGroundControl's, for this vehicle): what must hold before arming, each
item green or red with why, from what the station knows now. The API refuses to arm on a red
required item, naming it, whoever asks (the UI's Arm and any script's alike)."""

from __future__ import annotations

import shutil
import time

from groundstation.core.mission.model import Mission
from groundstation.service.api.station import Station
from groundstation.service.session.boundary import FlightApi
from protocols.messages import RecorderStatus, ThermalFrame
from protocols.states import BatteryState
from protocols.status import Preflight, PreflightItem, VehicleSnapshot

MIN_FREE_DISK_BYTES = 200_000_000  # the log of an hour's flight is well under this
THERMAL_FRESH_S = 2.0  # a camera that sent no frame this long is not there (it sends 4 a second)


def _battery(status: VehicleSnapshot) -> PreflightItem:
    """Above the critical charge, as the session's own arming rule has it (a low battery is said:
    the flight will be short, and the failsafe returns it at once)."""
    b = status.battery
    detail = f"{b.charge_pct:.0f} % ({b.vbat_v:.2f} V), {b.state}"
    critical = b.state == BatteryState.CRITICAL
    return PreflightItem("battery", not critical, detail + (": charge it first" if critical else ""))


def _motors(status: VehicleSnapshot) -> PreflightItem:
    failed = sorted({f.motor for f in status.faults if not f.cleared})
    if not failed:
        return PreflightItem("motors", True, "no rotor fault since the last check")
    return PreflightItem("motors", False, f"motor {', '.join(map(str, failed))} failed in flight: check it, "
                                          "then clear the faults")


def _mission_items(flight: FlightApi, status: VehicleSnapshot, mission: Mission | None) -> list[PreflightItem]:
    if mission is None:
        return [PreflightItem(name, True, "no mission chosen") for name in ("geofence", "energy")]
    x, y, z = status.position_m
    pos = (round(x, 2), round(y, 2), round(z, 2))
    inside = mission.geofence.contains((x, y, z), margin=0.05)
    check = flight.check_mission(mission)
    return [PreflightItem("geofence", inside, f"the vehicle at {pos} is {'inside' if inside else 'outside'} "
                                              "the mission's geofence"),
            PreflightItem("energy", check.feasible, check.message)]


def _recording(station: Station) -> list[PreflightItem]:
    log_dir = station.settings.log_dir
    if log_dir is None:
        return [PreflightItem("recorder", True, "recording is off (serve without a log directory)"),
                PreflightItem("disk", True, "nothing is written")]
    rec = station.bus.latest(RecorderStatus)
    writing = rec is not None and rec.error is None
    why = "no word from the recorder yet" if rec is None else rec.error or f"writing {rec.file}"
    free = shutil.disk_usage(log_dir if log_dir.exists() else log_dir.parent).free
    return [PreflightItem("recorder", writing, why),
            PreflightItem("disk", free >= MIN_FREE_DISK_BYTES, f"{free / 1e9:.1f} GB free for the logs "
                                                                f"(at least {MIN_FREE_DISK_BYTES / 1e9:.1f} GB)")]


def _thermal(station: Station) -> PreflightItem:
    frame = station.bus.latest(ThermalFrame)
    age_s = None if frame is None else (time.monotonic_ns() - frame.t_ns) / 1e9
    ok = age_s is not None and age_s < THERMAL_FRESH_S
    detail = "no thermal frame received" if age_s is None else f"last frame {age_s:.1f} s ago"
    return PreflightItem("thermal_camera", ok, detail, required=False)


def preflight(station: Station, flight: FlightApi, mission: Mission | None = None) -> Preflight:
    """Every item, from the vehicle's status, the chosen mission, the recorder and the camera."""
    status = flight.status()
    items = [
        PreflightItem("link", status.link.connected, f"{'connected to' if status.link.connected else 'no link to'} "
                                                     f"{status.link.uri}"),
        PreflightItem("calibrated", status.calibrated, "at rest on the floor long enough" if status.calibrated
                      else "still calibrating at rest on the floor (about a second)"),
        _battery(status),
        _motors(status),
        *_mission_items(flight, status, mission),
        *_recording(station),
        _thermal(station),
    ]
    return Preflight(ready=all(i.ok for i in items if i.required), items=tuple(items))
