"""People followed from frame to frame: a Kalman filter per person over the box's centre and height
and their rates (OpenCV's `cv2.KalmanFilter`, constant velocity), detections given to the tracks
they overlap most (greedy by IoU, as SORT does for a handful of people), so that a missed frame
does not lose the person and a box's jitter is smoothed. A detection over a track's box never
starts another track (HOG's windows of one person at two scales may overlap too little to be
merged), and the target, left without a detection, takes the nearest one of its size.

The target is one track: the largest when tracking starts (as the paper keeps the largest person
centred), or the one the pilot clicked; it stays the target until it is lost, never swapped for
a larger passer-by.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from groundstation.core.tracking.detector import Box, Detection

MATCH_IOU = 0.2
CONFIRM_HITS = 2  # detections before a track counts (one false window is no person)
DROP_AFTER_S = 1.5  # a track unseen this long is forgotten
WHOLE_EVERY = 3  # while the target is seen, the whole frame is searched one frame in this many
POS_NOISE_PX = 4.0  # a window's centre and height, one standard deviation
ACCEL_PX = 200.0  # how fast a box may change its motion (px/s^2): the process noise


def iou(a: Box, b: Box) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def _near(box: Box, detections: list[Detection], used: set[int]) -> int | None:
    """The free detection nearest the box, if its centre is within the box's width of the box's and
    it frames a person of half to twice the height (the target found again after a turn of the
    camera moved it further than its motion predicted, so IoU alone would not match it)."""
    cx, cy, w, h = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2, box[2] - box[0], box[3] - box[1]
    near = [(math.hypot(d.centre[0] - cx, d.centre[1] - cy), j) for j, d in enumerate(detections)
            if j not in used and 0.5 <= (d.box[3] - d.box[1]) / max(h, 1.0) <= 2.0]
    best = min(near, default=None)
    return best[1] if best is not None and best[0] < w else None


@dataclass
class Track:
    track_id: int
    aspect: float  # width / height, smoothed
    last_seen_s: float
    hits: int = 1
    kf: cv2.KalmanFilter = field(default_factory=lambda: cv2.KalmanFilter(6, 3))
    t_s: float = 0.0

    @property
    def box(self) -> Box:
        cx, cy, h = (float(v) for v in self.kf.statePost[:3, 0])
        w = self.aspect * h
        return cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2

    @property
    def confirmed(self) -> bool:
        return self.hits >= CONFIRM_HITS


class BoxTracker:
    """The tracks of one camera's frames, given detections in time order."""

    def __init__(self) -> None:
        self.tracks: list[Track] = []
        self.target_id: int | None = None
        self._next_id = 1
        self._last_frame_s: float | None = None
        self._regions = 0  # frames searched round the target alone since the last whole one

    def update(self, t_s: float, detections: list[Detection]) -> list[Track]:
        """The confirmed tracks after the frame taken at t_s."""
        self._last_frame_s = t_s
        for tr in self.tracks:
            self._predict(tr, t_s)
        pairs = sorted(((iou(tr.box, d.box), i, j) for i, tr in enumerate(self.tracks)
                        for j, d in enumerate(detections)), reverse=True)
        used_tracks: set[int] = set()
        used_dets: set[int] = set()
        for overlap, i, j in pairs:
            if overlap < MATCH_IOU or i in used_tracks or j in used_dets:
                continue
            used_tracks.add(i)
            used_dets.add(j)
            self._correct(self.tracks[i], detections[j], t_s)
        target = self.target
        if target is not None and self.tracks.index(target) not in used_tracks:
            nearest = _near(target.box, detections, used_dets)
            if nearest is not None:
                used_dets.add(nearest)
                self._correct(target, detections[nearest], t_s)
        for j, d in enumerate(detections):
            if j not in used_dets and not any(d.centred_in(tr.box) for tr in self.tracks):
                self.tracks.append(self._new(d, t_s))
        self.tracks = [tr for tr in self.tracks if t_s - tr.last_seen_s < DROP_AFTER_S]
        if self.target_id is not None and self.target is None:
            self.target_id = None
        return [tr for tr in self.tracks if tr.confirmed]

    def expected(self, t_s: float) -> Box | None:
        """Where the target's box should be at t_s (its motion carried on), where there is a target."""
        tr = self.target
        if tr is None:
            return None
        cx, cy, h, vx, vy, vh = (float(v) for v in tr.kf.statePost[:, 0])
        dt = max(0.0, t_s - tr.t_s)
        cx, cy, h = cx + vx * dt, cy + vy * dt, max(1.0, h + vh * dt)
        w = tr.aspect * h
        return cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2

    def search(self, t_s: float) -> tuple[Box | None, bool]:
        """Where to look in the frame taken at t_s: the target's expected box, and whether the whole
        frame too. While the target was seen in the last frame, the region round it is enough on
        all but one frame in WHOLE_EVERY (the rest of the frame, where newcomers appear, is still
        searched several times a second, well within DROP_AFTER_S); the whole frame costs most of
        a detector's time. (A target too large for the region's search has the whole frame
        searched whatever this says: the detector judges that.)"""
        near, tr = self.expected(t_s), self.target
        seen = tr is not None and tr.last_seen_s == self._last_frame_s
        whole = not seen or self._regions >= WHOLE_EVERY - 1
        self._regions = 0 if whole else self._regions + 1
        return near, whole

    @property
    def target(self) -> Track | None:
        return next((tr for tr in self.tracks if tr.track_id == self.target_id), None)

    def choose_largest(self) -> Track | None:
        """Make the largest confirmed track the target (None: nobody in view)."""
        live = [tr for tr in self.tracks if tr.confirmed]
        best = max(live, key=lambda tr: (tr.box[3] - tr.box[1]) * (tr.box[2] - tr.box[0]), default=None)
        self.target_id = None if best is None else best.track_id
        return best

    def choose_at(self, u: float, v: float) -> Track | None:
        """Make the confirmed track whose box holds the pixel (u, v) the target (the smallest such)."""
        under = [tr for tr in self.tracks
                 if tr.confirmed and tr.box[0] <= u <= tr.box[2] and tr.box[1] <= v <= tr.box[3]]
        best = min(under, key=lambda tr: tr.box[3] - tr.box[1], default=None)
        if best is not None:
            self.target_id = best.track_id
        return best

    # --- the filter --------------------------------------------------------------------------
    def _new(self, d: Detection, t_s: float) -> Track:
        x0, y0, x1, y1 = d.box
        tr = Track(self._next_id, (x1 - x0) / max(y1 - y0, 1.0), t_s, t_s=t_s)
        self._next_id += 1
        kf = tr.kf
        kf.measurementMatrix = np.eye(3, 6, dtype=np.float32)
        kf.measurementNoiseCov = np.eye(3, dtype=np.float32) * POS_NOISE_PX ** 2
        kf.statePost = np.array([[(x0 + x1) / 2], [(y0 + y1) / 2], [y1 - y0], [0], [0], [0]], dtype=np.float32)
        kf.errorCovPost = np.diag([POS_NOISE_PX ** 2] * 3 + [100.0 ** 2] * 3).astype(np.float32)
        return tr

    def _predict(self, tr: Track, t_s: float) -> None:
        dt = max(1e-3, t_s - tr.t_s)
        tr.t_s = t_s
        f = np.eye(6, dtype=np.float32)
        f[:3, 3:] = np.eye(3) * dt
        tr.kf.transitionMatrix = f
        g = np.vstack([np.eye(3) * dt * dt / 2, np.eye(3) * dt])  # white acceleration
        tr.kf.processNoiseCov = (g @ g.T * ACCEL_PX ** 2).astype(np.float32)
        tr.kf.predict()
        tr.kf.statePost = tr.kf.statePre.copy()  # (a frame without its detection keeps the prediction)
        tr.kf.errorCovPost = tr.kf.errorCovPre.copy()

    def _correct(self, tr: Track, d: Detection, t_s: float) -> None:
        x0, y0, x1, y1 = d.box
        tr.kf.correct(np.array([[(x0 + x1) / 2], [(y0 + y1) / 2], [y1 - y0]], dtype=np.float32))
        tr.aspect += 0.3 * ((x1 - x0) / max(y1 - y0, 1.0) - tr.aspect)
        tr.hits += 1
        tr.last_seen_s = t_s
