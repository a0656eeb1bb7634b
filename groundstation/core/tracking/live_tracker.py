"""The person detector and the tracker on the live station: the bus's front-camera frames to the
detector on a thread of its own, the tracks after each frame back on the bus as `Detections`.

Never in the 100 Hz loop's way: a frame that comes while the detector is busy replaces the one
waiting (counted in `skipped`), nothing queues, and OpenCV's work runs with the GIL released. With
no target asked for, the detector runs at IDLE_HZ (the camera pane's boxes); with one, on every
frame. The pilot's choice comes as a `TrackRequest`: the largest person (found again, the largest
then, whenever the target is lost) or the one clicked (never swapped for another).
"""

from __future__ import annotations

import threading
import time

from groundstation.core.bus import Bus
from groundstation.core.front_image import pixels
from groundstation.core.tracking.detector import Detection, HogDetector, PersonDetector, timed
from groundstation.core.tracking.tracker import BoxTracker
from protocols.messages import Detections, FrontFrame, TrackRequest

IDLE_HZ = 5.0


def detections_message(frame: FrontFrame, detector: str, ms: float, found: list[Detection], tracker: BoxTracker,
                       skipped: int) -> Detections:
    """One frame's detections and the confirmed tracks after it, as the bus carries them."""
    tracks = [tr for tr in tracker.tracks if tr.confirmed]
    boxes = [d.box for d in found]
    track_boxes = [tr.box for tr in tracks]
    return Detections(
        t_ns=time.monotonic_ns(), frame_id=frame.frame_id, frame_t_ns=frame.t_ns, width=frame.width,
        height=frame.height, detector=detector, detector_ms=round(ms, 2),
        det_x0=tuple(b[0] for b in boxes), det_y0=tuple(b[1] for b in boxes), det_x1=tuple(b[2] for b in boxes),
        det_y1=tuple(b[3] for b in boxes), det_score=tuple(round(d.score, 3) for d in found),
        track_id=tuple(tr.track_id for tr in tracks), track_x0=tuple(b[0] for b in track_boxes),
        track_y0=tuple(b[1] for b in track_boxes), track_x1=tuple(b[2] for b in track_boxes),
        track_y1=tuple(b[3] for b in track_boxes),
        track_unseen_s=tuple(round(frame.t_ns / 1e9 - tr.last_seen_s, 3) for tr in tracks),
        target_id=tracker.target_id, skipped=skipped)


class LiveTracker:
    """From `start` until `stop`: frames in, Detections out."""

    def __init__(self, bus: Bus, detector: PersonDetector | None = None) -> None:
        self.bus = bus
        self.detector = detector or HogDetector()
        self.tracker = BoxTracker()
        self.skipped = 0
        self._waiting: FrontFrame | None = None
        self._requests: list[TrackRequest] = []
        self._last_run = 0.0
        self._mode: str | None = None  # "largest" (found again whenever lost) or "at" (the one clicked)
        self._cv = threading.Condition()
        self._stop = False
        self._thread = threading.Thread(target=self._run, name="person-tracker", daemon=True)
        bus.on(FrontFrame, self._on_frame)
        bus.on(TrackRequest, self._on_request)

    def start(self) -> LiveTracker:
        self._thread.start()
        return self

    def stop(self) -> None:
        with self._cv:
            self._stop = True
            self._cv.notify()
        self._thread.join(timeout=5.0)

    def _on_frame(self, frame: FrontFrame) -> None:
        with self._cv:
            if self._waiting is not None:
                self.skipped += 1
            self._waiting = frame
            self._cv.notify()

    def _on_request(self, request: TrackRequest) -> None:
        with self._cv:
            self._requests.append(request)

    def _run(self) -> None:
        while True:
            with self._cv:
                self._cv.wait_for(lambda: self._stop or self._waiting is not None)
                if self._stop:
                    return
                frame, self._waiting = self._waiting, None
                requests, self._requests = self._requests, []
            assert frame is not None
            now = time.monotonic()
            if self._mode is None and not requests and now - self._last_run < 1.0 / IDLE_HZ:
                continue
            self._last_run = now
            self._frame(frame, requests)

    def _frame(self, frame: FrontFrame, requests: list[TrackRequest]) -> None:
        image = pixels(frame.format, frame.width, frame.height, frame.data)
        if image is None:
            return
        t_s = frame.t_ns / 1e9
        found, ms = timed(self.detector, image, *self.tracker.search(t_s))
        self.tracker.update(t_s, found)
        for r in requests:
            self._mode = None if r.choose == "stop" else r.choose
            self.tracker.target_id = None
            if r.choose == "at":
                self.tracker.choose_at(r.u_px, r.v_px)
        if self._mode == "largest" and self.tracker.target_id is None:
            self.tracker.choose_largest()
        self.bus.publish(detections_message(frame, self.detector.name, ms, found, self.tracker, self.skipped))
