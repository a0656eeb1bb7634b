"""The session's state table and its failsafes, as the pure functions they are."""

from __future__ import annotations

import pytest

from groundstation.core.mission.model import Geofence
from groundstation.core.state_table import (
    AIRBORNE,
    TRANSITIONS,
    CommandRefused,
    allowed,
    check_transition,
    require,
)
from groundstation.service.session.failsafe import failsafe
from protocols.messages import Battery
from protocols.states import BatteryState, SessionState

S = SessionState
FENCE = Geofence(min=(-1.0, -1.0, 0.0), max=(1.0, 1.0, 2.0))


def _battery(state: BatteryState, pct: float) -> Battery:
    return Battery(t_ns=0, vbat_v=3.7, charge_pct=pct, current_a=0.5, used_mAh=10.0, remaining_s=600.0, state=state)


def test_every_session_state_is_reachable_and_every_transition_leads_somewhere_known() -> None:
    seen, todo = {S.DISCONNECTED}, [S.DISCONNECTED]
    while todo:
        for nxt in TRANSITIONS[todo.pop()]:
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    assert seen == set(S) == set(TRANSITIONS)


def test_a_link_loss_and_an_emergency_stop_are_possible_from_every_connected_state() -> None:
    for state in set(S) - {S.DISCONNECTED, S.CONNECTING, S.EMERGENCY_STOPPED}:
        assert {S.DISCONNECTED, S.EMERGENCY_STOPPED} <= TRANSITIONS[state], state


def test_nothing_lands_without_touching_down_and_a_fault_recovery_only_ends_on_the_ground() -> None:
    assert {s for s in S if S.LANDED in TRANSITIONS[s]} == {S.LANDING, S.FAULT_RECOVERY}
    assert TRANSITIONS[S.FAULT_RECOVERY] == {S.LANDED, S.DISCONNECTED, S.EMERGENCY_STOPPED}
    assert not TRANSITIONS[S.DISARMED] & AIRBORNE  # arm first


def test_a_refusal_names_the_states_the_command_needs() -> None:
    check_transition(S.ARMED, S.HOLDING)
    with pytest.raises(CommandRefused, match="cannot go from disarmed to holding") as refused:
        check_transition(S.DISARMED, S.HOLDING)
    assert refused.value.status == 409
    with pytest.raises(CommandRefused, match=r"take-off is not possible while disarmed \(only while armed\)"):
        require(S.DISARMED, "takeoff")


@pytest.mark.parametrize("state", [S.HOLDING, S.MISSION, S.TRACKING])
def test_a_geofence_breach_returns_and_comes_before_the_battery(state: SessionState) -> None:
    due = failsafe(state, (1.3, 0.0, 1.0), _battery(BatteryState.CRITICAL, 5.0), FENCE)
    assert due is not None and due.kind == "geofence" and due.action == "return"
    assert due.event == "geofence breach: x = 1.30 m beyond max 1.0"


def test_below_the_floor_face_is_no_breach_and_only_flight_is_fenced() -> None:
    assert failsafe(S.HOLDING, (0.0, 0.0, -0.02), _battery(BatteryState.OK, 80.0), FENCE) is None
    for state in (S.RETURNING, S.LANDING, S.FAULT_RECOVERY, S.ARMED):
        assert failsafe(state, (3.0, 0.0, 1.0), _battery(BatteryState.OK, 80.0), FENCE) is None


def test_low_returns_and_critical_lands_where_it_is() -> None:
    low = failsafe(S.MISSION, (0.0, 0.0, 1.0), _battery(BatteryState.LOW, 18.0), FENCE)
    assert low is not None and low.action == "return" and low.event == "battery low (18.0%)"
    tracking = failsafe(S.TRACKING, (0.0, 0.0, 1.0), _battery(BatteryState.CRITICAL, 7.5), FENCE)
    assert tracking is not None and tracking.action == "land"  # (tracking a person is flight like a mission)
    crit = failsafe(S.RETURNING, (0.0, 0.0, 1.0), _battery(BatteryState.CRITICAL, 7.5), FENCE)
    assert crit is not None and crit.action == "land" and crit.reason == "battery critical: landing here"
    assert failsafe(S.RETURNING, (0.0, 0.0, 1.0), _battery(BatteryState.LOW, 18.0), FENCE) is None  # (on its way back)
    assert failsafe(S.LANDING, (0.0, 0.0, 1.0), _battery(BatteryState.CRITICAL, 7.5), FENCE) is None  # (coming down)


def test_the_state_table_says_what_each_state_allows() -> None:
    assert allowed(S.DISARMED) == ("arm", "disarm", "clear_faults", "emergency_stop")
    assert allowed(S.MISSION) == ("pause", "skip", "track", "return_home", "land", "emergency_stop")
    assert allowed(S.TRACKING) == ("track", "track_stop", "return_home", "land", "emergency_stop")
    assert allowed(S.CONNECTING) == ()
    for state in S:
        for command in allowed(state):
            require(state, command)  # (no refusal for what the table allows)
