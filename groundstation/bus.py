"""The topic bus: components publish typed messages under a topic name and subscribe by name.

Publishing never blocks and is safe from any thread (cflib calls back from its own threads).
A subscriber either runs a callback in the publisher's thread (the control loop: no hand-off on the
100 Hz path) or takes from a bounded queue that drops its oldest entry when full and counts the
drops (the recorder, the UI). One topic carries one message type.
"""

from __future__ import annotations

import asyncio
import queue
import threading
from collections.abc import Callable
from typing import Any


class Subscription:
    """A bounded queue of one topic's messages."""

    def __init__(self, topic: str, depth: int) -> None:
        self.topic = topic
        self.queue: queue.Queue = queue.Queue(maxsize=depth)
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


class Bus:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._types: dict[str, type] = {}
        self._callbacks: dict[str, list[Callable[[Any], None]]] = {}
        self._queues: dict[str, list[Subscription]] = {}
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
            every = list(self._all)
        for sub in subs:
            sub._put(msg)
        for cb in callbacks:
            cb(msg)
        for cb in every:
            cb(topic, msg)

    def on(self, topic: str, callback: Callable[[Any], None]) -> None:
        """Run `callback(msg)` in the publisher's thread for every message on `topic`."""
        with self._lock:
            self._callbacks.setdefault(topic, []).append(callback)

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

    def subscribe_async(self, topic: str, loop: "asyncio.AbstractEventLoop", depth: int = 256) -> "asyncio.Queue":
        """An asyncio.Queue fed from whatever thread publishes (via call_soon_threadsafe); when
        it is full the oldest message gives way."""
        q: asyncio.Queue = asyncio.Queue(maxsize=depth)

        def put(msg: Any) -> None:
            if q.full():
                q.get_nowait()
            q.put_nowait(msg)

        self.on(topic, lambda msg: loop.call_soon_threadsafe(put, msg))
        return q

    def latest(self, topic: str) -> Any | None:
        with self._lock:
            return self._latest.get(topic)
