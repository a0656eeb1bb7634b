"""The topic bus: one type per topic, bounded queues that drop the oldest, asyncio delivery."""

from __future__ import annotations

import asyncio
import threading

import pytest

from groundstation.bus import Bus
from protocols.messages import LinkEvent, Telemetry


def _event(i: int) -> LinkEvent:
    return LinkEvent(i, "udp://x", True, "test")


def test_a_topic_carries_one_type() -> None:
    bus = Bus()
    bus.publish(_event(1))
    with pytest.raises(TypeError, match="carries LinkEvent"):
        bus.publish(Telemetry(0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 4.0, 0), LinkEvent.TOPIC)


def test_a_full_queue_drops_its_oldest_and_counts() -> None:
    bus = Bus()
    sub = bus.subscribe(LinkEvent.TOPIC, depth=3)
    for i in range(5):
        bus.publish(_event(i))
    assert [sub.get(0).t_ns for _ in range(3)] == [2, 3, 4] and sub.dropped == 2
    latest = bus.latest(LinkEvent.TOPIC)
    assert latest is not None and latest.t_ns == 4


def test_messages_published_from_another_thread_reach_asyncio() -> None:
    async def main() -> list[int]:
        bus = Bus()
        q = bus.subscribe_async(LinkEvent.TOPIC, asyncio.get_running_loop())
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
    bus.on(LinkEvent.TOPIC, lambda m: got.append(m.t_ns), interval_s=0.1)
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
    topics = {Telemetry.TOPIC, LinkEvent.TOPIC}
    sub = bus.subscribe_latest(topics, whole={LinkEvent.TOPIC}, wake=lambda: woken.append(1))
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
    return Telemetry(i, 0, 0, 0, 0, 1, 0, 0, 0, 0, 4.0, 0)


def test_an_inbox_refuses_when_full_and_hands_over_everything_before_its_close() -> None:
    from groundstation.bus import Inbox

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
