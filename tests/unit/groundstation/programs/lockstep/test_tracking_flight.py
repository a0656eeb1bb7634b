"""A tracked walk in lockstep, as `campaign tracking` flies it (shortened): the person kept in view
and followed, the error the paper measures small, with the detector and with the renderer's own
boxes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_bridge.people import Person, straight_walk
from groundstation.programs.lockstep.campaigns.tracking import WORLD
from groundstation.programs.lockstep.scenario import CALIBRATE_S
from groundstation.programs.lockstep.tracking_flight import CLIMB_S, FRAME_CROSSING_S, DetectorLatency, fly_tracking

WALK_S = 6.0


@pytest.mark.parametrize("ideal", [True, False])
def test_a_walker_is_kept_in_view_and_followed(ideal: bool) -> None:
    walk = straight_walk((2.5, 0.0), math.radians(40.0), WALK_S, 1.0, CALIBRATE_S + CLIMB_S)
    flight = fly_tracking([Person(1, walk)], 1, WALK_S, WORLD, seed=3, ideal=ideal)
    shown = [f for f in flight.frames if f.in_view]
    assert len(shown) == len(flight.frames) > 0.9 * WALK_S * 15 and flight.lost_count == 0
    measured = [abs(f.lateral) for f in flight.frames if f.lateral is not None]
    assert len(measured) > 0.7 * len(flight.frames) and np.percentile(measured, 90) < 0.15
    end = walk.at(CALIBRATE_S + CLIMB_S + WALK_S)
    assert flight.final_distance_m < math.hypot(end[0], end[1]) - 1.0  # (followed, not watched from the start)
    if not ideal:
        assert all(f.detector_ms > 0 for f in flight.frames)


def test_the_same_seed_flies_the_same_walk_however_long_the_detector_takes() -> None:
    """A command waits the latency model's draw, not the detector's time on this machine: two
    flights of one seed agree frame by frame (all but the detector's measured time), and the waits
    are the model's (its median, plus the frame's crossing)."""
    walk = straight_walk((2.5, 0.0), math.radians(40.0), 2.0, 1.0, CALIBRATE_S + CLIMB_S)
    first, second = (fly_tracking([Person(1, walk)], 1, 2.0, WORLD, seed=5) for _ in range(2))
    keys = ("t_s", "lateral", "height", "true_lateral", "true_height", "in_view", "frame_to_command_ms")
    rows = [[[getattr(f, k) for k in keys] for f in flight.frames] for flight in (first, second)]
    assert rows[0] == rows[1]
    waits = [f.frame_to_command_ms for f in first.frames if f.frame_to_command_ms is not None]
    model = DetectorLatency()
    assert len(waits) > 20 and abs(np.median(waits) - model.median_ms - 1000.0 * FRAME_CROSSING_S) < 10.0
