"""The named states carried as string enums: typed in the code, plain values on the wire and in
the logs, an unknown value refused by name, an older log's placeholder read as what it meant."""

from __future__ import annotations

import json

import pytest

from protocols.errors import ProtocolError
from protocols.messages import SessionEvent, encode_json, from_jsonable, json_schema
from protocols.states import EventKind, SessionState, Severity


def _event(**over: object) -> dict[str, object]:
    msg = SessionEvent(t_ns=1, from_state=SessionState.ARMED, to_state=SessionState.HOLDING, reason="took off",
                       by="alice", kind=EventKind.TRANSITION)
    return {**json.loads(encode_json(msg)), **over}


def test_an_event_goes_out_as_plain_strings_and_comes_back_typed() -> None:
    data = _event()
    assert data["from_state"] == "armed" and data["kind"] == "transition" and data["severity"] == "info"
    back = from_jsonable(SessionEvent, data)
    assert back.to_state is SessionState.HOLDING and back.kind is EventKind.TRANSITION
    assert back.severity is Severity.INFO


def test_a_value_no_state_has_is_refused_by_name_and_an_older_logs_placeholder_is_disconnected() -> None:
    with pytest.raises(ProtocolError, match=r"'hovering' is not a SessionState: one of \['disconnected'"):
        from_jsonable(SessionEvent, _event(to_state="hovering"))
    with pytest.raises(ProtocolError, match="is not a EventKind"):
        from_jsonable(SessionEvent, _event(kind="gossip"))
    for old in ("unknown", ""):
        assert from_jsonable(SessionEvent, _event(from_state=old)).from_state is SessionState.DISCONNECTED


def test_the_logs_schema_lists_each_enums_values() -> None:
    props = json_schema(SessionEvent)["properties"]
    assert props["to_state"] == {"type": "string", "enum": [s.value for s in SessionState]}
    assert props["severity"]["enum"] == ["info", "warning", "alarm"]
