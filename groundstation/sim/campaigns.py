"""Campaigns: lockstep batch simulations that reproduce the paper's evaluation, each returning one
JSON-ready dict with the paper's figure beside ours under "paper"."""

from __future__ import annotations

import math
import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import TypeVar

import numpy as np

from firmware_bridge.atmosphere import G0, helium_lift_kg_per_m3, sphere_diameter_m, sphere_volume_m3
from firmware_bridge.battery import Battery
from firmware_bridge.params import PAPER_AXIS_SPEED_MPS, PAPER_PLANE_SPEED_MPS, PAPER_YAW_RATE_DPS, PlantParams
from firmware_bridge.plant import FaultPlan, Plant
from firmware_bridge.terrain import Box, Terrain
from firmware_bridge.wind import WindConfig
from groundstation.flight.allocation import recovery_motors
from groundstation.flight.controller import Mode
from groundstation.flight.core import FlightCore
from groundstation.flight.nominal import MOTOR_DIRECTIONS
from groundstation.sim.harness import DT, run
from groundstation.sim.scenario import Geofence, Patrol, percentile, take_off_at

Progress = Callable[[float], None] | None
A = TypeVar("A")
B = TypeVar("B")


def gusty(wind_mps: float) -> WindConfig:
    """Wind that never exceeds `wind_mps`: a steady quarter of it plus gusts up to the rest."""
    return WindConfig(steady_mps=0.25 * wind_mps, gust_max_mps=0.75 * wind_mps)


# --- faults ------------------------------------------------------------------------------------

FAULT_FLIGHT_S = 60.0
HOVER_HEIGHT_M = 1.5
RECOVERY_POINT = (0.0, 0.0, 0.0)


def _fault_scenario(n: int, seed: int) -> tuple[np.ndarray, ...]:
    """2n flights: which has a fault, its motor and time, hover or patrol, and the waypoints."""
    rng = np.random.default_rng(seed)
    total = 2 * n
    has_fault = np.arange(total) < n
    motor = np.where(has_fault, rng.integers(0, 4, total), -1)
    t_fault = np.where(has_fault, rng.uniform(10.0, 40.0, total), np.inf)
    hover = rng.random(total) < 0.5
    wp = rng.uniform(-2.0, 2.0, (total, 4, 3))
    wp[:, :, 2] = rng.uniform(1.2, 2.0, (total, 4))
    wp[:, 0] = np.where(hover[:, None], [0.0, 0.0, HOVER_HEIGHT_M], wp[:, 0])
    return has_fault, motor, t_fault, hover, wp


class _Landings:
    """Evaluation from the truth: where each vehicle first touched down once it was landing (the
    recovery ends there: the service disarms on touchdown), where it is at the end of the flight,
    whether it ever left the geofence, and its hardest ground contact."""

    def __init__(self, n: int) -> None:
        self.fence = Geofence()
        self.breached = np.zeros(n, bool)
        self.at = np.full((n, 2), np.nan)

    def tick(self, plant: Plant, landing: np.ndarray) -> None:
        self.breached |= ~self.fence.inside(plant.pos)
        new = landing & plant.on_ground & np.isnan(self.at[:, 0])
        self.at[new] = plant.pos[new, :2]

    def judge(self, plant: Plant) -> dict[str, np.ndarray]:
        """Distances from the recovery point and the landing test, at touchdown and at the end."""
        soft = ~self.breached & (plant.touchdown_speed_mps <= 0.5)
        dist = np.hypot(self.at[:, 0] - RECOVERY_POINT[0], self.at[:, 1] - RECOVERY_POINT[1])
        dist_end = np.hypot(plant.pos[:, 0] - RECOVERY_POINT[0], plant.pos[:, 1] - RECOVERY_POINT[1])
        return {"landed": ~np.isnan(dist), "dist": dist, "ok": soft & (dist <= 0.5),
                "ok_end": soft & plant.on_ground & (dist_end <= 0.5)}


def _four_motor_reference(n: int, seed: int, wind_mps: float, progress: Progress) -> dict:
    """The fault flights again with no fault: at the fault's time the vehicle flies back on all
    four motors and descends onto the recovery point. The same landing test as a recovery, so the
    share that passes is what full actuation achieves in the same gusts."""
    _, _, t_fault, hover, wp = (a[:n] for a in _fault_scenario(n, seed))
    plant = Plant(n, seed=seed + 1, wind=gusty(wind_mps))
    core = FlightCore(n, seed=seed + 2)
    patrol = Patrol(core, wp, hover, start_s=6.0, speed_mps=0.4)
    landings = _Landings(n)
    returning = np.zeros(n, bool)
    sp = core.setpoints

    def hook(t: float, p: Plant, c: FlightCore) -> None:
        take_off_at(c, t, HOVER_HEIGHT_M)
        patrol.tick(t)
        due = ~returning & (t >= t_fault)
        if due.any():
            returning[due] = True
            sp.mode[due] = Mode.GOTO
            sp.target[due, 2] = c.state.z[due]
        sp.target[returning, 0], sp.target[returning, 1] = RECOVERY_POINT[0], RECOVERY_POINT[1]  # not the patrol's
        over = returning & (sp.mode == Mode.GOTO) & (np.hypot(c.state.x - RECOVERY_POINT[0], c.state.y - RECOVERY_POINT[1]) < 0.25)
        sp.mode[over] = Mode.DESCEND
        landings.tick(p, returning & (sp.mode == Mode.DESCEND))

    run(plant, core, FAULT_FLIGHT_S, hook, progress)
    j = landings.judge(plant)
    return {"landed_within_0_5_m_fraction": round(float(j["ok"].mean()), 4), "landing_distance_p50_m": percentile(j["dist"], 50),
            "landing_distance_p90_m": percentile(j["dist"], 90),
            "within_0_5_m_at_flight_end_fraction": round(float(j["ok_end"].mean()), 4)}


def _fault_batch(n: int, seed: int, wind_mps: float, detector: str, progress: Progress, spin: bool = True) -> dict:
    """2n flights (n with a motor cut, n without) with one detector driving the fault-tolerant
    switch; the recovery spins, or (`spin=False`) flies the heading-held blimp."""
    has_fault, motor, t_fault, hover, wp = _fault_scenario(n, seed)
    total = 2 * n
    plant = Plant(total, seed=seed + 1, wind=gusty(wind_mps), faults=FaultPlan(motor, t_fault, np.zeros(total)))
    core = FlightCore(total, detector=detector, seed=seed + 2)
    core.setpoints.recovery[:] = RECOVERY_POINT
    core.setpoints.recover_spin[:] = spin
    patrol = Patrol(core, wp, hover, start_s=6.0, speed_mps=0.4)
    landings = _Landings(total)

    def hook(t: float, p: Plant, c: FlightCore) -> None:
        take_off_at(c, t, HOVER_HEIGHT_M)
        patrol.tick(t)
        landings.tick(p, c.setpoints.mode == Mode.RECOVER)

    run(plant, core, FAULT_FLIGHT_S, hook, progress)

    st = core.faults
    detected_after = st.detected & (st.t_detect >= t_fault)
    early = st.detected & (st.t_detect < t_fault)
    dt_detect = np.where(detected_after & has_fault, st.t_detect - t_fault, np.nan)
    correct = detected_after & (st.motor == motor)
    j = landings.judge(plant)
    recovered = has_fault & correct & j["ok"]
    nf = int(has_fault.sum())
    n_det = int((detected_after & has_fault).sum())
    return {
        "detect_p50_s": percentile(dt_detect, 50),
        "detect_p90_s": percentile(dt_detect, 90),
        "isolation_accuracy": round(float(correct[has_fault].sum()) / n_det, 4) if n_det else None,
        "missed": int((has_fault & ~st.detected).sum()),
        "false_alarms": int((~has_fault & st.detected).sum()),
        "early_alarms": int((has_fault & early).sum()),
        "fault_flights": nf,
        "no_fault_flights": total - nf,
        "recovered_fraction": round(float(recovered.sum()) / nf, 4) if nf else None,
        "recovered_at_flight_end_fraction": round(float((has_fault & correct & j["ok_end"]).sum()) / nf, 4) if nf else None,
        "recovery_failures": {
            "wrong_or_no_isolation": int((has_fault & ~correct).sum()),
            "far_from_recovery_point": int((has_fault & correct & (j["dist"] > 0.5)).sum()),
            "not_landed": int((has_fault & correct & ~j["landed"]).sum()),
            "geofence_breach": int((has_fault & correct & landings.breached).sum()),
            "hard_touchdown": int((has_fault & correct & (plant.touchdown_speed_mps > 0.5)).sum()),
        },
    }


def _beside(work: Callable[[], A], other: Callable[..., B], *args: object) -> tuple[A, B]:
    """`work()` here and `other(*args)` in a second process at the same time. The batches are
    independent and seeded, so the figures are those of running them one after the other, in
    about half the wall time on two cores (on one core they do run one after the other)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if cores < 2:
        return work(), other(*args)
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        later = pool.submit(other, *args)
        return work(), later.result()


def _paper_and_reference(n: int, seed: int, wind_mps: float) -> tuple[dict, dict]:
    """The `faults` campaign's other two batches, flown one after the other (in the second process)."""
    return _fault_batch(n, seed, wind_mps, "paper", None), _four_motor_reference(n, seed, wind_mps, None)


def faults(n: int = 100, seed: int = 0, wind_mps: float = 1.0, progress: Progress = None) -> dict:
    """Rotor-fault detection, isolation and recovery, the paper's detector beside ours."""
    p = PlantParams()
    hover_frac = math.sqrt(p.net_accel_mps2 / (4 * p.cz)) / p.thrust_max_n
    sub = None if progress is None else (lambda f: progress(0.6 * f))  # 2n flights here, 3n beside
    beavis, (paper, reference) = _beside(lambda: _fault_batch(n, seed, wind_mps, "beavis", sub), _paper_and_reference, n, seed, wind_mps)
    out = {"detectors": {"paper": paper, "beavis": beavis}, "four_motor_reference": reference}
    out.update({
        "n": n,
        "seed": seed,
        "wind_mps": wind_mps,
        "flight_s": FAULT_FLIGHT_S,
        "fault": "one random motor stops at a random time in [10, 40] s, half the flights hovering, half on a waypoint loop",
        "observability": (
            f"trim: the balloon is {p.net_weight_kg * 1000:.1f} g heavy, so hover runs all four motors "
            f"(~{100 * hover_frac:.0f}% thrust each) and the allocation keeps every running motor at or above "
            f"a floor; a cut motor always shows in the residuals"
        ),
        "recovered_means": ("correct motor isolated, first touchdown after the switch within 0.5 m of the recovery point, "
                            "never outside the geofence, no ground contact faster than 0.5 m/s"),
        "recovered_at_flight_end_means": "the same, but within 0.5 m and on the ground at the end of the 60 s flight",
        "four_motor_reference_means": (
            "the fault flights flown again without the fault: at the fault's time they fly back on all four "
            "motors and descend onto the recovery point, judged by the same landing test"
        ),
        "paper": {"detect_p90_s": 5.5},
    })
    return out


def recovery_bound(n: int = 100, seed: int = 0, wind_mps: float = 2.0, progress: Progress = None) -> dict:
    """How much of the recovery shortfall of the paper's heading-held blimp is the cost of turning,
    and how the spinning recovery compares: the `faults` campaign's fault flights flown spinning
    (as `faults` flies them), as the blimp, and as the blimp with instant, free turns.

    In the free-turn copy the harness, not the controller, sets the heading each tick: B (the motor
    opposite the isolated one) along the steady force the controller's own heading loop asks for,
    with no yaw rate, and the estimator's heading moved by the same angle. Everything else is the
    controller's, from its sensors. It is an experiment on the limit of the heading-held strategy,
    not a way to fly: what it misses is out of reach of any heading law with this guidance.
    """
    _, motor, t_fault, hover, wp = (np.concatenate([a[:n], a[:n]]) for a in _fault_scenario(n, seed))
    total = 2 * n
    plant = Plant(total, seed=seed + 1, wind=gusty(wind_mps), faults=FaultPlan(motor, t_fault, np.zeros(total)))
    core = FlightCore(total, seed=seed + 2)
    core.setpoints.recovery[:] = RECOVERY_POINT
    free_turns = np.arange(total) >= n  # the first n spin, the rest fly the blimp with free turns
    core.setpoints.recover_spin[:] = ~free_turns
    patrol = Patrol(core, wp, hover, start_s=6.0, speed_mps=0.4)
    landings = _Landings(total)

    def hook(t: float, p: Plant, c: FlightCore) -> None:
        take_off_at(c, t, HOVER_HEIGHT_M)
        patrol.tick(t)
        recovering = c.setpoints.mode == Mode.RECOVER
        landings.tick(p, recovering)
        turn = free_turns & recovering
        if turn.any():
            ref = c.controller.recover_ref[turn]
            _, ib, _ = recovery_motors(c.faults.motor[turn])
            want = np.arctan2(ref[:, 1], ref[:, 0]) - np.arctan2(MOTOR_DIRECTIONS[ib, 1], MOTOR_DIRECTIONS[ib, 0])
            c.estimator.s.yaw[turn] += want - p.psi[turn]
            p.psi[turn] = want
            p.wz[turn] = 0.0
            p.cos_psi, p.sin_psi = np.cos(p.psi), np.sin(p.psi)

    def fly() -> np.ndarray:
        run(plant, core, FAULT_FLIGHT_S, hook, progress)
        st = core.faults
        return st.detected & (st.t_detect >= t_fault) & (st.motor == motor) & landings.judge(plant)["ok"]

    ok, blimp = _beside(fly, _fault_batch, n, seed, wind_mps, "beavis", None, False)
    as_flown, free = ok[:n], ok[n:]
    hover = hover[:n]

    def share(x: np.ndarray) -> float | None:
        return round(float(x.mean()), 4) if x.size else None

    return {
        "n": n, "seed": seed, "wind_mps": wind_mps,
        "recovered_fraction": share(as_flown),
        "blimp_recovered_fraction": blimp["recovered_fraction"],
        "free_turn_recovered_fraction": share(free),
        "free_turn_hover_recovered_fraction": share(free[hover]),
        "free_turn_patrol_recovered_fraction": share(free[~hover]),
        "recovered_means": "spinning, as `campaign faults` flies them (the same flights, the same figure)",
        "blimp_means": "the paper's blimp: B's heading held along the force it needs, turning when that leaves the cone",
        "free_turn_means": ("the blimp with the heading set each tick to where its heading loop wants it, at no cost "
                            "in push or time; an upper bound for any heading law on this guidance"),
    }


# --- speed -------------------------------------------------------------------------------------

def speed(n: int = 1, seed: int = 0, wind_mps: float = 0.0, progress: Progress = None) -> dict:
    """Top speeds at full thrust (motors commanded directly, as the paper measured them) and the
    closed-loop recovery from a 50 deg/s spin."""
    p = PlantParams()
    full = 65535.0
    # +x: M3 + M4; +y: M2 + M3; diagonal: M3 alone; yaw: the q1 pair (M1 + M3, lateral cancels).
    pwm = np.array([[0, 0, full, full], [0, full, full, 0], [0, 0, full, 0], [full, 0, full, 0]])
    plant = Plant(4, seed=seed, start_pos=np.array([0.0, 0.0, 100.0]))  # high: the ground plays no part
    for k in range(2000):
        plant.step(pwm, DT)
        plant.wz[2] = 0.0  # M3 alone also turns it: hold the diagonal's heading (as a yaw loop would)
        if progress is not None and k % 100 == 0:
            progress(0.5 * k / 2000)
    v = np.hypot(plant.vel[:, 0], plant.vel[:, 1])

    # Spin recovery: hovering with heading held, a 50 deg/s spin is imposed; recovered when the
    # yaw rate stays under 5 deg/s.
    m = max(n, 1)
    sp_plant = Plant(m, seed=seed + 1, wind=gusty(wind_mps))
    core = FlightCore(m, seed=seed + 2)
    t_kick = 12.0
    last_fast = np.full(m, t_kick)

    def hook(t: float, pl: Plant, c: FlightCore) -> None:
        take_off_at(c, t, HOVER_HEIGHT_M)
        if abs(t - t_kick) < 1e-9:
            pl.wz[:] = math.radians(50.0)
        if t > t_kick:
            last_fast[np.abs(pl.yaw_rate_dps) >= 5.0] = t

    run(sp_plant, core, t_kick + 20.0, hook, None if progress is None else (lambda f: progress(0.5 + 0.5 * f)))
    passive = math.log(50.0 / 5.0) / p.yaw_drag_per_s
    return {
        "vx_max_mps": round(float(v[0]), 3),
        "vy_max_mps": round(float(v[1]), 3),
        "diag_max_mps": round(float(v[2]), 3),
        "plane_max_mps": round(float(v.max()), 3),
        "yaw_rate_max_dps": round(float(abs(plant.yaw_rate_dps[3])), 1),
        "spin_recovery_s": percentile(last_fast - t_kick, 90),
        "spin_passive_decay_s": round(passive, 2),
        "geometry": (
            "X mounting, each motor pushing its full thrust along a diagonal: two motors give sqrt(2) T "
            "along an axis, one gives T along a diagonal, so the axes are the fastest directions "
            "(diagonal = axis / sqrt(2)). Eq. 1 as printed gives each motor sqrt(2) T; the paper's "
            "measured ratio (diagonal 1.63 x axis) fits no geometry with symmetric drag, so the plant "
            "matches the headline 2.45 m/s as its fastest in-plane speed."
        ),
        "spin_recovery_means": "p90 over trials of the time until the yaw rate stays below 5 deg/s after a 50 deg/s spin, heading held",
        "paper": {"vx_max_mps": PAPER_AXIS_SPEED_MPS, "vy_max_mps": PAPER_AXIS_SPEED_MPS, "diag_max_mps": PAPER_PLANE_SPEED_MPS,
                  "plane_max_mps": PAPER_PLANE_SPEED_MPS, "yaw_rate_max_dps": PAPER_YAW_RATE_DPS, "spin_recovery_s": 8.0},
    }


# --- altitude step -----------------------------------------------------------------------------

STEP_FROM_M = 1.75
STEP_TO_M = 0.75
STEP_BAND_M = 0.10


def altitude_step(n: int = 200, seed: int = 0, wind_mps: float = 0.5, progress: Progress = None) -> dict:
    """The paper's acrylic sheet: at t = 0.5 s a 1 m tall sheet under the vehicle cuts the ToF
    separation from 1.75 m to 0.75 m; time until the separation is back within 0.1 m of 1.75 m."""
    settle_s = 15.0
    t_step = settle_s + 0.5
    sheet = Box(-3.0, 3.0, -3.0, 3.0, STEP_FROM_M - STEP_TO_M, appears_s=t_step)
    plant = Plant(n, seed=seed, wind=gusty(wind_mps), terrain=Terrain([sheet]))
    core = FlightCore(n, seed=seed + 1)
    core.setpoints.follow_terrain[:] = True
    back = np.full(n, np.nan)
    min_sep = np.full(n, np.inf)

    def hook(t: float, p: Plant, c: FlightCore) -> None:
        take_off_at(c, t, STEP_FROM_M)
        if t >= t_step:
            sep = p.pos[:, 2] - p.floor_m
            np.minimum(min_sep, sep, out=min_sep)
            hit = np.isnan(back) & (np.abs(sep - STEP_FROM_M) <= STEP_BAND_M)
            back[hit] = t - t_step

    run(plant, core, t_step + 10.0, hook, progress)
    return {
        "response_p50_s": percentile(back, 50),
        "response_p90_s": percentile(back, 90),
        "n": n,
        "not_back_in_10_s": int(np.isnan(back).sum()),
        "min_separation_m": round(float(min_sep.min()), 3),
        "wind_mps": wind_mps,
        "band_m": STEP_BAND_M,
        "paper": {"response_p90_s": 2.1},
    }


# --- balloon -----------------------------------------------------------------------------------

def balloon(altitude_m: float = 10.0, diameter_cm: float | None = None, progress: Progress = None) -> dict:
    """Helium volume and balloon diameter for neutral buoyancy with payloads of 0..200 g (the
    paper's Fig. 3), and the ballast a given balloon needs."""
    p = PlantParams()
    platform_kg = p.takeoff_mass_kg - 0.0574  # Table 1: platform without the ballast
    lift = helium_lift_kg_per_m3(altitude_m)
    rows = []
    for payload_g in range(0, 201, 20):
        mass = platform_kg + payload_g / 1000.0
        vol = mass / lift
        rows.append({"payload_g": payload_g, "helium_l": round(vol * 1000.0, 1), "diameter_cm": round(sphere_diameter_m(vol) * 100.0, 1)})
    out: dict = {
        "altitude_m": altitude_m,
        "helium_lift_g_per_l": round(lift, 4),
        "platform_g": round(platform_kg * 1000.0, 1),
        "payloads": rows,
        "takeoff_126g_diameter_cm": round(sphere_diameter_m(p.takeoff_mass_kg / lift) * 100.0, 1),
        "paper": {"note": "Table 1's 126.2 g take-off needs about 61 cm; the text's 55 cm lifts ~91 g and its 90 cm ~400 g"},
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


# --- lifetime ----------------------------------------------------------------------------------

LIFETIME_CAPS_PCT = (0, 25, 50, 75, 100)
PATROL_SPEED_MPS = 0.4
CRAZYFLIE_MASS_KG = 0.0291
LIFETIME_NET_WEIGHT_KG = 0.0001  # endurance flights are trimmed as close to neutral as the ballast allows
PAPER_LIFETIME_MIN = {"heading": {"100": 16.7, "25": 60.2}, "free_heading": {"100": 22.7, "25": 81.6}, "crazyflie_min": 6.6}


def discharge_minutes(current_a: float, p: PlantParams, soc: float = 1.0) -> float:
    """Minutes until the loaded cell voltage falls to the critical level at a steady current."""
    battery = Battery(p, 1, soc)
    draw = np.array([current_a])
    t, dt = 0.0, 1.0
    while t < 48 * 3600.0:
        battery.step(draw, dt)
        t += dt
        if battery.voltage_v[0] <= p.critical_voltage_v or battery.soc[0] <= 0.0:
            break
    return t / 60.0


def crazyflie_current_a(p: PlantParams) -> float:
    """A 29.1 g Crazyflie 2.1 hovering on the same motors: each motor lifts a quarter of its weight."""
    frac = math.sqrt(CRAZYFLIE_MASS_KG * G0 / 4.0 / p.thrust_max_n)  # PWM (and RPM) fraction
    return 4.0 * p.motor_current_full_a * frac**3 + p.electronics_current_a + p.radio_current_a


def lifetime(n: int = 1, seed: int = 0, wind_mps: float = 0.0, progress: Progress = None, window_s: float = 120.0) -> dict:
    """Flight minutes on one battery for duty-cycle caps 0..100 %, heading held or free, flying a
    diagonal patrol at 0.8 m/s; beside them a Crazyflie 2.1 on the same battery.

    The consumption of each configuration is measured over `window_s` of full simulation (plant,
    flight core, duty gating, the battery's own current model); the battery is then discharged
    at that mean current to the critical voltage.
    """
    p = PlantParams().with_(net_weight_kg=LIFETIME_NET_WEIGHT_KG)
    caps = np.array(LIFETIME_CAPS_PCT * 2, dtype=float) / 100.0
    free = np.repeat([False, True], len(LIFETIME_CAPS_PCT))
    k = len(caps)
    plant = Plant(k, p, seed=seed, wind=gusty(wind_mps))
    # No motors ever and no heading to hold: the station drops telemetry to 1 Hz.
    plant.radio_active = (caps > 0) | ~free
    core = FlightCore(k, seed=seed + 1)
    wp = np.tile(np.array([[[-2.0, -2.0, HOVER_HEIGHT_M], [2.0, 2.0, HOVER_HEIGHT_M]]]), (k, 1, 1))
    patrol = Patrol(core, wp, np.zeros(k, bool), start_s=6.0, speed_mps=PATROL_SPEED_MPS, heading_free=free, duty_cap=1.0)
    t_measure = 10.0
    used_before = np.zeros(k)

    def hook(t: float, pl: Plant, c: FlightCore) -> None:
        take_off_at(c, t, HOVER_HEIGHT_M)
        patrol.tick(t)
        if abs(t - t_measure) < 1e-9:
            used_before[:] = pl.battery.used_ah
            c.setpoints.duty_cap[:] = caps  # duty-cycle caps from here on, after a full-power take-off

    run(plant, core, t_measure + window_s, hook, progress)
    mean_a = (plant.battery.used_ah - used_before) * 3600.0 / window_s
    minutes = [round(discharge_minutes(float(i), p), 1) for i in mean_a]
    labels = [str(c) for c in LIFETIME_CAPS_PCT]
    half = len(labels)
    cf_min = round(discharge_minutes(crazyflie_current_a(p), p), 1)
    heading = dict(zip(labels, minutes[:half]))
    free_heading = dict(zip(labels, minutes[half:]))
    return {
        "heading": heading,
        "free_heading": free_heading,
        "crazyflie_min": cf_min,
        "mean_current_ma": {"heading": dict(zip(labels, np.round(mean_a[:half] * 1000, 1).tolist())),
                            "free_heading": dict(zip(labels, np.round(mean_a[half:] * 1000, 1).tolist()))},
        "patrol_laps": {"heading": dict(zip(labels, patrol.laps[:half].tolist())), "free_heading": dict(zip(labels, patrol.laps[half:].tolist()))},
        "workload": f"diagonal patrol (-2,-2) <-> (2,2) at {PATROL_SPEED_MPS} m/s and 1.5 m, motors gated to the cap in 2 s windows; "
                    f"consumption measured over {window_s:.0f} s, then the battery discharged to {p.critical_voltage_v} V at that current",
        "ratio_vs_crazyflie": {"heading_100": round(heading["100"] / cf_min, 2), "free_heading_25": round(free_heading["25"] / cf_min, 2)},
        "paper": {**PAPER_LIFETIME_MIN, "heading_0_min_over": 120, "free_heading_0_min_over": 120},
    }
