"""What the campaigns share: their wind and the hover height."""

from __future__ import annotations

from firmware_bridge.wind import WindConfig

HOVER_HEIGHT_M = 1.5


def gusty(wind_mps: float) -> WindConfig:
    """Wind that never exceeds `wind_mps`: a steady quarter of it plus gusts up to the rest."""
    return WindConfig(steady_mps=0.25 * wind_mps, gust_max_mps=0.75 * wind_mps)
