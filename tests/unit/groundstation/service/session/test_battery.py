"""The battery meter: the pure accounting (charge, thresholds, the sag after a burst), and the bus
component that keeps it from the telemetry and the motor commands and publishes it at 10 Hz,
driven by messages on a fake clock (each message's own t_ns), no vehicle."""

from __future__ import annotations

import numpy as np

from groundstation.core.bus import Bus
from groundstation.core.mission.energy import EnergyProfile
from groundstation.service.session.battery import BatteryMeter, BatteryMonitor
from protocols.messages import Battery
from protocols.states import BatteryState
from tests.unit.groundstation.service.session.ticks import TICK_NS, tick


def test_battery_monitor_counts_and_thresholds() -> None:
    prof = EnergyProfile()
    b = BatteryMonitor(prof)
    b.update(0.0, 3.74, np.zeros(4), 1.0)  # a resting cell at about 26 %
    assert 20.0 < b.charge_pct < 32.0 and b.state == BatteryState.OK
    t = 0.0
    while b.state == BatteryState.OK:
        t += 0.01
        b.update(t, 3.70, np.full(4, 40000), 1.0)
    low_at = b.charge_pct
    assert prof.critical_pct < low_at <= prof.low_pct and b.state == BatteryState.LOW
    full = b.remaining_s()
    assert full is not None
    b.duty_cap = 0.5
    assert b.remaining_s() > full  # the same draw at half duty lasts longer
    while b.state != BatteryState.CRITICAL:
        t += 0.01
        b.update(t, 3.60, np.full(4, 40000), 1.0)
    assert b.charge_pct <= prof.critical_pct
    used_per_s = 4 * prof.motor_current_full_a * (40000 / 65535) ** 3 + prof.base_current_a
    assert abs(b.used_mAh - used_per_s * t / 3.6) / b.used_mAh < 0.01


def test_battery_monitor_is_not_fooled_by_the_sag_after_a_burst() -> None:
    """A full cell under full-power bursts, read a few ticks late as telemetry is: never low."""
    from firmware_bridge.plant import Plant

    plant = Plant(1)
    b = BatteryMonitor()
    lagged = [float(plant.battery.voltage_v[0])] * 3
    lowest = 100.0
    for k in range(3000):
        pwm = np.full(4, 65535 if (k // 50) % 2 else 0)  # 0.5 s at full power, 0.5 s off
        plant.step(pwm[None, :], 0.01)
        lagged.append(float(plant.battery.voltage_v[0]))
        b.update(0.01 * k, lagged.pop(0), pwm, 1.0)
        lowest = min(lowest, b.charge_pct)
    true_pct = 100.0 * float(plant.battery.soc[0])
    assert b.state == BatteryState.OK and lowest > true_pct - 10.0, (lowest, true_pct)


def test_the_battery_meter_counts_every_command_and_publishes_at_10_hz() -> None:
    bus = Bus()
    BatteryMeter(bus, EnergyProfile())
    got = bus.subscribe(Battery, depth=1000)
    for k in range(300):  # 3 s at 100 Hz
        tick(bus, k, (40000, 40000, 40000, 40000))
    out = got.drain()
    assert len(out) == 30 and all(b.t_ns % (10 * TICK_NS) == 0 for b in out)  # every 10th tick, by message time
    p = EnergyProfile()
    per_s_mAh = (4 * p.motor_current_full_a * (40000 / 65535) ** 3 + p.base_current_a) / 3.6
    assert abs(out[-1].used_mAh - per_s_mAh * 2.9) < 0.01  # the last report, 2.9 s after the first tick
    assert out[-1].state == "ok" and out[-1].remaining_s is not None


def test_the_battery_meter_scales_the_remaining_time_to_the_duty_cap() -> None:
    full, capped = Bus(), Bus()
    for bus, cap in ((full, 1.0), (capped, 0.5)):
        BatteryMeter(bus)
        for k in range(200):
            tick(bus, k, (40000, 40000, 40000, 40000), duty_cap=cap)
    a, b = full.latest(Battery), capped.latest(Battery)
    assert a is not None and b is not None and a.remaining_s is not None and b.remaining_s is not None
    assert b.remaining_s > 1.5 * a.remaining_s


def test_on_the_ground_the_time_left_is_a_flights_at_hover_not_the_idle_draws() -> None:
    """A full cell at rest: the minutes a hover would last (the usable charge over hover's draw),
    not the hours the board alone would run."""
    prof = EnergyProfile()
    b = BatteryMonitor(prof)
    for k in range(100):
        b.update(0.01 * k, 4.2, np.zeros(4), 1.0)
    left = b.remaining_s()
    assert left is not None
    hover_s = 3.6 * (b.charge_pct - prof.critical_pct) / 100.0 * prof.capacity_mAh / (
        prof.base_current_a + prof.hover_motor_current_a)
    assert abs(left - hover_s) < 1.0 and 15 * 60 < left < 30 * 60
