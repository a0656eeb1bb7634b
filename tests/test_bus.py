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
    assert bus.latest(LinkEvent.TOPIC).t_ns == 4


def test_messages_published_from_another_thread_reach_asyncio() -> None:
    async def main() -> list[int]:
        bus = Bus()
        q = bus.subscribe_async(LinkEvent.TOPIC, asyncio.get_running_loop())
        t = threading.Thread(target=lambda: [bus.publish(_event(i)) for i in range(10)])
        t.start()
        got = [(await asyncio.wait_for(q.get(), 2.0)).t_ns for _ in range(10)]
        t.join()
        return got

    assert asyncio.run(main()) == list(range(10))
