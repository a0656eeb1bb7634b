"""Codecs in protocols/: round trips, and garbage raising ProtocolError and nothing else."""

from __future__ import annotations

import random
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocols import appchannel as app
from protocols import control_lines as ctl
from protocols import crtp
from protocols.errors import ProtocolError
from protocols.logblocks import FAST, SLOW, LogType

u16 = st.integers(0, 0xFFFF)
messages = st.one_of(
    st.builds(app.MotorCommand, u16, st.integers(0, 255), u16, u16, u16, u16),
    st.builds(app.Arm, u16),
    st.builds(app.Disarm, u16),
    st.builds(app.EmergencyStop, u16),
    st.builds(app.FaultInject, st.integers(0, 4), st.sampled_from([0.0, 0.25, 0.5, 1.0])),
    st.builds(app.StatusReply, st.integers(0, 1), st.integers(0, 1), st.integers(0, 15), u16, u16),
)


@settings(max_examples=500, deadline=None)
@given(messages)
def test_app_messages_round_trip_within_the_mtu(msg: app.AppMessage) -> None:
    data = msg.encode()
    assert 1 <= len(data) <= app.MTU
    assert app.decode(data) == msg


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 0xFFFF), st.integers(0, 2**32 - 1), st.floats(-40.0, 200.0), st.floats(0.0, 127.5))
def test_thermal_frames_survive_chunking(frame_id: int, seed: int, coldest: float, span: float) -> None:
    """Within half a code step (at most 0.25 C: finer than the sensor's +-1 C) for any frame of up
    to a 127.5 C range, in 37 chunks."""
    frame = coldest + np.random.default_rng(seed).uniform(0.0, 1.0, app.THERMAL_SHAPE) * span
    chunks = app.thermal_chunks(frame_id, frame)
    assert len(chunks) == 37 and all(len(c.encode()) <= app.MTU for c in chunks)
    r = app.ThermalReassembler()
    decoded = [app.decode(c.encode()) for c in chunks]
    assert all(isinstance(c, app.ThermalFrameChunk) for c in decoded)
    out = [r.feed(c) for c in decoded if isinstance(c, app.ThermalFrameChunk)]
    assert all(o is None for o in out[:-1])
    last = out[-1]
    assert last is not None
    got_id, got = last
    step = max(span / 255.0, 0.001)
    assert got_id == frame_id and np.max(np.abs(got - frame)) <= step / 2 + 0.011  # (+ the 0.01 C of the floor)


def test_a_frame_wider_than_the_code_range_keeps_its_cold_end_and_clips_its_top() -> None:
    frame = np.full(app.THERMAL_SHAPE, 20.0)
    frame[0, 0] = 300.0  # a soldering iron in view
    r = app.ThermalReassembler()
    out = [r.feed(c) for c in app.thermal_chunks(1, frame)][-1]
    assert out is not None
    _, got = out
    assert np.all(np.abs(got[1:] - 20.0) <= 0.01) and got[0, 0] == pytest.approx(20.0 + 255 * app.THERMAL_MAX_STEP_C)


def test_a_frame_with_a_lost_or_corrupt_chunk_is_never_shown() -> None:
    frame = np.full(app.THERMAL_SHAPE, 21.5)
    chunks = app.thermal_chunks(7, frame)
    r = app.ThermalReassembler()
    for c in chunks[:-3] + chunks[-2:]:  # one lost ...
        assert r.feed(c) is None
    next_frame = app.thermal_chunks(8, frame)  # ... then the next frame starts
    bad = app.ThermalFrameChunk(8, 0, next_frame[0].count, next_frame[0].crc, bytes(len(next_frame[0].payload)))
    results = [r.feed(c) for c in [bad] + next_frame[1:]]
    assert all(x is None for x in results)  # corrupt payload: CRC fails
    assert r.dropped == 2


@settings(max_examples=300, deadline=None)
@given(
    st.floats(-2000, 2000),
    st.floats(-8, 8),
    st.integers(0, 65535),
    st.integers(-32768, 32767),
    st.integers(0, 255),
    u16,
)
def test_fast_log_block_round_trips_within_fp16(gz: float, acc: float, zr: int, dx: int, squal: int, seq: int) -> None:
    values = {
        "gyro.z": gz,
        "acc.x": acc,
        "acc.y": -acc,
        "acc.z": 1.0,
        "range.zrange": zr,
        "motion.deltaX": dx,
        "motion.deltaY": -dx if dx > -32768 else 0,
        "motion.squal": squal,
        "beavis.seq": seq,
    }
    data = FAST.encode(3, 123456, values)
    assert len(data) <= 30 and FAST.size <= 26
    block, ts, got = FAST.decode(data)
    assert (block, ts) == (3, 123456)
    for v in FAST.variables:
        tol = 1e-3 * max(1.0, abs(values[v.name])) if v.fetch == LogType.FP16 else 0
        assert abs(got[v.name] - values[v.name]) <= tol, v.name


def test_slow_block_fits_and_entry_types_follow_the_firmware() -> None:
    assert SLOW.size <= 26
    assert FAST.variables[0].entry_type == (7 << 4) | 8  # float stored, fp16 fetched


def test_crtp_headers_as_cflib_builds_them() -> None:
    assert crtp.header(crtp.Port.PLATFORM, crtp.PlatformChannel.APP) == 0xDE
    assert crtp.split_header(0xDE) == (13, 2)
    assert crtp.is_null(0xFF) and crtp.is_null(0xF3) and not crtp.is_null(0xDE)
    assert crtp.parse(crtp.packet(5, 2, b"\x01\x02")) == (5, 2, b"\x01\x02")
    with pytest.raises(ProtocolError, match="at most 30"):
        crtp.packet(5, 2, bytes(31))
    with pytest.raises(ProtocolError, match="port"):
        crtp.header(16, 0)


@pytest.mark.parametrize(
    "bad, message",
    [
        (b"", "1..30 bytes"),
        (b"\x7f\x00", "unknown app-channel message type 0x7f"),
        (b"\x01\x00", "MotorCommand takes 12 bytes"),
        (bytes([0x05, 9]) + np.float16(0.5).tobytes(), "motor must be 1..4"),
        (bytes([0x05, 1]) + np.float16(np.nan).tobytes(), "health must be within 0..1"),
        (bytes([0x20, 0, 0, 5, 5, 0, 0, 0, 0, 1]), "chunk index 5 of 5"),
    ],
)
def test_malformed_app_messages_name_the_problem(bad: bytes, message: str) -> None:
    with pytest.raises(ProtocolError, match=message):
        app.decode(bad)


def _only_protocol_errors(decoder, data: bytes) -> None:
    try:
        decoder(data)
    except ProtocolError:
        pass


def test_fuzz_random_bytes_raise_only_protocol_error_and_never_hang() -> None:
    """100k random inputs for each decoder; any other exception fails the test."""
    rnd = random.Random(2026)
    r = app.ThermalReassembler()

    def chunk_feed(data: bytes) -> None:
        msg = app.decode(data)
        if isinstance(msg, app.ThermalFrameChunk):
            r.feed(msg)

    decoders = (app.decode, chunk_feed, FAST.decode, SLOW.decode, crtp.parse)
    t0 = time.perf_counter()
    for _ in range(100_000):
        n = rnd.choice((0, 1, 2, rnd.randrange(0, 40)))
        data = rnd.randbytes(n)
        if rnd.random() < 0.3 and data:  # plausible type bytes reach deeper
            data = bytes([rnd.choice((0x01, 0x02, 0x05, 0x10, 0x20))]) + data[1:]
        for decode in decoders:
            _only_protocol_errors(decode, data)
    assert time.perf_counter() - t0 < 600  # a hang, not a speed check


@settings(max_examples=2000, deadline=None)
@given(st.binary(max_size=40))
def test_property_fuzz_app_decoder(data: bytes) -> None:
    _only_protocol_errors(app.decode, data)
    _only_protocol_errors(FAST.decode, data)


CONTROL_LINES = [ctl.Loss(0.1), ctl.Latency(25.0), ctl.Cut(2.0), ctl.Corrupt(0.5), ctl.Gust(1.5, -0.5, 3.0),
                 ctl.Obstacle(-1.0, 1.0, -0.5, 0.5, 1.0, 10.0), ctl.Walker(3, 2.0, -1.0, 90.0, 1.0),
                 ctl.Walker(4, 0.5, 0.5, 45.0, 0.0, 5.0), ctl.TruthRequest(), ctl.Quit()]


@pytest.mark.parametrize("cmd", CONTROL_LINES)
def test_emulator_control_lines_round_trip(cmd: ctl.SimCommand) -> None:
    assert ctl.parse(ctl.encode(cmd)) == cmd


@pytest.mark.parametrize("line, message", [
    ("", "empty"), ("warp 9", "unknown command 'warp'"), ("gust 1 2", "takes 3 number"),
    ("loss lots", "expected numbers"), ("cut nan", "finite"), ("truth 1", "takes 0 number"),
    ("person 1.5 0 0 0 1", "whole number"), ("person 1 0 0 0 9", "0..3 m/s"), ("person 1 0 0 0 1 -2", "walk of -2"),
])
def test_a_bad_control_line_names_the_problem(line: str, message: str) -> None:
    with pytest.raises(ProtocolError, match=message):
        ctl.parse(line)


def test_the_truth_line_round_trips_and_garbage_is_refused() -> None:
    truth = ctl.SimTruth((0.25, -1.5, 1.2), (0, 100, 65535, 7), True)
    assert ctl.SimTruth.decode(truth.encode()) == truth
    for bad in ("truth 1 2 3 4 5 6 7 2", "truth a b c 1 2 3 4 1", "truth", "nothing 1 2 3 4 5 6 7 1"):
        with pytest.raises(ProtocolError):
            ctl.SimTruth.decode(bad)


@settings(max_examples=500, deadline=None)
@given(st.text(max_size=80))
def test_property_fuzz_control_lines_raise_only_protocol_error(line: str) -> None:
    for decode in (ctl.parse, ctl.SimTruth.decode):
        try:
            decode(line)
        except ProtocolError:
            pass
