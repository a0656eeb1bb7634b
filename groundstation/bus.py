"""The topic bus: components publish typed messages under a topic name and subscribe by name.

Publishing never blocks and is safe from any thread (cflib calls back from its own threads). A
subscriber either runs a callback in the publisher's thread (the control loop: no hand-off on the
100 Hz path), optionally at most once per interval of message time (PX4's SubscriptionInterval:
a 10 Hz consumer of a 100 Hz topic), or takes from a bounded queue that drops its oldest entry
when full and counts the drops (the recorder), or takes the newest message of each of a set of
topics whenever it is ready (a UI pane, a WebSocket client). One topic carries one message type.
"""

from __future__ import annotations

import asyncio
import queue
import threading
from collections import deque
from collections.abc import Callable, Iterable
from typing import Any


class Interval:
    """Lets a message through at most once per `period_s` of its own time (`t_ns`), keeping the
    phase so that the average rate is exactly 1 / period_s (PX4's SubscriptionInterval)."""

    def __init__(self, period_s: float) -> None:
        self.period_ns = round(period_s * 1e9)
        self._last: int | None = None

    def due(self, t_ns: int) -> bool:
        last = self._last
        if last is not None and t_ns - last < self.period_ns:
            return False
        # Keep the phase, unless a gap left it more than a period behind.
        self._last = t_ns if last is None or t_ns - last >= 2 * self.period_ns else last + self.period_ns
        return True


class Subscription:
    """A bounded queue of one topic's messages."""

    def __init__(self, topic: str, depth: int) -> None:
        self.topic = topic
        self.queue: queue.Queue[Any] = queue.Queue(maxsize=depth)
        self.dropped = 0

    def _put(self, msg: Any) -> None:
        while True:
            try:
                self.queue.put_nowait(msg)
                return
            except queue.Full:
                try:
                    self.queue.get_nowait()
                    self.dropped += 1
                except queue.Empty:
                    pass

    def get(self, timeout: float | None = None) -> Any:
        """The next message (raises queue.Empty after `timeout`)."""
        return self.queue.get(timeout=timeout)

    def drain(self) -> list[Any]:
        """Every message waiting, oldest first."""
        out = []
        while True:
            try:
                out.append(self.queue.get_nowait())
            except queue.Empty:
                return out


class LatestSubscription:
    """The newest message of each of its topics since the last `take`; messages of its `whole`
    topics (events) are kept every one, in order, and `wake` runs in the publisher's thread when
    one arrives, so a reader that polls at its own rate still hears of events at once."""

    def __init__(self, topics: Iterable[str], whole: Iterable[str] = (), wake: Callable[[], None] | None = None,
                 depth: int = 1000) -> None:
        self.topics = frozenset(topics)
        self.whole = frozenset(whole) & self.topics
        self._wake = wake
        self._lock = threading.Lock()
        self._latest: dict[str, Any] = {}
        self._events: deque[tuple[str, Any]] = deque(maxlen=depth)

    def _put(self, topic: str, msg: Any) -> None:
        with self._lock:
            if topic in self.whole:
                self._events.append((topic, msg))
            else:
                self._latest[topic] = msg
        if topic in self.whole and self._wake is not None:
            self._wake()

    def take(self) -> list[tuple[str, Any]]:
        """What arrived since the last take: the events in order, then the newest of each topic."""
        with self._lock:
            out = list(self._events)
            self._events.clear()
            latest, self._latest = self._latest, {}
        return out + list(latest.items())


class Inbox:
    """Every message of every topic, for a consumer on a thread of its own (the recorder, the live
    Foxglove bridge): the publisher never waits, a full queue refuses the message and counts it,
    and the consumer takes what is waiting in batches."""

    def __init__(self, bus: Bus, depth: int, batch: int = 256) -> None:
        self.bus, self.batch = bus, batch
        self._queue: queue.Queue[tuple[str, Any] | None] = queue.Queue(maxsize=depth)
        self._closed = False
        self.dropped = 0
        bus.on_every(self._offer)

    def _offer(self, topic: str, msg: Any) -> None:
        try:
            self._queue.put_nowait((topic, msg))
        except queue.Full:
            self.dropped += 1

    def take(self, timeout: float | None = None) -> list[tuple[str, Any]] | None:
        """What is waiting (up to `batch`), after up to `timeout` s for the first: [] if nothing
        came, None once closed and every message before the close taken."""
        if self._closed:
            return None
        try:
            item = self._queue.get(timeout=timeout)
        except queue.Empty:
            return []
        got: list[tuple[str, Any]] = []
        while item is not None:
            got.append(item)
            if len(got) >= self.batch:
                return got
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                return got
        self._closed = True
        return got

    def close(self) -> None:
        """No more messages: the consumer takes what was waiting, then None."""
        self.bus.off_every(self._offer)
        self._queue.put(None)


class Bus:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._types: dict[str, type] = {}
        self._callbacks: dict[str, list[Callable[[Any], None]]] = {}
        self._queues: dict[str, list[Subscription]] = {}
        self._latest_subs: dict[str, list[LatestSubscription]] = {}
        self._latest: dict[str, Any] = {}
        self._all: list[Callable[[str, Any], None]] = []

    def publish(self, msg: Any, topic: str | None = None) -> None:
        topic = topic or type(msg).TOPIC
        with self._lock:
            known = self._types.setdefault(topic, type(msg))
            if known is not type(msg):
                raise TypeError(f"topic {topic} carries {known.__name__}, not {type(msg).__name__}")
            self._latest[topic] = msg
            callbacks = list(self._callbacks.get(topic, ()))
            subs = list(self._queues.get(topic, ()))
            latest_subs = list(self._latest_subs.get(topic, ()))
            every = list(self._all)
        for sub in subs:
            sub._put(msg)
        for lsub in latest_subs:
            lsub._put(topic, msg)
        for cb in callbacks:
            cb(msg)
        for cb_all in every:
            cb_all(topic, msg)

    def on(self, topic: str, callback: Callable[[Any], None], interval_s: float | None = None) -> Callable[[Any], None]:
        """Run `callback(msg)` in the publisher's thread for every message on `topic`, or with
        `interval_s` at most once per interval of message time. Returns what `off` takes."""
        if interval_s is not None:
            every, inner = Interval(interval_s), callback

            def decimated(msg: Any) -> None:
                if every.due(msg.t_ns):
                    inner(msg)

            callback = decimated
        with self._lock:
            self._callbacks.setdefault(topic, []).append(callback)
        return callback

    def off(self, topic: str, callback: Callable[[Any], None]) -> None:
        with self._lock:
            self._callbacks.get(topic, []).remove(callback)

    def on_every(self, callback: Callable[[str, Any], None]) -> None:
        """Run `callback(topic, msg)` in the publisher's thread for every message on every topic
        (the recorder and the bridge out of the flight process; keep it quick)."""
        with self._lock:
            self._all.append(callback)

    def off_every(self, callback: Callable[[str, Any], None]) -> None:
        with self._lock:
            self._all.remove(callback)

    def topics(self) -> dict[str, type]:
        with self._lock:
            return dict(self._types)

    def subscribe(self, topic: str, depth: int = 256) -> Subscription:
        sub = Subscription(topic, depth)
        with self._lock:
            self._queues.setdefault(topic, []).append(sub)
        return sub

    def subscribe_latest(self, topics: Iterable[str], whole: Iterable[str] = (),
                         wake: Callable[[], None] | None = None) -> LatestSubscription:
        """A LatestSubscription, primed with the last value of each topic so that a late joiner
        (a new browser tab) draws at once; `whole` topics start empty."""
        sub = LatestSubscription(topics, whole, wake)
        with self._lock:
            for t in sub.topics:
                self._latest_subs.setdefault(t, []).append(sub)
                if t not in sub.whole and t in self._latest:
                    sub._latest[t] = self._latest[t]
        return sub

    def unsubscribe(self, sub: LatestSubscription | Subscription) -> None:
        with self._lock:
            if isinstance(sub, Subscription):
                self._queues.get(sub.topic, []).remove(sub)
                return
            for t in sub.topics:
                self._latest_subs[t].remove(sub)

    def subscribe_async(self, topic: str, loop: asyncio.AbstractEventLoop, depth: int = 256) -> asyncio.Queue[Any]:
        """An asyncio.Queue fed from whatever thread publishes (via call_soon_threadsafe); when
        it is full the oldest message gives way."""
        q: asyncio.Queue[Any] = asyncio.Queue(maxsize=depth)

        def put(msg: Any) -> None:
            if q.full():
                q.get_nowait()
            q.put_nowait(msg)

        def hand_over(msg: Any) -> None:
            loop.call_soon_threadsafe(put, msg)

        self.on(topic, hand_over)
        return q

    def latest(self, topic: str) -> Any | None:
        with self._lock:
            return self._latest.get(topic)
