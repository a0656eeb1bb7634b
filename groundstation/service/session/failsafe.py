"""The failsafes: what the session must do of its own accord, judged from its state, the estimated
position, the battery and the geofence. A pure function; the session carries out its verdict."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from groundstation.core.mission.model import Geofence, Vec3
from protocols.messages import Battery
from protocols.states import BatteryState, EventKind, SessionState

S = SessionState


@dataclass(frozen=True)
class Failsafe:
    kind: EventKind  # the session event's: geofence or battery
    event: str  # what happened
    action: Literal["return", "land"]
    reason: str  # why the session goes where it goes


def failsafe(state: SessionState, pos: Vec3, battery: Battery, fence: Geofence) -> Failsafe | None:
    """The failsafe due now, if any: a geofence breach returns to the recovery point (judged on the
    estimate; below the floor face is no breach), a low battery returns, a critical one lands
    where the vehicle is."""
    breach = fence.breach(pos) if state in (S.HOLDING, S.MISSION, S.TRACKING) else None
    if breach:
        return Failsafe(EventKind.GEOFENCE, f"geofence breach: {breach}", "return", "geofence breach: returning")
    if battery.state == BatteryState.CRITICAL and state in (S.HOLDING, S.MISSION, S.TRACKING, S.RETURNING):
        return Failsafe(
            EventKind.BATTERY, f"battery critical ({battery.charge_pct:.1f}%)", "land", "battery critical: landing here"
        )
    if battery.state == BatteryState.LOW and state in (S.HOLDING, S.MISSION, S.TRACKING):
        return Failsafe(
            EventKind.BATTERY,
            f"battery low ({battery.charge_pct:.1f}%)",
            "return",
            "battery low: returning to the recovery point",
        )
    return None
