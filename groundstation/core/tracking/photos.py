"""Real photographs of people to hold the detector to: Debian's `opencv-doc` package's example data
(`basketball1.png`, `basketball2.png`: a man standing, full body, indoors; `vtest.avi`: about ten
walkers seen from a first floor), with every whole upright person's box labelled once by hand.

`make test` extracts them as it installs Chromium (`apt-get download opencv-doc`, then only these
files out of it); an installed `opencv-doc` has them in /usr/share/doc. Each photograph is scaled
so that its people stand as tall as the front camera's 324 pixels show a person 1.5-3 m away
(about 100-250 pixels): the recall measured is at the sizes the walk spans.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from groundstation.core.tracking.detector import Box, Detection, PersonDetector, recall

PACKAGE_DATA = Path("usr/share/doc/opencv-doc/examples/data")
SEARCHED = (Path("/") / PACKAGE_DATA, Path(".cache/opencv-doc") / PACKAGE_DATA)


@dataclass(frozen=True)
class Photo:
    file: str
    frame: int | None  # a video's frame, or None for a still
    scale: float
    people: tuple[Box, ...]  # as labelled, in the file's own pixels


PHOTOS = (
    Photo("basketball1.png", None, 0.5, ((35, 80, 160, 480),)),
    Photo("basketball2.png", None, 0.5, ((35, 80, 165, 480),)),
    Photo("vtest.avi", 200, 2.0, ((84, 153, 111, 215), (220, 190, 250, 267), (487, 144, 519, 223),
                                  (677, 97, 699, 154), (701, 102, 722, 156), (615, 264, 653, 369),
                                  (703, 252, 745, 354))),
    Photo("vtest.avi", 400, 2.0, ((273, 199, 302, 287), (589, 140, 618, 204), (686, 300, 745, 411))),
)


class PhotosMissing(FileNotFoundError):
    """The photographs are not on this machine; the message says how to get them."""


def photo_dir(given: str | None = None) -> Path:
    """Where the photographs are: `given`, $BEAVIS_PHOTOS, or where Debian or `make test` put them."""
    for d in ([Path(given)] if given else []) + ([Path(os.environ["BEAVIS_PHOTOS"])]
                                                   if os.environ.get("BEAVIS_PHOTOS") else []) + list(SEARCHED):
        if (d / PHOTOS[0].file).is_file():
            return d
    raise PhotosMissing("the labelled photographs (Debian's opencv-doc example data) are not here: "
                        "`make test` extracts them, or `apt-get install opencv-doc`, or give their directory")


def load(photo: Photo, directory: Path) -> tuple[np.ndarray, list[Box]]:
    """A photograph in greyscale at its scale, and its people's boxes scaled with it."""
    path = directory / photo.file
    if photo.frame is None:
        image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    else:
        video = cv2.VideoCapture(str(path))
        video.set(cv2.CAP_PROP_POS_FRAMES, photo.frame)
        ok, colour = video.read()
        video.release()
        image = cv2.cvtColor(colour, cv2.COLOR_BGR2GRAY) if ok else None
    if image is None:
        raise PhotosMissing(f"{path} (frame {photo.frame}) does not read as a picture")
    scaled = cv2.resize(image, None, fx=photo.scale, fy=photo.scale, interpolation=cv2.INTER_AREA
                        if photo.scale < 1 else cv2.INTER_LINEAR)
    s = photo.scale
    return scaled, [(x0 * s, y0 * s, x1 * s, y1 * s) for x0, y0, x1, y1 in photo.people]


def on_photos(detector: PersonDetector, directory: Path) -> tuple[float, list[list[Detection]], list[list[Box]]]:
    """The detector's recall over the labelled people of every photograph, with what it found on
    each and the labels (in the scaled photographs' pixels)."""
    found, people = [], []
    for photo in PHOTOS:
        image, boxes = load(photo, directory)
        found.append(detector.detect(image))
        people.append(boxes)
    return recall(found, people), found, people
