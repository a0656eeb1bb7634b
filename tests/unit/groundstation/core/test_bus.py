"""The topic bus: one type per topic, bounded queues that drop the oldest, asyncio delivery."""

from __future__ import annotations

import asyncio
import threading
from dataclasses import dataclass
from typing import ClassVar

import pytest

from groundstation.core.bus import Bus
from protocols.messages import LinkEvent, Telemetry


def _event(i: int) -> LinkEvent:
    return LinkEvent(t_ns=i, uri="udp://x", connected=True, reason="test")


@dataclass(frozen=True, kw_only=True)
class _Impostor:
    TOPIC: ClassVar[str] = LinkEvent.TOPIC
    t_ns: int


def test_a_topic_carries_one_type_and_a_subscriber_gets_its_class() -> None:
    bus = Bus()
    got: list[LinkEvent] = []
    bus.on(LinkEvent, got.append)
    bus.publish(_event(1))
    with pytest.raises(TypeError, match="carries LinkEvent"):
        bus.publish(_Impostor(t_ns=2))
    assert [type(m) for m in got] == [LinkEvent] and bus.latest(LinkEvent) == _event(1)


def test_a_full_queue_drops_its_oldest_and_counts() -> None:
    bus = Bus()
    sub = bus.subscribe(LinkEvent, depth=3)
    for i in range(5):
        bus.publish(_event(i))
    assert [sub.get(0).t_ns for _ in range(3)] == [2, 3, 4] and sub.dropped == 2
    latest = bus.latest(LinkEvent)
    assert latest is not None and latest.t_ns == 4


def test_messages_published_from_another_thread_reach_asyncio() -> None:
    async def main() -> list[int]:
        bus = Bus()
        q = bus.subscribe_async(LinkEvent, asyncio.get_running_loop())
        def publish_ten() -> None:
            for i in range(10):
                bus.publish(_event(i))

        t = threading.Thread(target=publish_ten)
        t.start()
        got = [(await asyncio.wait_for(q.get(), 2.0)).t_ns for _ in range(10)]
        t.join()
        return got

    assert asyncio.run(main()) == list(range(10))


def test_an_interval_subscription_keeps_the_rate_of_message_time_and_its_phase() -> None:
    bus = Bus()
    got: list[int] = []
    bus.on(LinkEvent, lambda m: got.append(m.t_ns), interval_s=0.1)
    jitter = [0, 3, -2, 1, 4, -4, 2, 0, -1, 3]  # ms: 100 Hz ticks that arrive unevenly
    for k in range(300):
        bus.publish(_event(k * 10_000_000 + jitter[k % 10] * 1_000_000))
    assert len(got) == 30  # 10 Hz exactly, over 3 s
    assert all(95e6 <= b - a <= 105e6 for a, b in zip(got, got[1:], strict=False))
    bus.publish(_event(10_000_000_000))  # after a gap it starts afresh
    bus.publish(_event(10_050_000_000))
    assert got[-1] == 10_000_000_000


def test_a_latest_subscription_gives_the_newest_of_each_topic_and_every_event() -> None:
    bus = Bus()
    bus.publish(_telemetry(0))  # before it subscribed: a late joiner gets it at once
    woken: list[int] = []
    sub = bus.subscribe_latest([Telemetry, LinkEvent], whole=[LinkEvent], wake=lambda: woken.append(1))
    for i in range(1, 5):
        bus.publish(_telemetry(i))
        bus.publish(_event(i))
    got = sub.take()
    assert [m.t_ns for t, m in got if t == LinkEvent.TOPIC] == [1, 2, 3, 4] and len(woken) == 4
    assert [m.t_ns for t, m in got if t == Telemetry.TOPIC] == [4]
    assert sub.take() == []
    bus.unsubscribe(sub)
    bus.publish(_event(9))
    assert sub.take() == []


def _telemetry(i: int) -> Telemetry:
    return Telemetry(t_ns=i, t_vehicle_ms=0, gyro_z_dps=0, acc_x_g=0, acc_y_g=0, acc_z_g=1, zrange_mm=0, flow_dx=0,
                     flow_dy=0, flow_squal=0, vbat_v=4.0, last_seq=0)


def test_an_inbox_refuses_when_full_and_hands_over_everything_before_its_close() -> None:
    from groundstation.core.bus import Inbox

    bus = Bus()
    inbox = Inbox(bus, depth=5, batch=3)
    for i in range(7):
        bus.publish(_event(i))
    assert inbox.dropped == 2  # the newest refused, counted; the publisher never waited
    batches = [inbox.take(0), inbox.take(0)]
    assert [[m.t_ns for _, m in b or []] for b in batches] == [[0, 1, 2], [3, 4]]  # in batches, in order
    assert inbox.take(0) == []  # (nothing waits)
    bus.publish(_event(7))
    inbox.close()
    bus.publish(_event(8))  # after the close: not taken
    taken = inbox.take(0)
    assert taken is not None and [m.t_ns for _, m in taken] == [7]
    assert inbox.take(0) is None
