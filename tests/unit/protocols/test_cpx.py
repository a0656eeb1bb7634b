"""The AI-deck's CPX packets and image frames: the stock streamer's bytes, any split of the stream,
and garbage, truncated and oversized frames raising ProtocolError (with its reason) and nothing else,
with the frames after them still read."""

from __future__ import annotations

import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocols import cpx
from protocols.errors import ProtocolError

RAW_QVGA = cpx.ImageHeader(324, 244, 1, cpx.Format.RAW, 324 * 244)


def _wire(header: cpx.ImageHeader, data: bytes) -> bytes:
    return b"".join(p.encode() for p in cpx.image_packets(header, data))


def _frames(stream: bytes, pieces: list[int] | None = None) -> tuple[list[cpx.Image], list[str]]:
    """Frames and the reasons of what was dropped, the stream fed in `pieces` (sizes) or whole."""
    packets, assembler = cpx.PacketStream(), cpx.FrameAssembler()
    frames, dropped = [], []
    cuts = [0]
    for size in pieces or [len(stream)]:
        cuts.append(min(len(stream), cuts[-1] + size))
    cuts.append(len(stream))
    for a, b in zip(cuts, cuts[1:], strict=False):
        for packet in packets.feed(stream[a:b]):
            before = assembler.dropped.copy()
            image = assembler.add(packet)
            dropped += list((assembler.dropped - before).elements())
            if image is not None:
                frames.append(image)
    return frames, dropped


def _last_error(stream: bytes) -> str:
    assembler = cpx.FrameAssembler()
    for packet in cpx.PacketStream().feed(stream):
        assembler.add(packet)
    return assembler.last_error


def test_a_raw_qvga_frame_is_the_stock_streamers_bytes() -> None:
    """The header on the wire as the deck sends it, 77 packets of 1020 bytes and one of 516."""
    packets = cpx.image_packets(RAW_QVGA, bytes(RAW_QVGA.size))
    assert packets[0].encode() == bytes.fromhex("0d006305bc4401f4000100d0340100")
    assert [len(p.data) for p in packets[1:]] == [1020] * 77 + [516]
    assert all(p.encode()[2:4] == b"\x63\x05" for p in packets)  # GAP8 to the host, APP, last packet


@settings(max_examples=200, deadline=None)
@given(st.binary(min_size=1, max_size=5000), st.lists(st.integers(1, 3000), max_size=20))
def test_a_jpeg_frame_comes_through_whatever_pieces_the_socket_gives(data: bytes, pieces: list[int]) -> None:
    header = cpx.ImageHeader(324, 324, 1, cpx.Format.JPEG, len(data))
    frames, dropped = _frames(_wire(header, data) * 2, pieces)
    assert dropped == [] and frames == [cpx.Image(header, data)] * 2


def test_bad_magic_truncated_and_oversized_frames_are_dropped_and_the_next_one_read() -> None:
    good = cpx.ImageHeader(324, 324, 1, cpx.Format.JPEG, 3000)
    body = bytes(range(256)) * 12
    bad_magic = cpx.Packet(3, 4, cpx.Function.APP, b"\xbd" + good.encode()[1:]).encode()
    truncated = b"".join(p.encode() for p in cpx.image_packets(good, body[:3000])[:2])  # header + 1020 of 3000
    oversized = cpx.Packet(3, 4, cpx.Function.APP, cpx.HEADER.pack(cpx.MAGIC, 324, 324, 1, 1, 1 << 30)).encode()
    raw_wrong_size = cpx.Packet(3, 4, cpx.Function.APP, cpx.HEADER.pack(cpx.MAGIC, 324, 244, 1, 0, 999)).encode()
    stream = bad_magic + truncated + oversized + raw_wrong_size + _wire(good, body[:3000])
    frames, dropped = _frames(stream)
    assert dropped == ["bad_magic", "truncated", "oversized", "oversized"]
    assert "an image of 999 bytes for 324x244x1 (RAW) is refused" == _last_error(stream)
    assert frames == [cpx.Image(good, body[:3000])]


def test_data_where_a_header_must_be_is_skipped_until_one_comes() -> None:
    """A client that joins mid-frame: its first packets are another frame's data."""
    header = cpx.ImageHeader(324, 324, 1, cpx.Format.JPEG, 2500)
    wire = cpx.image_packets(header, bytes(2500))
    stream = b"".join(p.encode() for p in wire[2:]) + _wire(header, bytes(2500))
    frames, dropped = _frames(stream)
    assert dropped == ["not_a_header", "not_a_header"] and len(frames) == 1


@pytest.mark.parametrize(("wire", "reason", "words"), [
    (b"\x00\x00\x63\x05", "framing", "length 0"),
    (b"\xff\xff\x63\x05", "framing", "length 65535"),
    (b"\x0d\x00\x63\xc5", "framing", "version 3"),
])
def test_a_stream_that_lost_its_framing_says_so(wire: bytes, reason: str, words: str) -> None:
    with pytest.raises(ProtocolError, match=words) as caught:
        cpx.PacketStream().feed(wire + bytes(20))
    assert caught.value.reason == reason


def test_a_packet_is_never_empty_nor_over_the_deck_size() -> None:
    for data in (b"", bytes(cpx.MAX_DATA + 1)):
        with pytest.raises(ProtocolError):
            cpx.Packet(3, 4, cpx.Function.APP, data).encode()


def test_fuzz_garbage_raises_only_protocol_error_and_stays_bounded() -> None:
    """Random bytes, and real frames with bytes flipped: the stream raises only ProtocolError, the
    assembler nothing, and it never holds more than one frame's bound."""
    rng = random.Random(7)
    header = cpx.ImageHeader(324, 324, 1, cpx.Format.JPEG, 4000)
    real = _wire(header, bytes(4000))
    for i in range(3000):
        data = bytearray(real)
        if i % 2:
            data = bytearray(rng.getrandbits(8) for _ in range(rng.randrange(1, 200)))
        else:
            for _ in range(rng.randrange(1, 6)):
                data[rng.randrange(len(data))] = rng.getrandbits(8)
        packets, assembler = cpx.PacketStream(), cpx.FrameAssembler()
        try:
            for packet in packets.feed(bytes(data)):
                assembler.add(packet)
        except ProtocolError:
            pass
        assert len(assembler._data) <= cpx.MAX_FRAME_BYTES


def test_the_packets_before_lost_framing_are_handed_out_first() -> None:
    stream = cpx.PacketStream()
    good = cpx.Packet(3, 4, cpx.Function.APP, b"abc")
    assert stream.feed(good.encode() + b"\x01\x00\x63\x05") == [good]
    assert stream.broken is not None and stream.broken.reason == "framing"
    with pytest.raises(ProtocolError, match="length 1"):
        stream.feed(good.encode())
