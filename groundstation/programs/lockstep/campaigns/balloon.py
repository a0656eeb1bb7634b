"""`campaign balloon`: helium volume and balloon diameter for payloads of 0..200 g at 10 m (ISA), and
with a diameter, the ballast that balloon needs."""

from __future__ import annotations

from firmware_bridge.atmosphere import helium_lift_kg_per_m3, sphere_diameter_m, sphere_volume_m3
from firmware_bridge.params import PlantParams


def run(altitude_m: float = 10.0, diameter_cm: float | None = None) -> dict:
    """Helium volume and balloon diameter for neutral buoyancy with payloads of 0..200 g (the
    paper's Fig. 3), and the ballast a given balloon needs."""
    p = PlantParams()
    platform_kg = p.takeoff_mass_kg - 0.0574  # Table 1: platform without the ballast
    lift = helium_lift_kg_per_m3(altitude_m)
    rows = []
    for payload_g in range(0, 201, 20):
        mass = platform_kg + payload_g / 1000.0
        vol = mass / lift
        rows.append(
            {
                "payload_g": payload_g,
                "helium_l": round(vol * 1000.0, 1),
                "diameter_cm": round(sphere_diameter_m(vol) * 100.0, 1),
            }
        )
    out: dict = {
        "altitude_m": altitude_m,
        "helium_lift_g_per_l": round(lift, 4),
        "platform_g": round(platform_kg * 1000.0, 1),
        "payloads": rows,
        "takeoff_126g_diameter_cm": round(sphere_diameter_m(p.takeoff_mass_kg / lift) * 100.0, 1),
        "paper": {
            "note": "Table 1's 126.2 g take-off needs about 61 cm; the text's 55 cm lifts ~91 g and its 90 cm ~400 g"
        },
    }
    if diameter_cm is not None:
        if not (1.0 <= diameter_cm <= 1000.0):
            raise ValueError(f"--diameter-cm must be between 1 and 1000, got {diameter_cm}")
        lifted = sphere_volume_m3(diameter_cm / 100.0) * lift
        out["diameter_cm"] = diameter_cm
        out["lift_g"] = round(lifted * 1000.0, 1)
        out["ballast_g"] = round((lifted - platform_kg) * 1000.0, 1)
        if lifted < platform_kg:
            out["note"] = "this balloon cannot lift the platform: no ballast makes it neutral"
    return out
