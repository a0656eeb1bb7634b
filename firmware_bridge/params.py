"""Every parameter of the simulated BEAVIS, with its unit and where it comes from.

Provenance tags:
- "paper Table 1" / "paper Sec. N": a figure printed in the MobiCom '23 paper;
- "paper Sec. 6, calibrated": derived here from a figure the paper measured (the derivation is
  the property that computes it, and the campaigns re-measure it in simulation);
- "firmware": a constant of the Crazyflie firmware or a sensor datasheet it encodes;
- "assumption": our choice where the paper is silent, with the reason.

The plant is "the world": nothing in the ground station's flight core imports this module.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, TypeVar

from firmware_bridge.atmosphere import G0, helium_density, helium_lift_kg_per_m3, isa, sphere_diameter_m

T = TypeVar("T")
PAPER_PLANE_SPEED_MPS = 2.45
PAPER_AXIS_SPEED_MPS = 1.5
PAPER_YAW_RATE_DPS = 346.0
PAPER_SPIN_RECOVERY_S = 8.0


def _p(default: T, unit: str, source: str, note: str = "") -> T:
    field_: T = field(default=default, metadata={"unit": unit, "source": source, "note": note})
    return field_


@dataclass(frozen=True)
class PlantParams:
    """Physical parameters of one simulated BEAVIS and its sensors."""

    # --- mass and balloon -------------------------------------------------------------------
    takeoff_mass_kg: float = _p(0.1262, "kg", "paper Table 1", "platform 68.8 g + ballast 57.4 g")
    net_weight_kg: float = _p(
        0.0010, "kg", "assumption",
        "trimmed 1 g heavy with the ballast: never exactly neutral, and hover keeps all four motors "
        "turning, so each one stays observable to the fault monitor",
    )
    flight_altitude_m: float = _p(0.0, "m", "assumption", "indoor flights at sea level (ISA)")
    added_mass_coeff: float = _p(0.5, "-", "assumption", "potential-flow added mass of a sphere")

    # --- motors --------------------------------------------------------------------------------
    thrust_max_n: float = _p(15.7e-3 * G0, "N", "paper Sec. 3.1", "15.7 gf per motor at full PWM")
    rpm_max: float = _p(26000.0, "rpm", "paper Sec. 3.1")
    motor_tau_s: float = _p(0.03, "s", "assumption", "first-order spin-up of a 7x16 mm coreless motor")
    motor_arm_m: float = _p(0.080, "m", "paper Sec. 3.2", "d_separation between the motor pairs")
    motor_alpha_rad: float = _p(math.pi / 2, "rad", "paper Sec. 3.2", "alpha, angle between adjacent arms")
    motor_current_full_a: float = _p(
        2.14, "A", "paper Sec. 6, calibrated",
        "battery current of one motor at full PWM (current ~ duty^3); with electronics_current_a a "
        "minimax fit of `campaign lifetime` to the paper's five flight times (docs/MODEL.md)",
    )
    electronics_current_a: float = _p(
        0.014, "A", "paper Sec. 6, calibrated",
        "MCU, sensors and radio at 1 Hz telemetry; fitted with motor_current_full_a",
    )
    radio_current_a: float = _p(0.010, "A", "assumption", "extra radio current at 100 Hz telemetry")

    # --- aerodynamics (Eq. 1) --------------------------------------------------------------------
    yaw_decay_ratio: float = _p(
        10.0, "-", "assumption",
        "a 50 deg/s spin counts as recovered when it has decayed tenfold (to 5 deg/s)",
    )
    climb_accel_max_mps2: float = _p(
        1.2, "m/s^2", "assumption",
        "vertical acceleration with all four motors at full thrust; the paper gives no climb rate",
    )
    vertical_drag_ratio: float = _p(
        1.0, "-", "assumption", "r in Eq. 1: balloon drag dominates and a sphere's drag is isotropic"
    )
    adjacent_sink_ratio: float = _p(
        0.5, "-", "assumption",
        "CFD (Sec. 4): two adjacent motors sink weakly; 0.5 x Cz T^2 is one eighth of the opposite pair",
    )

    # --- sensors ---------------------------------------------------------------------------------
    gyro_noise_dps: float = _p(0.10, "deg/s", "firmware", "BMI088 0.014 dps/sqrt(Hz) over ~50 Hz")
    gyro_bias_dps: float = _p(0.5, "deg/s", "assumption", "per-vehicle turn-on bias, 1 sigma")
    acc_noise_g: float = _p(0.002, "g", "firmware", "BMI088 175 ug/sqrt(Hz) plus motor vibration")
    acc_bias_g: float = _p(0.003, "g", "assumption", "per-vehicle bias, 1 sigma")
    tof_period_s: float = _p(0.02, "s", "paper Sec. 3.1", "VL53L1x at 50 Hz")
    tof_max_m: float = _p(4.0, "m", "paper Sec. 3.1")
    tof_out_of_range_mm: int = _p(
        8190, "mm", "assumption", "no-target reading, above the firmware's 5000 mm outlier limit"
    )
    tof_std_a_m: float = _p(0.0025, "m", "firmware", "zranger2.c: 2.5 mm at 2.5 m ...")
    tof_std_b_m: float = _p(0.2, "m", "firmware", "... growing exponentially to 0.2 m at 4 m")
    tof_spike_prob: float = _p(0.003, "-", "assumption", "chance of a single wild reading per sample")
    flow_npix: float = _p(30.0, "px", "firmware", "mm_flow.c pixel count")
    flow_thetapix_rad: float = _p(math.radians(4.2), "rad", "firmware", "mm_flow.c aperture")
    flow_counts_per_px: float = _p(10.0, "-", "firmware", "mm_flow.c FLOW_RESOLUTION = 0.1 px per count")
    flow_noise_counts: float = _p(1.0, "counts", "assumption", "per 10 ms sample")
    flow_min_height_m: float = _p(0.08, "m", "assumption", "PMW3901 loses focus below 8 cm")
    flow_max_height_m: float = _p(3.5, "m", "assumption", "texture too fine to track above 3.5 m")
    vbat_noise_v: float = _p(0.005, "V", "assumption")

    # --- battery ---------------------------------------------------------------------------------
    battery_capacity_ah: float = _p(0.300, "Ah", "paper Table 1", "1S LiPo 300 mAh")
    battery_resistance_ohm: float = _p(0.20, "ohm", "assumption", "cell plus connector of a 300 mAh 1S pack")
    critical_voltage_v: float = _p(3.0, "V", "firmware", "pm.criticalLowVoltage default")
    low_voltage_v: float = _p(3.2, "V", "firmware", "pm.lowVoltage default")

    # --- derived: balloon ------------------------------------------------------------------------
    @property
    def balloon_volume_m3(self) -> float:
        """Helium volume that carries the take-off mass less the net weight the trim leaves."""
        return (self.takeoff_mass_kg - self.net_weight_kg) / helium_lift_kg_per_m3(self.flight_altitude_m)

    @property
    def balloon_diameter_m(self) -> float:
        return sphere_diameter_m(self.balloon_volume_m3)

    @property
    def effective_mass_kg(self) -> float:
        """Mass the thrust accelerates: vehicle + helium + the air the balloon drags along."""
        rho_air = isa(self.flight_altitude_m)[2]
        v = self.balloon_volume_m3
        return self.takeoff_mass_kg + helium_density(self.flight_altitude_m) * v + self.added_mass_coeff * rho_air * v

    @property
    def net_accel_mps2(self) -> float:
        """Downward acceleration of the untrimmed weight (positive sinks)."""
        return self.net_weight_kg * G0 / self.effective_mass_kg

    # --- derived: Eq. 1 coefficients, calibrated to the paper's measurements -----------------------
    @property
    def drag_per_s(self) -> float:
        """Cd: the two motors of one side at full thrust (X geometry, sqrt(2) T along an axis)
        balance drag at 2.45 m/s, the fastest in-plane speed the paper measured."""
        return math.sqrt(2.0) * self.thrust_max_n / (self.effective_mass_kg * PAPER_PLANE_SPEED_MPS)

    @property
    def yaw_drag_per_s(self) -> float:
        """Yaw damping: a 50 deg/s spin decays by yaw_decay_ratio in the paper's 8 s."""
        return math.log(self.yaw_decay_ratio) / PAPER_SPIN_RECOVERY_S

    @property
    def cpsi(self) -> float:
        """Cpsi (rad/s^2 per N of q1 - q2): one pair at full thrust spins at 346 deg/s against the yaw drag."""
        return self.yaw_drag_per_s * math.radians(PAPER_YAW_RATE_DPS) / (2.0 * self.thrust_max_n)

    @property
    def cz(self) -> float:
        """Cz (m/s^2 per N^2): all four motors at full thrust give climb_accel_max (Eq. 1: 4 Cz T^2)."""
        return self.climb_accel_max_mps2 / (4.0 * self.thrust_max_n**2)

    def with_(self, **changes: Any) -> PlantParams:
        """A copy with some parameters changed."""
        return dataclasses.replace(self, **changes)

    def provenance(self) -> list[dict[str, object]]:
        """One row a parameter: name, value, unit, source, note."""
        return [{"name": f.name, "value": getattr(self, f.name), **f.metadata} for f in dataclasses.fields(self)]
