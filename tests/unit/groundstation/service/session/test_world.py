"""What the pilot reads of an injection into the emulated world: plain words with units, never a
Python repr."""

from __future__ import annotations

from groundstation.service.session.world import described
from protocols import control_lines as c


def test_an_injection_is_said_in_plain_words_with_its_units() -> None:
    said = [described(c.MotorFault(2, 0.25)), described(c.Gust(1.5, -0.5, 3.0)),
            described(c.Obstacle(-0.253, 0.247, -0.25, 0.25, 0.3, 60.0, 45.0)), described(c.Cut(1.0))]
    assert said == [
        "injected motor 2 fault: 25 % of its thrust left",
        "injected gust of 1.5 m/s along x and -0.5 m/s along y for 3 s",
        "injected obstacle 0.50 m x 0.50 m, 0.30 m high, centred at (0.00, 0.00) m at 45 °C, for 60 s",
        "injected link cut of 1 s",
    ]
