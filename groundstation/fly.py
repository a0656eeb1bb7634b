"""`beavis-gs fly MISSION.json`: one mission, headless, through the same session the service runs
(link, control loop, executor, failsafes), with a JSON summary at the end."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from groundstation.bus import Bus
from groundstation.mission import MissionError, parse_mission
from groundstation.session import CommandRefused, Session, SessionConfig, SessionState
from protocols.messages import SessionEvent

S = SessionState
_END = {S.LANDED, S.EMERGENCY_STOPPED}


def fly(mission_path: str, cfg: SessionConfig, override_energy: bool = False) -> dict:
    try:
        mission = parse_mission(Path(mission_path).read_bytes())
    except OSError as exc:
        raise SystemExit(f"beavis-gs: cannot read {mission_path}: {exc.strerror}") from None
    except MissionError as exc:
        raise SystemExit(f"beavis-gs: {mission_path}: {exc}") from None
    bus = Bus()
    session = Session(bus, cfg)
    events = bus.subscribe(SessionEvent.TOPIC, depth=10_000)
    try:
        try:
            session.start()
        except CommandRefused as exc:
            raise SystemExit(f"beavis-gs: {exc.reason}") from None
        deadline = time.monotonic() + 10.0
        while not session.status()["calibrated"]:
            if time.monotonic() > deadline:
                raise SystemExit("beavis-gs: the vehicle never came to rest for its calibration")
            time.sleep(0.05)
        try:
            session.arm(by="fly")
            check = session.start_mission(mission, Path(mission_path).stem, override_energy, by="fly")
        except CommandRefused as exc:
            raise SystemExit(f"beavis-gs: {exc.reason}") from None
        print(f"pre-flight: {check['message']}", file=sys.stderr, flush=True)
        limit = 2.0 * check["flight_time_s"] + 120.0
        t0 = time.monotonic()
        while True:
            while not events.queue.empty():
                ev = events.get()
                print(f"[{ev.to_state}] {ev.reason}", file=sys.stderr, flush=True)
            st = session.state
            ex = session.executor
            if st in _END or (st == S.HOLDING and ex is not None and ex.done):
                break
            if time.monotonic() - t0 > limit:
                print(f"beavis-gs: gave up after {limit:.0f} s in state {st.value}", file=sys.stderr)
                break
            time.sleep(0.1)
        ex = session.executor
        reached = dict(ex.reached) if ex is not None else {}
        summary = session.flight_summary()
        faults = [{"motor": f["motor"], "t_s": f["t_s"], "confidence": f["confidence"]} for f in session.faults]
        n = len(mission.waypoints)
        return {
            "completed": bool(ex is not None and ex.done and len(reached) == n and not faults
                              and session.state in (S.LANDED, S.HOLDING)),
            "waypoints_reached": len(reached),
            "waypoints": n,
            "max_waypoint_error_m": max(reached.values()) if reached else None,
            "flight_time_s": summary["flight_time_s"],
            "energy_mAh": summary["energy_mAh"],
            "predicted_energy_mAh": summary["predicted_energy_mAh"],
            "predicted_flight_time_s": summary["predicted_flight_time_s"],
            "faults": faults,
            "final_state": session.state.value,
            "log_file": str(session.recorder.path) if session.recorder else None,
        }
    finally:
        session.close()
