"""A link's share of a shared radio: each packet's turn on the air after those before it, at the
share's rate; a backlog of a quarter second at most, the rest lost as on a saturated radio."""

from __future__ import annotations

import time

import pytest

from firmware_bridge.udp_server import BACKLOG_S, RadioShare
from protocols.crtp import ESB_OVERHEAD_BYTES, RADIO_BPS


def test_packets_take_their_turns_at_the_shares_rate_and_past_the_backlog_are_lost() -> None:
    radio = RadioShare(1 / 3)
    air_s = 8 * (30 + ESB_OVERHEAD_BYTES) / (RADIO_BPS / 3)  # one 30-byte packet's turn: 3.8 ms
    t0 = time.monotonic()
    turns = [radio.turn(30) for _ in range(200)]  # (a burst far past what a quarter second carries)
    aired = [t for t in turns if t is not None]
    assert aired == sorted(aired)
    assert aired[1] - aired[0] == pytest.approx(air_s, rel=1e-6)
    assert len(aired) == pytest.approx(BACKLOG_S / air_s, abs=2)  # (what waits at most a quarter second)
    assert radio.over == 200 - len(aired) and aired[-1] - t0 <= BACKLOG_S + 2 * air_s
    with pytest.raises(ValueError, match="a radio share is in"):
        RadioShare(0.0)
