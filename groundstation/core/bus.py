"""The topic bus: components publish typed messages and subscribe by message class (each class
names its topic, which is what the logs and the API call it), so a subscriber's type is checked.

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
from typing import Generic, TypeVar

from protocols.messages import Message

M = TypeVar("M", bound=Message)
Every = Callable[[str, Message], None]  # a callback of every topic's messages: (topic, message)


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


class Subscription(Generic[M]):
    """A bounded queue of one topic's messages."""

    def __init__(self, kind: type[M], depth: int) -> None:
        self.topic = kind.TOPIC
        self.queue: queue.Queue[M] = queue.Queue(maxsize=depth)
        self.dropped = 0

    def _put(self, msg: M) -> None:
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

    def get(self, timeout: float | None = None) -> M:
        """The next message (raises queue.Empty after `timeout`)."""
        return self.queue.get(timeout=timeout)

    def drain(self) -> list[M]:
        """Every message waiting, oldest first."""
        out: list[M] = []
        while True:
            try:
                out.append(self.queue.get_nowait())
            except queue.Empty:
                return out


class LatestSubscription:
    """The newest message of each of its topics since the last `take`; messages of its `whole`
    topics (events) are kept every one, in order, and `wake` runs in the publisher's thread when
    one arrives, so a reader that polls at its own rate still hears of events at once."""

    def __init__(self, kinds: Iterable[type[Message]], whole: Iterable[type[Message]] = (),
                 wake: Callable[[], None] | None = None, depth: int = 1000) -> None:
        self.topics = frozenset(k.TOPIC for k in kinds)
        self.whole = frozenset(k.TOPIC for k in whole) & self.topics
        self._wake = wake
        self._lock = threading.Lock()
        self._latest: dict[str, Message] = {}
        self._events: deque[tuple[str, Message]] = deque(maxlen=depth)

    def _put(self, topic: str, msg: Message) -> None:
        with self._lock:
            if topic in self.whole:
                self._events.append((topic, msg))
            else:
                self._latest[topic] = msg
        if topic in self.whole and self._wake is not None:
            self._wake()

    def take(self) -> list[tuple[str, Message]]:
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
        self._queue: queue.Queue[tuple[str, Message] | None] = queue.Queue(maxsize=depth)
        self._closed = False
        self.dropped = 0
        bus.on_every(self._offer)

    def _offer(self, topic: str, msg: Message) -> None:
        try:
            self._queue.put_nowait((topic, msg))
        except queue.Full:
            self.dropped += 1

    def take(self, timeout: float | None = None) -> list[tuple[str, Message]] | None:
        """What is waiting (up to `batch`), after up to `timeout` s for the first: [] if nothing
        came, None once closed and every message before the close taken."""
        if self._closed:
            return None
        try:
            item = self._queue.get(timeout=timeout)
        except queue.Empty:
            return []
        got: list[tuple[str, Message]] = []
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
    """Messages by class: `publish(msg)` hands a message to the subscribers of its class's topic."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._types: dict[str, type[Message]] = {}
        # (A topic's callbacks, queues and readers all take that topic's class: `on`, `subscribe`
        # and `latest` are typed by it, which these maps keyed by name cannot say.)
        self._callbacks: dict[str, list[Callable[[Message], None]]] = {}
        self._queues: dict[str, list[Subscription[Message]]] = {}
        self._latest_subs: dict[str, list[LatestSubscription]] = {}
        self._latest: dict[str, Message] = {}
        self._all: list[Every] = []

    def publish(self, msg: Message) -> None:
        topic = type(msg).TOPIC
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

    def on(self, kind: type[M], callback: Callable[[M], None], interval_s: float | None = None) -> Callable[[M], None]:
        """Run `callback(msg)` in the publisher's thread for every message of `kind`, or with
        `interval_s` at most once per interval of message time. Returns what `off` takes."""
        if interval_s is not None:
            every, inner = Interval(interval_s), callback

            def decimated(msg: M) -> None:
                if every.due(msg.t_ns):
                    inner(msg)

            callback = decimated
        with self._lock:
            self._callbacks.setdefault(kind.TOPIC, []).append(callback)  # type: ignore[arg-type]
        return callback

    def off(self, kind: type[M], callback: Callable[[M], None]) -> None:
        with self._lock:
            self._callbacks.get(kind.TOPIC, []).remove(callback)  # type: ignore[arg-type]

    def on_every(self, callback: Every) -> None:
        """Run `callback(topic, msg)` in the publisher's thread for every message on every topic
        (the recorder and the bridge out of the flight process; keep it quick)."""
        with self._lock:
            self._all.append(callback)

    def off_every(self, callback: Every) -> None:
        with self._lock:
            self._all.remove(callback)

    def topics(self) -> dict[str, type[Message]]:
        with self._lock:
            return dict(self._types)

    def subscribe(self, kind: type[M], depth: int = 256) -> Subscription[M]:
        sub = Subscription(kind, depth)
        with self._lock:
            self._queues.setdefault(kind.TOPIC, []).append(sub)  # type: ignore[arg-type]
        return sub

    def subscribe_latest(self, kinds: Iterable[type[Message]], whole: Iterable[type[Message]] = (),
                         wake: Callable[[], None] | None = None) -> LatestSubscription:
        """A LatestSubscription, primed with the last value of each topic so that a late joiner
        (a new browser tab) draws at once; `whole` topics start empty."""
        sub = LatestSubscription(kinds, whole, wake)
        with self._lock:
            for t in sub.topics:
                self._latest_subs.setdefault(t, []).append(sub)
                if t not in sub.whole and t in self._latest:
                    sub._latest[t] = self._latest[t]
        return sub

    def unsubscribe(self, sub: LatestSubscription | Subscription[M]) -> None:
        with self._lock:
            if isinstance(sub, Subscription):
                self._queues.get(sub.topic, []).remove(sub)  # type: ignore[arg-type]
                return
            for t in sub.topics:
                self._latest_subs[t].remove(sub)

    def subscribe_async(self, kind: type[M], loop: asyncio.AbstractEventLoop, depth: int = 256) -> asyncio.Queue[M]:
        """An asyncio.Queue fed from whatever thread publishes (via call_soon_threadsafe); when
        it is full the oldest message gives way."""
        q: asyncio.Queue[M] = asyncio.Queue(maxsize=depth)

        def put(msg: M) -> None:
            if q.full():
                q.get_nowait()
            q.put_nowait(msg)

        def hand_over(msg: M) -> None:
            loop.call_soon_threadsafe(put, msg)

        self.on(kind, hand_over)
        return q

    def latest(self, kind: type[M]) -> M | None:
        with self._lock:
            msg = self._latest.get(kind.TOPIC)
        # (publish keeps one class per topic, so the newest message of kind's topic is a kind)
        return msg if msg is None or isinstance(msg, kind) else None
