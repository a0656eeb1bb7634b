"""Finding people in a greyscale frame: OpenCV's HOG people detector (Dalal and Triggs, CVPR 2005:
a linear SVM over histograms of oriented gradients, trained on INRIA's pedestrians, whose weights
ship inside opencv-python-headless < 5), its overlapping windows merged by non-maximum
suppression (cv2.dnn.NMSBoxes).

A HOG window holds its person with a margin: INRIA's 64 x 128 windows frame a person about 96
pixels tall, so a window's person is PERSON_IN_WINDOW of its height (what a distance estimate
reads). `matches` is the one rule by which a detection is judged to be over a labelled person,
for the photographs' recall and the rendered frames' alike.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np

Box = tuple[float, float, float, float]  # x0, y0, x1, y1 in pixels
PERSON_IN_WINDOW = 0.75  # a person's height in a HOG window's (96 of INRIA's 128 pixels)
SMALL_PX = 170  # a window smaller than this is searched for again enlarged ...
ZOOM_TO_PX = 170  # ... to about this height (at least twice, at most MAX_ZOOM times the size)
MAX_ZOOM = 4.0


@dataclass(frozen=True)
class Detection:
    box: Box  # the detector's window
    score: float

    @property
    def centre(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.box
        return (x0 + x1) / 2.0, (y0 + y1) / 2.0

    @property
    def person_height_px(self) -> float:
        return PERSON_IN_WINDOW * (self.box[3] - self.box[1])

    def centred_in(self, box: Box) -> bool:
        """Whether this window's centre is inside `box`."""
        cx, cy = self.centre
        return box[0] <= cx <= box[2] and box[1] <= cy <= box[3]


class PersonDetector(Protocol):
    name: str

    def detect(self, pixels: np.ndarray, near: Box | None = None, whole: bool = True) -> list[Detection]: ...


class HogDetector:
    """People of at least about 100 pixels tall in the whole frame (a 324 x 324 frame's person
    within about 3 m), and, `near` a box (where the tracker expects its target), down to about 50
    (6 m): the region round the box is searched again enlarged, the smaller the box the more
    (HOG's window is fixed; a smaller person needs a larger picture), which costs a fraction of a
    second pass. With `whole` False and a box small enough for that region's search, the region
    alone is searched (the tracker's `search` says when: a target held, most frames)."""

    name = "hog"

    def __init__(self, win_stride_px: int = 8, scale: float = 1.03, min_score: float = 0.3,
                 nms_iou: float = 0.4) -> None:
        self._hog = cv2.HOGDescriptor()
        self._hog.setSVMDetector(np.asarray(cv2.HOGDescriptor.getDefaultPeopleDetector(), dtype=np.float32))
        self.win_stride_px, self.scale, self.min_score, self.nms_iou = win_stride_px, scale, min_score, nms_iou

    def detect(self, pixels: np.ndarray, near: Box | None = None, whole: bool = True) -> list[Detection]:
        x0, y0, x1, y1 = _around(near, pixels.shape) if near is not None else (0, 0, 0, 0)
        region = near is not None and near[3] - near[1] < SMALL_PX and x1 > x0 and y1 > y0  # (off the frame: none)
        rects, scores = self._windows(pixels, 0.0, 0.0, 1.0) if whole or not region else ([], [])
        if near is not None and region:
            zoom = min(MAX_ZOOM, max(2.0, ZOOM_TO_PX / max(near[3] - near[1], 1.0)))
            roi = cv2.resize(pixels[y0:y1, x0:x1], None, fx=zoom, fy=zoom, interpolation=cv2.INTER_LINEAR)
            more, more_scores = self._windows(roi, x0, y0, 1.0 / zoom)
            rects, scores = rects + more, scores + more_scores
        if not rects:
            return []
        keep = cv2.dnn.NMSBoxes([[round(v) for v in r] for r in rects], scores, self.min_score, self.nms_iou)
        out = []
        for i in np.asarray(keep, dtype=int).ravel():
            x, y, w, h = rects[i]
            out.append(Detection((x, y, x + w, y + h), scores[i]))
        return sorted(out, key=lambda d: -d.score)

    def _windows(self, pixels: np.ndarray, dx: float, dy: float,
                 scale: float) -> tuple[list[list[float]], list[float]]:
        """HOG's windows in `pixels` as [x, y, w, h] of the frame (`pixels` at `scale` of it, from dx, dy)."""
        if pixels.shape[0] < 128 or pixels.shape[1] < 64:
            return [], []
        stride = (self.win_stride_px, self.win_stride_px)
        rects, weights = self._hog.detectMultiScale(pixels, winStride=stride, padding=(8, 8), scale=self.scale)
        boxes = [[dx + scale * float(x), dy + scale * float(y), scale * float(w), scale * float(h)]
                 for x, y, w, h in (rects if len(rects) else [])]
        return boxes, [float(v) for v in np.asarray(weights, dtype=float).ravel()]


def _around(box: Box, shape: tuple[int, ...]) -> tuple[int, int, int, int]:
    """The region searched again round a box: twice its width and 1.5 times its height, in the frame."""
    x0, y0, x1, y1 = box
    cx, cy, w, h = (x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0
    return (max(0, int(cx - w)), max(0, int(cy - 0.75 * h)), min(shape[1], int(cx + w) + 1),
            min(shape[0], int(cy + 0.75 * h) + 1))


def timed(detector: PersonDetector, pixels: np.ndarray, near: Box | None = None,
          whole: bool = True) -> tuple[list[Detection], float]:
    """The detections and how long they took (ms, the thread's wall time)."""
    start = time.perf_counter()
    found = detector.detect(pixels, near, whole)
    return found, 1000.0 * (time.perf_counter() - start)


def matches(detection: Detection, person: Box) -> bool:
    """Whether `detection` is over the labelled `person`: its centre inside the person's box and
    the person it frames between half and twice the labelled height."""
    ratio = detection.person_height_px / max(person[3] - person[1], 1e-9)
    return detection.centred_in(person) and 0.5 <= ratio <= 2.0


def recall(found: list[list[Detection]], people: list[list[Box]]) -> float:
    """The share of labelled people some detection of their frame is over (each detection over
    one person at most)."""
    total = hit = 0
    for detections, boxes in zip(found, people, strict=True):
        left = list(detections)
        for box in boxes:
            total += 1
            for d in left:
                if matches(d, box):
                    hit += 1
                    left.remove(d)
                    break
    return hit / total if total else float("nan")
