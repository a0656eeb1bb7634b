"""The pilot's commands are declared once (`protocols.commands`): every row is a REST route with its
body, a handler of the session taking that body's fields, a refusal by the state table naming it,
a refusal by a replay naming it, and (with a button) a control of the Commands pane; nothing on
the way (the flight process's proxy, the browser's client, a replay) spells a command out. A
command added here touches the table and its handler only."""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any, cast

import pytest
from fastapi.testclient import TestClient
from pydantic import BaseModel

from groundstation.adapters.recorder import Recorder
from groundstation.adapters.recorder.replay import Replay
from groundstation.core.bus import Bus
from groundstation.core.config import ServeSettings, SessionConfig
from groundstation.core.mission.model import Mission
from groundstation.core.state_table import CommandRefused, allowed, require
from groundstation.programs.apps.service import create_app
from groundstation.service.session.commands import Commands
from groundstation.service.session.machine import Machine
from groundstation.service.session.process import FlightClient
from groundstation.service.ui.client import ApiClient, Refused
from groundstation.service.ui.panes.commands import buttons
from protocols.commands import COMMANDS, EMERGENCY_STOP, CommandSpec
from protocols.messages import Battery
from protocols.states import BatteryState, SessionState
from tests.missions import SHORT

S = SessionState


class WaveIn(BaseModel):
    times: int = 1


WAVE = CommandSpec("wave", "wave", "waving", frozenset({S.HOLDING}), help="Rock side to side `times` times.",
                   button="Wave", body=WaveIn)


def _replay(tmp_path: Path) -> Replay:
    """A replay of a real (if short) log written by the recorder."""
    bus = Bus()
    rec = Recorder(bus, tmp_path)
    for k in range(3):
        bus.publish(Battery(t_ns=k * 100_000_000, vbat_v=3.9, charge_pct=80.0, current_a=0.1, used_mAh=1.0,
                            remaining_s=600.0, state=BatteryState.OK))
    rec.close()
    return Replay(rec.files[0], lambda _batch: None)


def _station(tmp_path: Path, replay: Replay) -> tuple[TestClient, ApiClient]:
    """The API (no server socket: starlette's in-process client) on a replay, and the browser's
    client of it holding the lease."""
    app = create_app(ServeSettings(session=SessionConfig(), data_dir=tmp_path / "data"))
    app.state.station.flight = replay
    http = TestClient(app, base_url="http://127.0.0.1")
    client = ApiClient("http://127.0.0.1", None)
    client.http.close()
    client.http = TestClient(app, base_url="http://127.0.0.1/api/v1", headers=dict(client.http.headers))
    client.take_over()
    return http, client


def _body_ref(op: dict[str, Any]) -> str | None:
    ref = op.get("requestBody", {}).get("content", {}).get("application/json", {}).get("schema", {}).get("$ref")
    return None if ref is None else str(ref).rsplit("/", 1)[1]


def test_every_row_is_a_route_with_its_body_and_a_handler_taking_its_fields(tmp_path: Path) -> None:
    spec = create_app(ServeSettings(session=SessionConfig(), data_dir=tmp_path)).openapi()
    routes = {p.removeprefix("/api/v1/commands/"): v["post"] for p, v in spec["paths"].items()
              if p.startswith("/api/v1/commands/")}
    assert set(routes) == {c.path for c in COMMANDS.values()}
    for c in COMMANDS.values():
        op = routes[c.path]
        assert op["operationId"] == f"{c.route_name}_api_v1_commands_{c.route_name}_post"
        assert _body_ref(op) == (c.body.__name__ if c.body else None), c.name
        handler = inspect.signature(getattr(Commands, c.name))
        assert "by" in handler.parameters, c.name
        fields = set(c.body.model_fields) if c.body else set()
        assert fields <= set(handler.parameters), (c.name, fields - set(handler.parameters))


def test_nothing_on_the_way_spells_a_command_out() -> None:
    for c in COMMANDS.values():
        for on_the_way in (FlightClient, Replay, ApiClient):
            assert not hasattr(on_the_way, c.name), (on_the_way.__name__, c.name)
    assert [c.name for c in buttons()] == [c.name for c in COMMANDS.values() if c.button]
    confirmed = {c.name for c in COMMANDS.values() if c.confirm}
    assert confirmed == {"arm", "takeoff", "start_mission", "land", "disarm"}  # (never the emergency stop)
    assert EMERGENCY_STOP.confirm is None and EMERGENCY_STOP.name in allowed(S.HOLDING)


def test_a_replay_refuses_every_command_naming_it_as_the_table_does(tmp_path: Path) -> None:
    replay = _replay(tmp_path)
    try:
        _, client = _station(tmp_path, replay)
        stored = client.create_mission(Mission.model_validate(SHORT)).id
        bodies: dict[str, dict[str, Any]] = {"takeoff": {"height_m": 1.0}, "start_mission": {"mission_id": stored}}
        for c in COMMANDS.values():
            with pytest.raises(Refused, match=rf"\({c.noun} refused\)") as refused:
                client.command(c, **bodies.get(c.name, {}))
            assert refused.value.status == 409, c.name
    finally:
        replay.close()


def test_a_new_command_is_its_row_and_its_handler(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    waved: list[tuple[int, str]] = []

    def wave(self: Commands, *, times: int, by: str = "pilot") -> None:
        require(S.HOLDING, "wave")
        waved.append((times, by))

    monkeypatch.setitem(COMMANDS, WAVE.name, WAVE)  # the row ...
    monkeypatch.setattr(Commands, "wave", wave, raising=False)  # ... and its handler: nothing else
    assert "wave" in allowed(S.HOLDING) and "wave" not in allowed(S.ARMED)
    with pytest.raises(CommandRefused, match=r"waving is not possible while armed \(only while holding\)"):
        require(S.ARMED, "wave")
    Commands(cast(Machine, None)).command("wave", "pilot-7", times=3)  # (as the flight process dispatches it)
    assert waved == [(3, "pilot-7")]
    assert [c.name for c in buttons()][-1] == "wave"

    replay = _replay(tmp_path)
    try:
        http, client = _station(tmp_path, replay)
        op = http.get("/openapi.json").json()["paths"]["/api/v1/commands/wave"]["post"]
        assert _body_ref(op) == "WaveIn" and op["description"] == WAVE.help
        with pytest.raises(Refused, match=r"it commands no vehicle \(waving refused\)"):
            client.command(WAVE, times=2)
        with pytest.raises(Refused, match="times"):  # (the body's model checks it at the API)
            client.command(WAVE, times="often")
    finally:
        replay.close()
