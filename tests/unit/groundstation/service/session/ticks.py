"""One control tick on the bus, as the control loop publishes it, on a fake clock: for the meters' tests."""

from __future__ import annotations

from groundstation.core.bus import Bus
from protocols.messages import MotorCommandSent, Setpoint, Telemetry

TICK_NS = 10_000_000


def tick(bus: Bus, k: int, pwm: tuple[int, int, int, int], vbat_v: float = 3.9, duty_cap: float = 1.0) -> None:
    """One control tick as the control loop publishes it: telemetry, then the command and the setpoint."""
    t = k * TICK_NS
    bus.publish(Telemetry(t_ns=t, t_vehicle_ms=k * 10, gyro_z_dps=0.0, acc_x_g=0.0, acc_y_g=0.0, acc_z_g=1.0,
                          zrange_mm=1500, flow_dx=0, flow_dy=0, flow_squal=100, vbat_v=vbat_v, last_seq=k))
    bus.publish(MotorCommandSent(t_ns=t, seq=k, pwm=pwm, tick_latency_ns=500_000))
    bus.publish(Setpoint(t_ns=t, mode="hold", target=(0.0, 0.0, 1.5), yaw=0.0, follow_terrain=False, speed_mps=0.4,
                         duty_cap=duty_cap))
