"""The Link pane: the radio's URI, connected or lost, loss, round trip, throughput and its share
of the Crazyradio's 250 kbps."""

from __future__ import annotations

import math

from groundstation.service.ui.cockpit import Cockpit, Now


class LinkPane:
    def __init__(self, cockpit: Cockpit) -> None:
        with cockpit.gui.add_folder("Link"):
            self.text = cockpit.gui.add_markdown("")

    def draw(self, now: Now) -> None:
        h, ev = now.health, now.link_event  # (the event: before the first health report)
        connected = h.connected if h else (ev.connected if ev else False)
        uri = h.uri if h else (ev.uri if ev else "")
        text = f"{uri} · **{'connected' if connected else 'LOST'}**"
        if h is not None:
            rtt = "" if math.isnan(h.rtt_ms) else f" · RTT {h.rtt_ms:.0f} ms"
            text += (f"  \nloss {h.loss_pct:.1f} %{rtt} · up {h.up_bps / 1000:.1f} / down {h.down_bps / 1000:.1f} kbps"
                     f" · {100 * h.radio_share:.0f} % of 250 kbps")
        self.text.content = text
