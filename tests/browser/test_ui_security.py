"""The doors in Chromium: the token's flow (401 without it, the cookie from `/?token=`), a page of
another local origin that tries the station's WebSockets and a form's POST with the station's
cookie in the same browser, and a pilot's page that closes giving its lease back."""

from __future__ import annotations

import json
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import httpx
import pytest

from tests.missions import MISSION5
from tests.pages import chromium, eventually
from tests.stations import served

# What a hostile page does: the UI's and the stream's WebSockets, and a form-like POST, all with
# whatever cookie the browser holds for 127.0.0.1 (another port is the same site to a cookie).
ATTACK = """<!doctype html><script>
const station = "%(ws)s", http = "%(http)s";
function tryWs(path, proto) {
  return new Promise(done => {
    const ws = proto ? new WebSocket(station + path, proto) : new WebSocket(station + path);
    ws.onopen = () => { done("opened"); ws.close(); };
    ws.onerror = () => done("refused");
    setTimeout(() => done("no answer"), 8000);
  });
}
(async () => {
  const out = {ui: await tryWs("/", "viser-v1.1.1"), stream: await tryWs("/api/v1/ws")};
  for (const [name, path, body] of [["import", "/api/v1/missions/import", %(mission)s],
                                    ["recover", "/api/v1/logs/any.mcap/recover", undefined]]) {
    try {
      await fetch(http + path, {method: "POST", mode: "no-cors", credentials: "include", body});
      out[name] = "sent";
    } catch (e) { out[name] = "failed"; }
  }
  window.attack = out;
})();
</script>"""


@contextmanager
def _another_origin(html: str) -> Iterator[str]:
    """A page of its own on another loopback port: another origin, the same site."""

    class Handler(BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802 - (http.server's name)
            body = html.encode()
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args: object) -> None:
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


@pytest.mark.timeout(240)
def test_the_token_the_cookie_and_a_page_of_another_origin(tmp_path) -> None:
    token = "browser-t0ken"
    auth = {"Authorization": f"Bearer {token}"}
    with served(tmp_path, token=token) as (url, _), chromium() as browser:
        attack = ATTACK % {"ws": url.replace("http://", "ws://"), "http": url,
                           "mission": json.dumps(json.dumps(MISSION5))}
        stranger = browser.browser.new_context()
        page = stranger.new_page()
        for without in ("/", "/?token=wrong"):
            answer = page.goto(url + without)
            assert answer is not None and answer.status == 401, without
        same_origin_ws = page.evaluate("""url => new Promise(done => {
            const ws = new WebSocket(url, "viser-v1.1.1");
            ws.onopen = () => done("opened"); ws.onerror = () => done("refused"); })""",
            url.replace("http", "ws") + "/")
        assert same_origin_ws == "refused"  # the relay, without the cookie
        stranger.close()

        pilot_page = browser.page(url, token=token)  # the cookie set, the page working
        assert "beavis_token" in {c["name"] for c in pilot_page.context.cookies()}
        pilot_page.get_by_role("button", name="Take control").dispatch_event("click")
        eventually(lambda: httpx.get(url + "/api/v1/lease", headers=auth).json()["held"], 10, "the page's lease")
        before = httpx.get(url + "/api/v1/missions", headers=auth).json()
        with _another_origin(attack) as evil_url:
            evil = pilot_page.context.new_page()  # the same browser, holding the station's cookie
            evil.goto(evil_url)
            evil.wait_for_function("window.attack !== undefined", timeout=30_000)
            assert evil.evaluate("window.attack") == {"ui": "refused", "stream": "refused", "import": "sent",
                                                      "recover": "sent"}  # (sent, and refused: below)
            evil.close()
        assert httpx.get(url + "/api/v1/missions", headers=auth).json() == before  # nothing stored
        assert not list((tmp_path / "logs").glob("*.recovered.mcap"))

        pilot_page.close()  # the pilot's tab closes: the lease is free within 10 s, and said
        eventually(lambda: not httpx.get(url + "/api/v1/lease", headers=auth).json()["held"], 10,
                   "the lease released with the page")
        events = httpx.get(url + "/api/v1/events", headers=auth).json()
        assert any(e["kind"] == "lease" and "closed the page" in e["reason"] for e in events)
    assert browser.outside == []
