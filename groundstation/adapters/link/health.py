"""The link's health as cfclient's link tab and QGroundControl's link indicator show it: packets
and bytes each way over the last second, the 100 Hz samples that never came (from the vehicle's
own timestamps), the round trip of a motor command to the telemetry that names it, and the share
of the radio's 250 kbps the traffic takes. Published as `LinkHealth` once a second and at once when
the link goes or comes back.
"""

from __future__ import annotations

import time
from dataclasses import replace

from protocols.crtp import ESB_OVERHEAD_BYTES, RADIO_BPS
from protocols.messages import LinkHealth

FAST_PERIOD_MS = 10.0  # the 100 Hz block, whose timestamps count what is missing
SENT_REMEMBERED = 512  # motor commands waiting for the telemetry that names them


class LinkCounters:
    """The current second's traffic; `report` closes it."""

    def __init__(self) -> None:
        self.last: LinkHealth | None = None
        self._rtt_ms = float("nan")
        self._sent_at: dict[int, int] = {}
        self._last_ts: int | None = None
        self._fresh()

    def _fresh(self) -> None:
        self.up = self.down = self.up_bytes = self.down_bytes = self.missing = 0

    def sent(self, size: int, seq: int | None = None) -> None:
        """A packet of `size` bytes (port header included) went up; `seq`: a motor command's."""
        self.up += 1
        self.up_bytes += size
        if seq is not None:
            if len(self._sent_at) > SENT_REMEMBERED:
                self._sent_at.clear()
            self._sent_at[seq] = time.monotonic_ns()

    def received(self, size: int) -> None:
        self.down += 1
        self.down_bytes += size

    def sample(self, t_vehicle_ms: int, last_seq: int, now_ns: int) -> None:
        """A 100 Hz sample came, stamped `t_vehicle_ms`, naming the last motor command the vehicle had."""
        if self._last_ts is not None:
            self.missing += max(0, round((t_vehicle_ms - self._last_ts) / FAST_PERIOD_MS) - 1)
        self._last_ts = t_vehicle_ms
        sent = self._sent_at.pop(last_seq, None)
        if sent is not None:
            self._rtt_ms = (now_ns - sent) / 1e6

    def reconnected(self) -> None:
        """A new connection: the vehicle's timestamps count afresh."""
        self._last_ts = None

    def report(self, uri: str, connected: bool) -> LinkHealth:
        """The second just ended, and a new one begun."""
        expected = self.down + self.missing
        radio_bits = (self.up_bytes + self.down_bytes + ESB_OVERHEAD_BYTES * (self.up + self.down)) * 8
        self.last = LinkHealth(t_ns=time.monotonic_ns(), uri=uri, connected=connected, up_pps=self.up,
                               down_pps=self.down, up_bps=8 * self.up_bytes, down_bps=8 * self.down_bytes,
                               loss_pct=100.0 * self.missing / expected if expected else 0.0, rtt_ms=self._rtt_ms,
                               radio_share=radio_bits / RADIO_BPS)
        self._fresh()
        return self.last

    def changed(self, uri: str, connected: bool, now_ns: int) -> LinkHealth | None:
        """The last report with the link's new state (a loss is news now, not at the next report:
        the rates stay the last second's); None before the first report."""
        if self.last is None:
            return None
        self.last = replace(self.last, t_ns=now_ns, uri=uri, connected=connected)
        return self.last
