"""Who may knock (groundstation/service/api/guard.py), request by request, without a server: the Host
allow-list against DNS rebinding, the Origin check on WebSockets and state-changing requests, and
no POST a form of another site could send."""

from __future__ import annotations

import asyncio
import json
from typing import Any

import pytest

from groundstation.service.api.guard import Doors, Guard, host_name, origin_of

DOORS = Doors.of("127.0.0.1", 8000, tls=False, allowed_hosts=("station.lan",), allowed_origins=("http://me.lan:3000",))


def _call(kind: str, method: str = "GET", ws_response: bool = True, **headers: str) -> tuple[Any, list[dict]]:
    """What the guard does with one request: ("passed", None) or ("refused", the messages sent)."""
    reached: list[str] = []

    async def app(scope: Any, receive: Any, send: Any) -> None:
        reached.append(scope["type"])

    sent: list[dict] = []

    async def send(message: Any) -> None:
        sent.append(message)

    async def receive() -> dict:
        return {"type": "http.request", "body": b""}

    scope = {"type": kind, "method": method, "path": "/api/v1/x",
             "headers": [(k.replace("_", "-").lower().encode(), v.encode()) for k, v in headers.items()],
             "extensions": {"websocket.http.response": {}} if ws_response else {}}
    asyncio.run(Guard(app, DOORS)(scope, receive, send))
    return ("passed" if reached else "refused"), sent


def _status(sent: list[dict]) -> int:
    return next(m["status"] for m in sent if m["type"].endswith("response.start"))


def _detail(sent: list[dict]) -> str:
    return str(json.loads(next(m["body"] for m in sent if m["type"].endswith("response.body")))["detail"])


@pytest.mark.parametrize("host", ["127.0.0.1:8000", "localhost:8000", "[::1]:8000", "station.lan", "LOCALHOST"])
def test_the_stations_own_names_pass(host: str) -> None:
    assert _call("http", Host=host)[0] == "passed"


@pytest.mark.parametrize("host", ["evil.example:8000", "evil.example", "127.0.0.1.evil.example", "[::2]:8000"])
def test_a_foreign_host_is_refused_before_any_route(host: str) -> None:
    for kind in ("http", "websocket"):
        verdict, sent = _call(kind, Host=host)
        assert verdict == "refused" and _status(sent) == 421 and "--allowed-host" in _detail(sent)


def test_a_websocket_from_another_site_is_refused_at_the_handshake() -> None:
    verdict, sent = _call("websocket", Host="127.0.0.1:8000", Origin="http://evil.example")
    assert verdict == "refused" and _status(sent) == 403 and "evil.example" in _detail(sent)
    verdict, sent = _call("websocket", ws_response=False, Host="127.0.0.1:8000", Origin="http://evil.example")
    assert verdict == "refused" and sent[0]["type"] == "websocket.close"  # (a server without the extension: 403)
    for own in ("http://127.0.0.1:8000", "http://localhost:8000", "http://[::1]:8000", "http://me.lan:3000"):
        assert _call("websocket", Host="127.0.0.1:8000", Origin=own)[0] == "passed", own
    assert _call("websocket", Host="127.0.0.1:8000")[0] == "passed"  # a script: no Origin
    for near in ("http://127.0.0.1:8001", "https://127.0.0.1:8000", "null", "http://127.0.0.1.evil.example:8000"):
        assert _call("websocket", Host="127.0.0.1:8000", Origin=near)[0] == "refused", near


def test_state_changing_requests_from_another_site_are_refused_reads_are_not() -> None:
    for method in ("POST", "PUT", "DELETE", "PATCH"):
        verdict, sent = _call("http", method, Origin="http://evil.example", Content_Type="application/json")
        assert verdict == "refused" and _status(sent) == 403, method
        verdict, _ = _call("http", method, Referer="http://evil.example/page.html", Content_Type="application/json")
        assert verdict == "refused", f"{method} with only a foreign Referer"
    assert _call("http", "GET", Origin="http://evil.example")[0] == "passed"  # (no CORS header: it cannot read it)
    assert _call("http", "POST", Origin="http://localhost:8000", Content_Type="application/json")[0] == "passed"
    assert _call("http", "POST", Referer="http://127.0.0.1:8000/?token=x", X_Requested_With="beavis-gs")[0] == "passed"


def test_a_post_a_form_could_send_is_refused() -> None:
    for ctype in ("text/plain", "application/x-www-form-urlencoded", "multipart/form-data; boundary=x"):
        verdict, sent = _call("http", "POST", Content_Type=ctype)
        assert verdict == "refused" and _status(sent) == 415 and "application/json" in _detail(sent), ctype
    assert _call("http", "POST")[0] == "refused"  # no body, no type: a form's empty POST
    assert _call("http", "POST", Content_Type="application/json; charset=utf-8")[0] == "passed"
    assert _call("http", "POST", X_Lease_Id="abc")[0] == "passed"
    assert _call("http", "POST", Authorization="Bearer t")[0] == "passed"
    assert _call("http", "POST", X_Requested_With="beavis-gs")[0] == "passed"
    assert _call("http", "DELETE")[0] == "passed"  # (never a simple request: a browser asks first)


def test_origins_and_hosts_are_normalised() -> None:
    assert origin_of("http://LOCALHOST") == "http://localhost:80"
    assert origin_of("wss://[::1]:9/x?y") == "https://[::1]:9"
    assert origin_of("null") is None and origin_of("file:///etc/passwd") is None and origin_of("http://[::1") is None
    assert host_name("[::1]:8000") == "[::1]" and host_name("a.b:1") == "a.b" and host_name("::1") == "::1"
    tls = Doors.of("127.0.0.1", 8443, tls=True)
    assert "https://127.0.0.1:8443" in tls.origins and "http://127.0.0.1:8443" not in tls.origins
    with pytest.raises(ValueError, match="not an origin"):
        Doors.of("127.0.0.1", 1, tls=False, allowed_origins=("me.lan",))


def test_the_foxglove_door_renames_only_the_older_subprotocol() -> None:
    from groundstation.adapters.recorder.foxglove_door import NEW, OLD, rename

    head = b"GET / HTTP/1.1\r\nHost: x\r\nSec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n"
    renamed, did = rename(head, OLD, NEW)
    assert did and b"Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n" in renamed and renamed.endswith(b"\r\n\r\n")
    both = b"GET / HTTP/1.1\r\nsec-websocket-protocol: foxglove.websocket.v1, foxglove.sdk.v1\r\n\r\n"
    assert rename(both, OLD, NEW) == (both, False)  # the new name offered: left to the server
    assert rename(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n", OLD, NEW)[1] is False
    answer, did = rename(b"HTTP/1.1 101 Switching\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n", NEW, OLD)
    assert did and b": foxglove.websocket.v1\r\n" in answer


def test_serving_beyond_loopback_without_tls_is_warned_of_and_half_a_tls_pair_refused(tmp_path) -> None:
    from groundstation.core.config import Access
    from groundstation.programs.apps.serve import _check_tls, clear_text_warning

    warned = clear_text_warning("0.0.0.0", Access())
    assert warned is not None and "without TLS" in warned and "--tls-cert" in warned
    assert clear_text_warning("192.0.2.7", Access()) is not None
    tls = Access(tls_cert=tmp_path / "c.pem", tls_key=tmp_path / "k.pem")
    assert clear_text_warning("0.0.0.0", tls) is None and clear_text_warning("127.0.0.1", Access()) is None
    with pytest.raises(SystemExit, match="go together"):
        _check_tls(Access(tls_cert=tmp_path / "c.pem"))
    with pytest.raises(SystemExit, match="cannot use the TLS certificate"):
        _check_tls(tls)  # (files that are not there)
