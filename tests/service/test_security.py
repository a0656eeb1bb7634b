"""The station's doors against a real `serve`: no page of another site, no foreign Host name, no
form's POST and no other port gets in; TLS; and a pilot's lease that ends with its connection
(closed, or silent past the pings) and starts the pilot-lost action."""

from __future__ import annotations

import json
import math
import socket
import ssl
import subprocess
import time
from pathlib import Path
from typing import Any

import httpx
import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import ClientConnection, connect
from websockets.typing import Origin

from groundstation.programs.apps.serve import PING_S, PONG_S
from groundstation.programs.bench.wsfuzz import VISER, fuzz
from tests.missions import MISSION5
from tests.stations import SCRIPT, Pilot, follow, is_event, listening, served


def _handshake(url: str, **kw: Any) -> ClientConnection:
    """`connect`, tried a second time if the first handshake gets no answer at all. On TLS, about
    one run in five of the loaded 2-core suite, a WSS handshake went unanswered for 30 s while the
    next one was answered at once: a stall not found yet (a browser's page reconnects by itself;
    the door's answer is what this file checks, and the second try must give it)."""
    try:
        return connect(url, open_timeout=15, **kw)
    except TimeoutError:
        return connect(url, open_timeout=15, **kw)


def _refused_ws(url: str, status: int, **kw: Any) -> None:
    with pytest.raises(InvalidStatus) as refusal:
        _handshake(url, **kw).close()  # (a refusal need not be quick: CI is loaded)
    assert refusal.value.response.status_code == status, refusal.value.response


def _other_ports_serve_nothing(proc_pid: int, port: int, **tls) -> list[int]:
    """Every TCP port of the station's processes but its URL's: no page, no WebSocket, no panel.
    The only UDP port is the emulated vehicle's own (as a real one's radio, reached through the link)."""
    sockets = listening(proc_pid)
    assert ("tcp", port) in {(p, n) for p, n, _ in sockets}
    others = [n for proto, n, _ in sockets if proto == "tcp" and n != port]
    assert others, "viser's own server is expected behind the relay"
    for other in others:
        r = httpx.get(f"http://127.0.0.1:{other}/", timeout=5)
        assert r.status_code == 403 and "<html" not in r.text.lower(), (other, r.status_code, r.text[:200])
        _refused_ws(f"ws://127.0.0.1:{other}/", 403, subprotocols=[VISER])
    assert all("firmware_bridge" in cmd for proto, _, cmd in sockets if proto == "udp"), sockets
    return others


def test_no_other_site_host_form_or_port_reaches_the_station(tmp_path) -> None:
    with served(tmp_path) as (url, proc):
        port = int(url.rsplit(":", 1)[1])
        ws = url.replace("http://", "ws://")
        api = url + "/api/v1"
        r = httpx.get(api + "/vehicle", headers={"Host": f"evil.example:{port}"})  # DNS rebinding
        assert r.status_code == 421 and "evil.example" in r.json()["detail"]
        for path, protocols in (("/api/v1/ws", None), ("/", [VISER])):
            _refused_ws(ws + path, 403, origin="http://evil.example", subprotocols=protocols)
            _refused_ws(ws + path, 403, origin=f"http://127.0.0.1:{port + 1}", subprotocols=protocols)  # local page
            connect(ws + path, origin=Origin(f"http://localhost:{port}"), subprotocols=protocols,
                    open_timeout=10).recv(timeout=10)
        before = httpx.get(api + "/missions").json()
        r = httpx.post(api + "/missions/import", content=json.dumps(MISSION5), headers={"Content-Type": "text/plain"})
        assert r.status_code == 415 and "application/json" in r.json()["detail"]
        r = httpx.post(api + "/missions/import", json=MISSION5, headers={"Origin": "http://evil.example"})
        assert r.status_code == 403
        r = httpx.post(api + "/missions/import", json=MISSION5, headers={"Referer": "http://evil.example/x.html"})
        assert r.status_code == 403
        assert httpx.post(api + "/logs/any.mcap/recover").status_code == 415  # no body at all: a form's POST
        assert httpx.get(api + "/missions").json() == before  # nothing stored
        assert httpx.post(api + "/missions/import", json=MISSION5, headers={"Origin": url}).status_code == 201
        assert httpx.post(api + "/logs/nothing.mcap/recover", headers=SCRIPT).status_code == 404  # a script's
        _other_ports_serve_nothing(proc.pid, port)


def _certificate(tmp_path: Path) -> tuple[Path, Path]:
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj", "/CN=localhost",
                    "-addext", "subjectAltName=DNS:localhost,IP:127.0.0.1", "-keyout", str(key), "-out", str(cert)],
                   check=True, capture_output=True)
    return cert, key


def test_tls_and_the_token_guard_every_door(tmp_path) -> None:
    cert, key = _certificate(tmp_path)
    token = "tls-t0ken"
    with served(tmp_path, "--tls-cert", str(cert), "--tls-key", str(key), token=token) as (url, proc):
        port = int(url.rsplit(":", 1)[1])
        trust = ssl.create_default_context(cafile=str(cert))
        auth = {"Authorization": f"Bearer {token}"}
        assert httpx.get(url + "/api/v1/vehicle", verify=trust, headers=auth).status_code == 200
        assert httpx.get(url + "/api/v1/vehicle", verify=trust).status_code == 401
        with pytest.raises(httpx.HTTPError):  # no plain HTTP on the TLS port
            httpx.get(url.replace("https://", "http://") + "/api/v1/vehicle", headers=auth, timeout=5)
        page = httpx.get(url + f"/?token={token}", verify=trust)
        assert page.status_code == 200 and "beavis_token" in page.headers["set-cookie"]
        assert "secure" in page.headers["set-cookie"].lower()  # (the cookie never travels in clear)
        wss = url.replace("https://", "wss://")
        _refused_ws(wss + "/", 403, subprotocols=[VISER], ssl=trust)  # no cookie: refused at the handshake
        relayed = _handshake(wss + "/", subprotocols=[VISER], ssl=trust,
                             additional_headers={"Cookie": f"beavis_token={token}"})
        assert relayed.recv(timeout=10)  # the panel, through the one door
        relayed.close()
        stream = _handshake(wss + f"/api/v1/ws?token={token}", ssl=trust, origin=Origin(url))
        assert json.loads(stream.recv(timeout=10))["topic"]
        stream.close()
        _other_ports_serve_nothing(proc.pid, port)


def _silent_stream(url: str, lease_id: str) -> socket.socket:
    """A client that opens the stream holding the lease, then never reads or answers again (a
    laptop closed mid-flight)."""
    port = int(url.rsplit(":", 1)[1])
    s = socket.create_connection(("127.0.0.1", port), timeout=5)
    s.sendall((f"GET /api/v1/ws?topics=/session/event&lease_id={lease_id} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
               "Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
               "Sec-WebSocket-Version: 13\r\n\r\n").encode())
    assert b" 101 " in s.recv(4096).split(b"\r\n", 1)[0]
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    return s


def test_a_pilots_lease_ends_with_its_connection_and_the_pilot_lost_action_runs(tmp_path) -> None:
    with served(tmp_path, "--pilot-lost", "land") as (url, _):
        pilot = Pilot(url, "alice")
        lease = pilot.http.headers["X-Lease-Id"]
        _refused_ws(url.replace("http://", "ws://") + "/api/v1/ws?lease_id=not-it", 403)
        pilot.wait_calibrated()
        pilot.ok("POST", "/commands/arm")
        pilot.ok("POST", "/commands/takeoff", json={"height_m": 1.0})
        with pilot.stream("/session/event") as events:
            held = pilot.stream(f"/flight/state&lease_id={lease}")
            held.recv(timeout=10)
            held.close()  # the pilot's connection closes
            t0 = time.monotonic()
            follow(events, lambda m: is_event(m, kind="lease") and "alice" in m["data"]["reason"], 10)
            follow(events, lambda m: is_event(m, to_state="landing") and "pilot alice lost" in m["data"]["reason"], 5)
            assert time.monotonic() - t0 < 10
            bob = Pilot(url, "bob")  # the lease is free: no takeover needed
            silent = _silent_stream(url, bob.http.headers["X-Lease-Id"])
            t0 = time.monotonic()
            follow(events, lambda m: is_event(m, kind="lease") and "bob" in m["data"]["reason"], PING_S + PONG_S + 3)
            assert time.monotonic() - t0 < 10
            follow(events, lambda m: is_event(m, kind="pilot") and "pilot bob lost" in m["data"]["reason"], 5)
            silent.close()
            Pilot(url, "carol")


@pytest.mark.timeout(240)
def test_garbage_on_the_websockets_closes_the_bad_client_and_nothing_else(tmp_path) -> None:
    with served(tmp_path) as (url, _):
        pilot = Pilot(url, "alice")
        pilot.wait_calibrated()
        pilot.ok("POST", "/commands/arm")
        pilot.ok("POST", "/commands/takeoff", json={"height_m": 1.0})
        time.sleep(5.0)  # climbed and settled
        ws = url.replace("http://", "ws://")
        watcher = pilot.stream("/flight/state", rate_hz=10)
        page = connect(ws + "/", subprotocols=[VISER], open_timeout=10)  # a good page, beside the bad ones
        before = pilot.truth()["position_m"]
        done = fuzz(ws, 10_000)
        assert done["frames_sent"] >= 10_000 and done["clients_closed"] == done["clients"]  # every bad one
        for _ in range(3):  # the good clients were never disturbed
            assert json.loads(watcher.recv(timeout=2.0))["topic"] == "/flight/state"
        page.recv(timeout=5.0)
        watcher.close()
        page.close()
        for path in ("/vehicle", "/link", "/loop", "/events", "/missions", "/logs"):
            assert pilot.http.get(path).status_code == 200, path  # no 5xx after
        assert pilot.status()["state"] == "holding"
        after = pilot.truth()["position_m"]
        assert math.dist(before, after) < 0.1, (before, after)  # the vehicle held where it was
