"""The named states and kinds the station's messages carry, each declared once: the flight
session's states, what a session event is about and how loud it is, the mission executor's and
the battery's states, and a log job's. String enums: on the wire, in the logs and in JSON they are
their plain values, so a reader of an older log or of the REST API sees what it always saw.
"""

from __future__ import annotations

from enum import StrEnum


class SessionState(StrEnum):
    DISCONNECTED = "disconnected"
    CONNECTING = "connecting"
    DISARMED = "disarmed"
    ARMED = "armed"  # on the ground, motors enabled, idle
    HOLDING = "holding"
    MISSION = "mission"
    TRACKING = "tracking"  # following a person the front camera sees
    RETURNING = "returning"
    FAULT_RECOVERY = "fault_recovery"
    LANDING = "landing"
    LANDED = "landed"  # touched down and disarmed
    EMERGENCY_STOPPED = "emergency_stopped"

    @classmethod
    def _missing_(cls, value: object) -> SessionState | None:
        """Logs written before the states were typed name an event made before the flight process
        had said its state "unknown" (the API process's) or "" (the recorder's): it was disconnected."""
        return cls.DISCONNECTED if value in ("", "unknown") else None


class EventKind(StrEnum):
    """What a `SessionEvent` is about."""

    TRANSITION = "transition"  # the session's state changed
    FAULT = "fault"  # a rotor fault found, injected, cleared or recovered from
    WAYPOINT = "waypoint"
    LINK = "link"
    BATTERY = "battery"
    LEASE = "lease"  # the pilot's lease taken over or freed
    GEOFENCE = "geofence"
    TRACKING = "tracking"  # a person picked and followed
    TARGET = "target"  # the tracked person lost
    INJECT = "inject"  # something put into the emulated world
    PILOT = "pilot"  # the pilot gone, and what the session did about it
    RECORDER = "recorder"  # the recorder stopped
    STATION = "station"  # the station's own trouble (the flight process died, came back)
    SURVEY = "survey"  # the live survey map stopped: what it could not do
    TRAFFIC = "traffic"  # a fleet's vehicle waiting for another to pass, and going on


class Severity(StrEnum):
    INFO = "info"
    WARNING = "warning"  # worth a look
    ALARM = "alarm"  # stays on the pilot's screen until acknowledged


class MissionState(StrEnum):
    IDLE = "idle"
    CLIMBING = "climbing"  # up to the first leg's height
    FLYING = "flying"
    HOLDING = "holding"  # at a waypoint for its hold time
    PAUSED = "paused"
    DONE = "done"


class BatteryState(StrEnum):
    OK = "ok"
    LOW = "low"  # time to come home
    CRITICAL = "critical"  # land where it is


class JobState(StrEnum):
    """A log job's (api/jobs.py)."""

    WAITING = "waiting"  # its turn not come
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"


UNFINISHED_JOBS = frozenset({JobState.WAITING, JobState.RUNNING})
