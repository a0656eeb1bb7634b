"""What the 3D view tells each page, read off the relayed viser stream as a page receives it:
its lights cast shadows by default, and none with `serve --no-shadows` (half of a frame's cost
where WebGL is drawn in software, as in the browser tests)."""

from __future__ import annotations

import time
from typing import Any

from websockets.sync.client import connect

from groundstation.programs.bench.ui import viser_messages
from groundstation.programs.bench.wsfuzz import VISER
from tests.stations import served


def _lights(url: str, within_s: float = 20.0) -> dict[str, Any]:
    """The first EnableLightsMessage a new page is sent."""
    with connect(url.replace("http://", "ws://") + "/", subprotocols=[VISER], open_timeout=30, max_size=None) as ws:
        deadline = time.monotonic() + within_s
        while (left := deadline - time.monotonic()) > 0:
            frame = ws.recv(timeout=left)
            if isinstance(frame, bytes):
                for message in viser_messages(frame):
                    if message.get("type") == "EnableLightsMessage":
                        return message
    raise AssertionError("no EnableLightsMessage reached the page")


def test_shadows_by_default_and_none_with_no_shadows(tmp_path) -> None:
    for run in ("a", "b"):
        (tmp_path / run).mkdir()
    with served(tmp_path / "a", shadows=True) as (url, _):
        assert _lights(url)["cast_shadow"] is True
    with served(tmp_path / "b") as (url, _):  # (the tests' stations: --no-shadows)
        lights = _lights(url)
        assert lights["cast_shadow"] is False and lights["enabled"] is True
