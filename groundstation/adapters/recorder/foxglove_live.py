"""The live Foxglove bridge: the running station's bus over the Foxglove WebSocket protocol
(foxglove-sdk's server), so that Foxglove or Lichtblick shows a flight as it happens the way it
shows the recorded one.

It carries what the logs carry: every bus topic as JSON under the JSON Schema the recorder writes
(`beavis.<Class>`; the front camera's frames only as images, `AS_JSON`), and the Foxglove
well-known topics `FoxgloveView` derives (/tf, /scene, /camera/thermal/image, /camera/front and
its detections, /log), every frame of the camera for a client that watches it. Every topic is
advertised from the start, so a client sees them all at connect, before the flight publishes any.
A fleet's vehicles each have their own: `/b2/flight/state`, `/b2/tf` (room -> b2/beavis), and
so on, so that one Foxglove layout shows every balloon in one 3D panel and plots any of them.

It must never hold up the bus's publisher (in the API process, the flight process's bridge
reader): it takes messages from a bounded queue on its own thread, and a full queue drops the
message and counts it. Nothing is encoded for a channel no client subscribes to.

The Foxglove protocol has no authentication, and foxglove-sdk's server none to offer: the bridge
is read-only (no client publishing, parameters or services are advertised), and where it may
listen is `serve`'s decision (loopback unless --token)."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Mapping

import foxglove
from foxglove.channels import (
    CompressedImageChannel,
    FrameTransformChannel,
    GridChannel,
    ImageAnnotationsChannel,
    LogChannel,
    RawImageChannel,
    SceneUpdateChannel,
)

from groundstation.adapters.recorder.foxglove import (
    FRONT_ANNOTATIONS,
    FRONT_IMAGE,
    LOG,
    SCENE,
    SURVEY_LAYERS,
    TF,
    THERMAL_IMAGE,
    FoxgloveView,
)
from groundstation.adapters.recorder.foxglove_door import LegacyDoor
from groundstation.adapters.recorder.logfile import LogClock
from groundstation.core.bus import Bus, Inbox
from groundstation.core.config import BALLOON_DIAMETER_M
from protocols.json_types import JsonObject
from protocols.messages import TOPICS, Message, MissionStatus, ThermalFrame, as_json, encode_json, json_schema

SUBPROTOCOL = "foxglove.sdk.v1"  # what foxglove-sdk 0.30's server accepts; foxglove_door.py adds foxglove.websocket.v1
BACKLOG = 1024  # outgoing messages the server buffers per client (it drops a slow client's oldest)


class BridgeError(Exception):
    """The bridge could not start (the port taken, the address not this machine's)."""


def _json_channel(context: foxglove.Context, topic: str, cls: type) -> foxglove.Channel:
    schema = foxglove.Schema(name=f"beavis.{cls.__name__}", encoding="jsonschema",
                             data=json.dumps(json_schema(cls)).encode())
    return foxglove.Channel(topic, schema=schema, message_encoding="json", context=context)


def _typed_channels(context: foxglove.Context, ns: str) -> JsonObject:
    kinds = {TF: FrameTransformChannel, SCENE: SceneUpdateChannel, THERMAL_IMAGE: RawImageChannel, LOG: LogChannel,
             FRONT_IMAGE: CompressedImageChannel, FRONT_ANNOTATIONS: ImageAnnotationsChannel,
             **{topic: GridChannel for topic, _ in SURVEY_LAYERS.values()}}
    return {ns + topic: kind(ns + topic, context=context) for topic, kind in kinds.items()}


class _Feed:
    """One vehicle's bus into the bridge: its queue, its scene's state (trail, mission) and where
    its topics live (`ns`, "" for a single vehicle's)."""

    def __init__(self, vehicle: str, bus: Bus, view: FoxgloveView, depth: int) -> None:
        self.vehicle, self.ns, self.view = vehicle, f"/{vehicle}" if vehicle else "", view
        self.inbox = Inbox(bus, depth)
        self.mission_id: str | None = None


class LiveBridge:
    """The bus, live, on a Foxglove WebSocket server at `host`:`port` (0 picks a free port)."""

    def __init__(self, buses: Bus | Mapping[str, Bus], host: str = "127.0.0.1", port: int = 8765,
                 balloon_diameter_m: float = BALLOON_DIAMETER_M,
                 mission_json: Callable[[str, str], str] | None = None, depth: int = 10_000,
                 name: str = "beavis-gs") -> None:
        """`buses`: one bus, its topics as the logs name them; or each vehicle's (id: bus), its
        topics and frames under its id. `mission_json(vehicle, id)`: the mission a MissionStatus
        names, as JSON, for /scene (called on the bridge's thread; a failure leaves the mission out
        of the scene, never the bridge)."""
        feeds = {"": buses} if isinstance(buses, Bus) else dict(buses)
        self.host = host
        self.clock = LogClock()
        self._mission_json = mission_json
        self._context = foxglove.Context()
        self._json: dict[str, foxglove.Channel] = {}
        self._typed: JsonObject = {}
        for vehicle in feeds:
            ns = f"/{vehicle}" if vehicle else ""
            self._json |= {ns + t: _json_channel(self._context, ns + t, c) for t, c in TOPICS.items() if as_json(c)}
            self._typed |= _typed_channels(self._context, ns)
        try:  # (the SDK's server on a loopback port of its own, behind the door that takes both names)
            self._server = foxglove.start_server(name=name, host="127.0.0.1", port=0, context=self._context,
                                                 capabilities=[], message_backlog_size=BACKLOG)
        except RuntimeError as exc:
            self._close_channels()
            raise BridgeError(f"cannot serve Foxglove: {exc}") from None
        try:
            self._door = LegacyDoor(host, port, self._server.port)
        except OSError as exc:
            self._server.stop()
            self._close_channels()
            raise BridgeError(f"cannot serve Foxglove on {host}:{port}: {exc.strerror or exc}") from None
        self.port = self._door.port
        self.sent = 0  # messages logged to at least one subscribed client
        self.failed = 0  # messages that could not be converted or sent
        # (live: every camera frame, for whoever watches; a thread per vehicle, as each bus is its flight's)
        self._feeds = [_Feed(vehicle, bus, FoxgloveView(balloon_diameter_m, camera_fps=None, frames=vehicle), depth)
                       for vehicle, bus in feeds.items()]
        self._threads = [threading.Thread(target=self._run, args=(feed,), name=f"foxglove-bridge{feed.ns}",
                                          daemon=True) for feed in self._feeds]
        for thread in self._threads:
            thread.start()

    @property
    def url(self) -> str:
        """Where a Foxglove client connects (ws://, the host as bound)."""
        shown = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{shown}:{self.port}"

    @property
    def dropped(self) -> int:
        """Messages the full queues refused."""
        return sum(feed.inbox.dropped for feed in self._feeds)

    def _run(self, feed: _Feed) -> None:
        while (got := feed.inbox.take()) is not None:
            for topic, msg in got:
                try:
                    self._send(feed, feed.ns + topic, msg)
                except Exception:  # noqa: BLE001 - one bad message must not end the live view
                    self.failed += 1

    def _send(self, feed: _Feed, topic: str, msg: Message) -> None:
        t_ns = getattr(msg, "t_ns", None)
        log_time = self.clock.wall_ns(t_ns if isinstance(t_ns, int) else time.monotonic_ns())
        channel = self._json.get(topic)
        if channel is None and as_json(type(msg)):  # (a topic outside TOPICS: advertised when it first appears)
            channel = self._json[topic] = _json_channel(self._context, topic, type(msg))
        logged = channel is not None and channel.has_sinks()
        if channel is not None and logged:
            channel.log(encode_json(msg), log_time=log_time)
        if isinstance(msg, MissionStatus) and msg.mission_id and msg.mission_id != feed.mission_id:
            self._note_mission(feed, msg.mission_id)
        if isinstance(msg, ThermalFrame) and not self._typed[feed.ns + THERMAL_IMAGE].has_sinks():
            return  # (the colour map is the costly conversion: only for a watcher)
        for ftopic, fmsg in feed.view.convert(msg, log_time):  # (always: the scene's trail needs every state)
            typed = self._typed[feed.ns + ftopic]
            if typed.has_sinks():
                typed.log(fmsg, log_time=log_time)
                logged = True
        self.sent += logged

    def _note_mission(self, feed: _Feed, mission_id: str) -> None:
        feed.mission_id = mission_id
        if self._mission_json is None:
            return
        try:
            feed.view.set_mission(self._mission_json(feed.vehicle, mission_id))
        except Exception:  # noqa: BLE001 - the scene goes on without the plan
            pass

    def _close_channels(self) -> None:
        for ch in [*self._json.values(), *self._typed.values()]:
            ch.close()

    def close(self) -> None:
        """Stop taking messages, send what is queued, and stop the server (clients are disconnected)."""
        for feed in self._feeds:
            feed.inbox.close()
        for thread in self._threads:
            thread.join(timeout=10.0)
        self._door.close()
        self._server.stop()
        self._close_channels()
