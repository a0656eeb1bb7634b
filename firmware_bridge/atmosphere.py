"""ISA atmosphere and helium lift: what sizes the balloon and what the plant's buoyancy comes from."""

from __future__ import annotations

import math

G0 = 9.80665  # standard gravity, m/s^2
R_AIR = 287.053  # specific gas constant of dry air, J/(kg K)
R_HELIUM = 2077.1  # specific gas constant of helium, J/(kg K)
ISA_T0_K = 288.15
ISA_P0_PA = 101325.0
ISA_LAPSE_K_PER_M = 0.0065


def isa(altitude_m: float) -> tuple[float, float, float]:
    """Temperature (K), pressure (Pa) and air density (kg/m^3) of the ISA troposphere."""
    t = ISA_T0_K - ISA_LAPSE_K_PER_M * altitude_m
    p = ISA_P0_PA * (t / ISA_T0_K) ** (G0 / (ISA_LAPSE_K_PER_M * R_AIR))
    return t, p, p / (R_AIR * t)


def helium_lift_kg_per_m3(altitude_m: float, superpressure_pa: float = 0.0) -> float:
    """Net lift of one cubic metre of helium at the ISA altitude (air density minus helium density).

    A latex balloon holds a small superpressure; it makes the helium denser and lifts a little less.
    """
    t, p, rho_air = isa(altitude_m)
    rho_he = (p + superpressure_pa) / (R_HELIUM * t)
    return rho_air - rho_he


def helium_density(altitude_m: float, superpressure_pa: float = 0.0) -> float:
    """Density of the helium inside the balloon, kg/m^3."""
    t, p, _ = isa(altitude_m)
    return (p + superpressure_pa) / (R_HELIUM * t)


def sphere_diameter_m(volume_m3: float) -> float:
    """Diameter of a sphere of the given volume."""
    return (6.0 * volume_m3 / math.pi) ** (1.0 / 3.0)


def sphere_volume_m3(diameter_m: float) -> float:
    """Volume of a sphere of the given diameter."""
    return math.pi * diameter_m**3 / 6.0
