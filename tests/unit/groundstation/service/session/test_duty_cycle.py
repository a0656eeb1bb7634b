"""The duty-cycle meter: the windows of each motor's on-share and mean PWM, and the bus component
that publishes them once a second of message time (a fake clock), no vehicle."""

from __future__ import annotations

import numpy as np

from groundstation.core.bus import Bus
from groundstation.service.session.duty_cycle import DutyCycleMeter, DutyMeter
from protocols.messages import DutyCycle
from tests.unit.groundstation.service.session.ticks import TICK_NS, tick


def test_duty_cycle_windows() -> None:
    d = DutyCycleMeter()
    for k in range(1000):
        d.add(np.array([30000, 0, 30000 if k % 2 else 0, 30000 if k >= 900 else 0]))
    m = d.message(0)
    assert m.on_fraction_1s == (1.0, 0.0, 0.5, 1.0) and m.on_fraction_10s == (1.0, 0.0, 0.5, 0.1)
    assert m.mean_pwm_1s[0] == 30000.0 and m.mean_pwm_10s[3] == 3000.0


def test_the_duty_meter_publishes_once_a_second_of_message_time() -> None:
    bus = Bus()
    DutyMeter(bus)
    got = bus.subscribe(DutyCycle, depth=100)
    for k in range(1000):  # 10 s; motor 4 runs the last 1 s only
        tick(bus, k, (30000, 0, 30000 if k % 2 else 0, 30000 if k >= 900 else 0))
    out = got.drain()
    assert len(out) == 10 and [m.t_ns for m in out] == [s * 100 * TICK_NS for s in range(10)]
    # The last report (t = 9 s) saw ticks 0..900: motor 4's one tick of the last second.
    assert out[-1].on_fraction_1s == (1.0, 0.0, 0.5, 0.01) and out[-1].mean_pwm_10s[0] == 30000.0
