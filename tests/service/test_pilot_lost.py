"""When the pilot goes (their page closed, their client silent) and when the link drops for a
moment: the session's pilot-lost actions, each in the air on the emulated vehicle, and a mission
that resumes by itself after a short loss but waits for the pilot after a long one."""

from __future__ import annotations

import time

import pytest

from groundstation.core.bus import Bus
from groundstation.core.config import SessionConfig
from groundstation.core.mission.model import Mission
from groundstation.service.session.session import Session
from protocols.control_lines import Cut
from protocols.messages import SessionEvent
from protocols.states import SessionState as S
from tests.missions import SHORT
from tests.waiting import eventually


def _phase(session: Session) -> str | None:
    progress = session.readouts.status().mission
    return None if progress is None else progress.phase


LONG_HOLDS = Mission.model_validate({**SHORT, "waypoints": [{**w, "hold_s": 30.0} for w in SHORT["waypoints"]]})


def _airborne(cfg: SessionConfig) -> tuple[Session, list[SessionEvent]]:
    bus = Bus()
    events: list[SessionEvent] = []
    bus.on(SessionEvent, events.append)
    session = Session(bus, cfg)
    session.start()
    eventually(lambda: session.readouts.status().calibrated, 15, "calibrated")
    session.commands.arm()
    session.commands.start_mission(LONG_HOLDS, "long")
    eventually(lambda: _phase(session) == "holding", 30, "at the first waypoint")
    return session, events


@pytest.mark.timeout(120)
def test_each_pilot_lost_action_in_the_air() -> None:
    session, events = _airborne(SessionConfig(pilot_lost="hold", link_timeout_s=1.0))
    try:
        session.commands.pilot_lost("alice", "closed the page")
        assert session.state == S.HOLDING and _phase(session) == "paused"
        assert "pilot alice lost (closed the page): holding, the mission paused" in events[-1].reason
        session.commands.pilot_lost("alice", "closed the page")  # holding already: it stays so, and says it
        assert session.state == S.HOLDING and events[-1].kind == "pilot"
        session.commands.resume()
        session.cfg.pilot_lost = "continue"
        session.commands.pilot_lost("bob", "stopped answering")
        assert session.state == S.MISSION and "the flight goes on" in events[-1].reason
        session.cfg.pilot_lost = "land"  # (return would fly to the recovery point first: tried below)
        session.commands.pilot_lost("bob", "stopped answering")
        assert session.state == S.LANDING and events[-1].reason.endswith("landing")
        session.cfg.pilot_lost = "return"
        session.commands.pilot_lost("bob", "stopped answering")
        assert session.state == S.LANDING and "landing goes on" in events[-1].reason  # never undone
        session.commands.return_home()
        session.commands.pilot_lost("carol", "closed the page")
        assert session.state == S.RETURNING and "returning goes on" in events[-1].reason
        session.commands.land()
        eventually(lambda: session.state == S.LANDED, 30, "landed")
        session.commands.pilot_lost("carol", "closed the page")
        assert session.state == S.LANDED and events[-1].reason.endswith("on the ground")
    finally:
        session.close()


@pytest.mark.timeout(120)
def test_pilot_lost_return_flies_home_from_a_mission() -> None:
    session, events = _airborne(SessionConfig(pilot_lost="return", link_timeout_s=1.0))
    try:
        session.commands.pilot_lost("alice", "closed the page")
        assert session.state == S.RETURNING and "returning to the recovery point" in events[-1].reason
        eventually(lambda: session.state in (S.LANDING, S.LANDED), 60, "back at the recovery point")
    finally:
        session.close()


@pytest.mark.timeout(120)
def test_a_short_loss_resumes_the_mission_a_long_one_waits_for_the_pilot() -> None:
    session, events = _airborne(SessionConfig(link_timeout_s=0.3, resume_after_loss_s=2.0))
    try:
        assert session.emulator is not None
        session.emulator.send(Cut(0.8))
        eventually(lambda: session.state == S.DISCONNECTED, 3, "the loss seen")
        eventually(lambda: session.state == S.MISSION, 8, "the mission resumed by itself")
        back = next(e for e in reversed(events) if e.from_state == "disconnected")
        assert back.to_state == "holding" and "then resuming the mission" in back.reason
        assert events[-1].to_state == "mission" and events[-1].by == "auto"
        session.emulator.send(Cut(3.0))
        eventually(lambda: session.state == S.DISCONNECTED, 3, "the second loss seen")
        eventually(lambda: session.state == S.HOLDING, 8, "the link back")
        time.sleep(2.0)
        assert session.state == S.HOLDING and _phase(session) == "paused"  # waits for the pilot
        assert "resume to continue the mission" in events[-1].reason
    finally:
        session.close()
