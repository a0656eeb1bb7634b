"""The emulated AI-deck: its front camera rendered from the vehicle's pose in a process of its own
(it must never take the flight clock's CPU), streamed as the deck's Wi-Fi image streamer streams
it, CPX packets over TCP to the one client the deck's ESP32 takes (protocols/cpx.py).

As the stock streamer, it sends only while a client is connected and starts each client at a
frame's header. `jpeg`: 324 x 324 frames as JPEG (format 1); `raw`: the stock example's 324 x 244
window as raw 8-bit pixels (format 0). Like the real deck it asks no token; it listens on loopback
only, and only where `sitl --camera-port` asked it to.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing as mp
import queue
import socket
import time
from dataclasses import dataclass, replace
from multiprocessing.sharedctypes import SynchronizedArray
from typing import Any, Literal

import cv2
import numpy as np

from firmware_bridge.front_camera import FrontCamera
from firmware_bridge.people import Person, Walk, person_like, straight_walk
from firmware_bridge.terrain import Box
from protocols import control_lines as ctl
from protocols import cpx
from protocols.scheduling import ordinary
from protocols.world import World, load

CameraFormat = Literal["jpeg", "raw"]
RAW_ROWS = 244  # the stock example's QVGA window of the 324 x 324 array (its middle rows)
JPEG_QUALITY = 85


@dataclass(frozen=True)
class DeckConfig:
    port: int = 0
    format: CameraFormat = "jpeg"
    rate_hz: float = 15.0
    world: str | None = None  # a world spec `protocols.world.load` takes
    seed: int = 0


def frame_bytes(img: np.ndarray, fmt: CameraFormat) -> tuple[cpx.ImageHeader, bytes]:
    """A rendered 324 x 324 frame as the streamer sends it."""
    if fmt == "raw":
        top = (img.shape[0] - RAW_ROWS) // 2
        data = np.ascontiguousarray(img[top:top + RAW_ROWS]).tobytes()
        return cpx.ImageHeader(img.shape[1], RAW_ROWS, 1, cpx.Format.RAW, len(data)), data
    ok, jpeg = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    if not ok:
        raise RuntimeError("OpenCV could not encode a frame as JPEG")
    return cpx.ImageHeader(img.shape[1], img.shape[0], 1, cpx.Format.JPEG, len(jpeg)), jpeg.tobytes()


class Deck:
    """The vehicle's side of the deck: the pose the firmware's clock hands over, the people and
    boxes put into the world, and the renderer's process."""

    def __init__(self, config: DeckConfig) -> None:
        ctx = mp.get_context("spawn")  # (the firmware runs threads: never fork them)
        self.pose: SynchronizedArray[float] = ctx.Array("d", 5)  # t, x, y, z, psi
        self._inbox: mp.Queue[Any] = ctx.Queue()
        parent, child = ctx.Pipe(duplex=False)
        self.process = ctx.Process(target=_serve, args=(config, self.pose, self._inbox, child), daemon=True,
                                   name="beavis-aideck")
        self.process.start()
        deadline = time.monotonic() + 30.0
        while not parent.poll(0.1):
            if not self.process.is_alive() or time.monotonic() > deadline:
                self.process.kill()
                raise OSError(f"the AI-deck's process did not start (exit code {self.process.exitcode})")
        answer = parent.recv()
        if isinstance(answer, str):
            raise OSError(answer)
        self.port: int = answer
        self.uri = f"tcp://127.0.0.1:{self.port}"

    def update(self, t: float, pos: np.ndarray, psi: float) -> None:
        with self.pose.get_lock():
            self.pose[:] = [t, float(pos[0]), float(pos[1]), float(pos[2]), psi]

    def put(self, what: ctl.Walker | Box) -> None:
        self._inbox.put(what)

    def stop(self) -> None:
        self.process.terminate()
        self.process.join(5.0)


def _serve(config: DeckConfig, pose: SynchronizedArray[float], inbox: mp.Queue[Any], started: Any) -> None:
    """The deck's process: listen, then stream to one client at a time until the parent goes."""
    ordinary()  # (the renderer keeps no deadline: never ahead of the vehicle's clock, which started it)
    try:
        listener = socket.create_server(("127.0.0.1", config.port), backlog=1)
    except OSError as exc:
        started.send(f"the AI-deck's camera cannot listen on 127.0.0.1:{config.port}: {exc}")
        return
    listener.settimeout(0.5)
    started.send(listener.getsockname()[1])
    world = World() if config.world is None else load(config.world)
    scene = _Scene(world, FrontCamera(world=world, rng=np.random.default_rng([config.seed, 1010])))
    parent = mp.parent_process()
    while parent is None or parent.is_alive():
        try:
            client, _ = listener.accept()
        except TimeoutError:
            scene.take(inbox, pose[0])
            continue
        with client:
            _stream(client, config, pose, inbox, scene, parent)


class _Scene:
    """What the camera sees apart from the vehicle: the world, its people and boxes."""

    def __init__(self, world: World, camera: FrontCamera) -> None:
        self.camera = camera
        self.people: dict[int, Person] = {}
        self.boxes: list[Box] = []
        self.t = 0.0
        self._rng = np.random.default_rng(4242)
        for roof in world.roofs:  # (a polygon roof drawn as its bounding box: the camera looks ahead)
            xs, ys = zip(*roof.corners(), strict=True)
            self.boxes.append(Box(min(xs), max(xs), min(ys), max(ys), roof.height_m, temp_c=roof.temp_c))

    def take(self, inbox: mp.Queue[Any], t: float) -> None:
        """What was put into the world since, placed from the vehicle's time t on."""
        self.t = t
        while True:
            try:
                what = inbox.get_nowait()
            except queue.Empty:
                return
            if isinstance(what, Box):
                self.boxes.append(replace(what, appears_s=self.t + what.appears_s,
                                          removed_s=self.t + what.removed_s))
            else:
                self.people[what.person_id] = self._walker(what)

    def _walker(self, w: ctl.Walker) -> Person:
        heading = math.radians(w.heading_deg)
        walk = (straight_walk((w.x, w.y), heading, w.length_m, w.speed_mps, self.t) if w.speed_mps > 0
                else Walk(((w.x, w.y),), 0.0, self.t, heading))
        known = self.people.get(w.person_id)
        if known is not None:
            return replace(known, walk=walk)
        return person_like(w.person_id, walk, self._rng)


def _stream(client: socket.socket, config: DeckConfig, pose: SynchronizedArray[float], inbox: mp.Queue[Any],
            scene: _Scene, parent: Any) -> None:
    """Frames to one client at the camera's rate until it goes (or the vehicle does)."""
    client.settimeout(2.0)
    period = 1.0 / config.rate_hz
    due = time.monotonic()
    while parent is None or parent.is_alive():
        with pose.get_lock():
            t, x, y, z, psi = pose[:]
        scene.take(inbox, t)
        img, _ = scene.camera.render((x, y, z), psi, t, list(scene.people.values()), scene.boxes)
        header, data = frame_bytes(img, config.format)
        wire = b"".join(p.encode() for p in cpx.image_packets(header, data))
        try:
            client.sendall(wire)
        except OSError:
            return
        due += period
        delay = due - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        else:
            due = time.monotonic()  # (behind: the next frame now, never a burst)
    with contextlib.suppress(OSError):
        client.shutdown(socket.SHUT_RDWR)
