"""The missions the tests fly: a short two-waypoint one and a five-waypoint one."""

from __future__ import annotations

from typing import Any

SHORT: dict[str, Any] = {
    "geofence": {"min": [-2.0, -2.0, 0.0], "max": [2.0, 2.0, 2.5]}, "recovery": [0.0, 0.0, 1.0],
    "waypoints": [{"x": 0.6, "y": 0.0, "z": 1.0, "heading_deg": 0.0, "hold_s": 1.0, "speed_mps": 0.4},
                  {"x": 0.0, "y": 0.5, "z": 1.2, "heading_deg": None, "hold_s": 1.0, "speed_mps": 0.4}]}

MISSION5: dict[str, Any] = {
    "name": "five",
    "geofence": {"min": [-3.0, -3.0, 0.0], "max": [3.0, 3.0, 3.0]},
    "recovery": [0.0, 0.0, 1.0],
    "waypoints": [
        {"x": 1.0, "y": 0.0, "z": 1.2, "heading_deg": 0.0, "hold_s": 2.0, "speed_mps": 0.4, "duty_cap_pct": 100.0},
        {"x": 1.0, "y": 1.0, "z": 1.5, "heading_deg": 90.0, "hold_s": 2.0, "speed_mps": 0.4, "duty_cap_pct": 100.0},
        {"x": 0.0, "y": 1.0, "z": 1.2, "heading_deg": None, "hold_s": 2.0, "speed_mps": 0.5, "duty_cap_pct": 100.0},
        {"x": -1.0, "y": 0.0, "z": 1.4, "heading_deg": 180.0, "hold_s": 2.0, "speed_mps": 0.4, "duty_cap_pct": 60.0},
        {"x": 0.0, "y": 0.0, "z": 1.0, "heading_deg": 0.0, "hold_s": 3.0, "speed_mps": 0.3, "duty_cap_pct": 100.0},
    ],
}

# A survey of the built-in block's roof F (0.2 m high) and the ground round it (0.4 m clear of roof
# E, 1.2 m high, which a vehicle at 0.75 m would fly into), after one waypoint
# that climbs above the start: small enough to fly through the real link in about a minute.
SURVEY_F: dict[str, Any] = {
    "name": "roof F",
    "geofence": {"min": [-5.5, -4.5, 0.0], "max": [5.5, 4.5, 2.8]},
    "recovery": [0.0, 0.0, 1.0],
    "waypoints": [{"x": 0.0, "y": 0.0, "z": 0.8}],
    "surveys": [{"polygon": [[-1.8, 0.4], [0.8, 0.4], [0.8, 2.8], [-1.8, 2.8]], "separation_m": 0.75,
                 "speed_mps": 0.4, "after_waypoint": 1}],
}
