"""`beavis-gs fly MISSION.json`: one mission, headless, through the same session the service runs
(link, control loop, executor, failsafes), with a JSON summary at the end."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from groundstation.adapters.recorder import Recorder
from groundstation.adapters.recorder.metadata import mission_metadata, station_metadata
from groundstation.core.bus import Bus, Subscription
from groundstation.core.config import SessionConfig
from groundstation.core.mapping.live_survey import LiveSurvey
from groundstation.core.mission.model import Mission, MissionError, parse_mission
from groundstation.core.state_table import CommandRefused
from groundstation.service.session.session import Session
from protocols.json_types import JsonObject
from protocols.messages import SessionEvent
from protocols.states import SessionState

S = SessionState
_END = {S.LANDED, S.EMERGENCY_STOPPED}


def _read(mission_path: str) -> Mission:
    try:
        return parse_mission(Path(mission_path).read_bytes())
    except OSError as exc:
        raise SystemExit(f"beavis-gs: cannot read {mission_path}: {exc.strerror}") from None
    except MissionError as exc:
        raise SystemExit(f"beavis-gs: {mission_path}: {exc}") from None


def _take_off(session: Session, mission: Mission, name: str, override_energy: bool) -> float:
    """Connect, wait for the calibration at rest and the battery's first reading, arm and start;
    the time limit of the flight (s)."""
    try:
        session.start()
    except CommandRefused as exc:
        raise SystemExit(f"beavis-gs: {exc.reason}") from None
    deadline = time.monotonic() + 10.0
    while not (status := session.readouts.status()).calibrated or status.battery.t_ns == 0:
        if time.monotonic() > deadline:
            raise SystemExit("beavis-gs: the vehicle never came to rest for its calibration" if not status.calibrated
                             else "beavis-gs: the vehicle's battery was never read")
        time.sleep(0.05)
    try:
        session.commands.arm(by="fly")
        check = session.commands.start_mission(mission, name, override_energy, by="fly")
    except CommandRefused as exc:
        raise SystemExit(f"beavis-gs: {exc.reason}") from None
    print(f"pre-flight: {check.message}", file=sys.stderr, flush=True)
    return 2.0 * check.flight_time_s + 120.0


def _follow(session: Session, events: Subscription, limit_s: float) -> None:
    """Print the session's events until the flight ends (landed, stopped, or holding after the last waypoint)."""
    t0 = time.monotonic()
    while True:
        for ev in events.drain():
            print(f"[{ev.to_state}] {ev.reason}", file=sys.stderr, flush=True)
        ex = session.executor
        if session.state in _END or (session.state == S.HOLDING and ex is not None and ex.done):
            return
        if time.monotonic() - t0 > limit_s:
            print(f"beavis-gs: gave up after {limit_s:.0f} s in state {session.state.value}", file=sys.stderr)
            return
        time.sleep(0.1)


def _summary(session: Session, mission: Mission, recorder: Recorder | None) -> JsonObject:
    ex = session.executor
    reached = dict(ex.reached) if ex is not None else {}
    flight = session.readouts.flight_summary()
    faults = [{"motor": f.motor, "t_s": f.t_s, "confidence": f.confidence} for f in session.faults]
    n = len(ex.waypoints) if ex is not None else len(mission.route())
    return {
        "completed": bool(
            ex is not None and ex.done and len(reached) == n and not faults and session.state in (S.LANDED, S.HOLDING)
        ),
        "waypoints_reached": len(reached),
        "waypoints": n,
        "max_waypoint_error_m": max(reached.values()) if reached else None,
        "flight_time_s": flight.flight_time_s,
        "energy_mAh": flight.energy_mAh,
        "predicted_energy_mAh": flight.predicted_energy_mAh,
        "predicted_flight_time_s": flight.predicted_flight_time_s,
        "faults": faults,
        "final_state": session.state.value,
        "log_file": str((recorder.flights or recorder.files)[-1]) if recorder else None,
    }


def fly(mission_path: str, cfg: SessionConfig, override_energy: bool = False, bus: Bus | None = None) -> JsonObject:
    """`bus`: the one to fly on (a caller that listens to every topic), a new one by default."""
    mission = _read(mission_path)
    bus = bus or Bus()
    session = Session(bus, cfg)  # (it publishes nothing before start: the recorder misses nothing)
    recorder = Recorder(bus, cfg.log_dir,
                        metadata=lambda: station_metadata(session.readouts.status(), session.params.params()),
                        mission=lambda mid: mission_metadata(mid, mission.model_dump_json()),
                        camera_fps=cfg.camera_record_fps) if cfg.log_dir else None
    events = bus.subscribe(SessionEvent, depth=10_000)
    survey = LiveSurvey(bus, lambda _: mission) if mission.surveys else None  # (its maps into the log)
    try:
        limit_s = _take_off(session, mission, Path(mission_path).stem, override_energy)
        _follow(session, events, limit_s)
        return _summary(session, mission, recorder)
    finally:
        session.close()
        if survey is not None:
            survey.close()
        if recorder is not None:
            recorder.close()
