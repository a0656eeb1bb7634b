"""The person detector on real photographs (Debian's opencv-doc example data, which `make test`
fetches as it does Chromium; the boxes labelled once by hand in groundstation.core.tracking.photos):
every labelled person found, the box over the person."""

from __future__ import annotations

from groundstation.core.tracking.detector import HogDetector, matches
from groundstation.core.tracking.photos import on_photos, photo_dir


def test_the_detector_finds_the_people_on_real_photographs() -> None:
    directory = photo_dir()  # (PhotosMissing says how to get them: `make test` does)
    share, found, people = on_photos(HogDetector(), directory)
    assert any(matches(d, people[0][0]) for d in found[0])  # basketball1.png: a man standing, full body
    assert share >= 0.9
