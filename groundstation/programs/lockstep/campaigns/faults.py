"""`campaign faults`: one random motor cut at a random time in 10..40 s, plus as many flights without
a fault, for the paper's detector and ours: detection time, isolation, misses, false alarms,
recovery; and the same flights flown back and landed on four motors for reference."""

from __future__ import annotations

import math

import numpy as np

from firmware_bridge.params import PlantParams
from firmware_bridge.plant import FaultPlan, Plant
from groundstation.core.flight.controller import Mode
from groundstation.core.flight.core import FlightCore
from groundstation.core.flight.params import FlightParams
from groundstation.core.mission.model import Geofence
from groundstation.programs.lockstep.campaigns.common import HOVER_HEIGHT_M, gusty
from groundstation.programs.lockstep.engine import Engine, Task, chunk_seed, chunks
from groundstation.programs.lockstep.harness import lockstep
from groundstation.programs.lockstep.scenario import Patrol, percentile, take_off_at
from protocols.json_types import JsonObject

FAULT_FLIGHT_S = 60.0
RECOVERY_POINT = (0.0, 0.0, 0.0)
FLIGHT_FENCE = Geofence(
    min=(-4.0, -4.0, -0.01), max=(4.0, 4.0, 3.0)
)  # judged on the truth: ever outside it fails a landing


def fault_scenario(n: int, seed: int) -> tuple[np.ndarray, ...]:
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


class Landings:
    """Evaluation from the truth: where each vehicle first touched down once it was landing (the
    recovery ends there: the service disarms on touchdown), where it is at the end of the flight,
    whether it ever left the geofence, and its hardest ground contact."""

    def __init__(self, n: int) -> None:
        self.breached = np.zeros(n, bool)
        self.at = np.full((n, 2), np.nan)

    def tick(self, plant: Plant, landing: np.ndarray) -> None:
        self.breached |= ~FLIGHT_FENCE.contains_each(plant.pos)
        new = landing & plant.on_ground & np.isnan(self.at[:, 0])
        self.at[new] = plant.pos[new, :2]

    def judge(self, plant: Plant) -> dict[str, np.ndarray]:
        """Distances from the recovery point and the landing test, at touchdown and at the end."""
        soft = ~self.breached & (plant.touchdown_speed_mps <= 0.5)
        dist = np.hypot(self.at[:, 0] - RECOVERY_POINT[0], self.at[:, 1] - RECOVERY_POINT[1])
        dist_end = np.hypot(plant.pos[:, 0] - RECOVERY_POINT[0], plant.pos[:, 1] - RECOVERY_POINT[1])
        return {
            "landed": ~np.isnan(dist),
            "dist": dist,
            "ok": soft & (dist <= 0.5),
            "ok_end": soft & plant.on_ground & (dist_end <= 0.5),
        }


CHUNK_TRIALS = 5000  # fault trials per task (a batch of up to 10 000 vehicles, where the kernels run fastest)


def _four_motor_reference(n: int, seed: int, wind_mps: float, params: FlightParams | None = None
                          ) -> dict[str, np.ndarray]:
    """The fault flights again with no fault: at the fault's time the vehicle flies back on all
    four motors and descends onto the recovery point. The same landing test as a recovery, so the
    share that passes is what full actuation achieves in the same gusts. Per flight."""
    _, _, t_fault, hover, wp = (a[:n] for a in fault_scenario(n, seed))
    plant = Plant(n, seed=seed + 1, wind=gusty(wind_mps))
    core = FlightCore(n, seed=seed + 2, params=params)
    patrol = Patrol(core, wp, hover, start_s=6.0, speed_mps=0.4)
    landings = Landings(n)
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
        over = (
            returning
            & (sp.mode == Mode.GOTO)
            & (np.hypot(c.state.x - RECOVERY_POINT[0], c.state.y - RECOVERY_POINT[1]) < 0.25)
        )
        sp.mode[over] = Mode.DESCEND
        landings.tick(p, returning & (sp.mode == Mode.DESCEND))

    lockstep(plant, core, FAULT_FLIGHT_S, hook)
    return landings.judge(plant)


def _reference_figures(j: dict[str, np.ndarray]) -> JsonObject:
    return {
        "landed_within_0_5_m_fraction": round(float(j["ok"].mean()), 4),
        "landing_distance_p50_m": percentile(j["dist"], 50),
        "landing_distance_p90_m": percentile(j["dist"], 90),
        "within_0_5_m_at_flight_end_fraction": round(float(j["ok_end"].mean()), 4),
    }


def fault_flights(n: int, seed: int, wind_mps: float, detector: str, spin: bool = True,
                  params: FlightParams | None = None) -> dict[str, np.ndarray]:
    """2n flights (n with a motor cut, n without) with one detector driving the fault-tolerant
    switch; the recovery spins, or (`spin=False`) flies the heading-held blimp. Per flight: the
    fault flown, what the detector said, and the landing's judgement."""
    has_fault, motor, t_fault, hover, wp = fault_scenario(n, seed)
    total = 2 * n
    plant = Plant(total, seed=seed + 1, wind=gusty(wind_mps), faults=FaultPlan(motor, t_fault, np.zeros(total)))
    core = FlightCore(total, detector=detector, seed=seed + 2, params=params)
    core.setpoints.recovery[:] = RECOVERY_POINT
    core.setpoints.recover_spin[:] = spin
    patrol = Patrol(core, wp, hover, start_s=6.0, speed_mps=0.4)
    landings = Landings(total)
    peak = np.zeros(total)  # the detector's largest statistic over its threshold, flight by flight

    def hook(t: float, p: Plant, c: FlightCore) -> None:
        take_off_at(c, t, HOVER_HEIGHT_M)
        patrol.tick(t)
        landings.tick(p, c.setpoints.mode == Mode.RECOVER)
        for _, value, threshold in c.monitor.statistics():
            np.maximum(peak, value / threshold, out=peak)

    lockstep(plant, core, FAULT_FLIGHT_S, hook)
    st = core.faults
    return {"has_fault": has_fault, "motor": motor, "t_fault": t_fault, "detected": st.detected.copy(),
            "t_detect": st.t_detect.copy(), "isolated": st.motor.copy(), "breached": landings.breached,
            "touchdown_mps": plant.touchdown_speed_mps.copy(), "peak": peak, **landings.judge(plant)}


def detector_figures(f: dict[str, np.ndarray]) -> JsonObject:
    """One detector's figures over its flights (`fault_flights`, chunks concatenated)."""
    has_fault, t_fault, motor, detected = f["has_fault"], f["t_fault"], f["motor"], f["detected"]
    detected_after = detected & (f["t_detect"] >= t_fault)
    early = detected & (f["t_detect"] < t_fault)
    dt_detect = np.where(detected_after & has_fault, f["t_detect"] - t_fault, np.nan)
    correct = detected_after & (f["isolated"] == motor)
    recovered = has_fault & correct & f["ok"]
    nf = int(has_fault.sum())
    n_det = int((detected_after & has_fault).sum())
    return {
        "detect_p50_s": percentile(dt_detect, 50),
        "detect_p90_s": percentile(dt_detect, 90),
        "isolation_accuracy": round(float(correct[has_fault].sum()) / n_det, 4) if n_det else None,
        "missed": int((has_fault & ~detected).sum()),
        "false_alarms": int((~has_fault & detected).sum()),
        # how near the flights without a fault came to an alarm: the detector's largest statistic over
        # its threshold (an alarm needs more than 1; for the paper's, residuals crossing theirs is not yet one)
        "alarm_margin_p99": percentile(f["peak"][~has_fault], 99),
        "alarm_margin_max": percentile(f["peak"][~has_fault], 100),
        "early_alarms": int((has_fault & early).sum()),
        "fault_flights": nf,
        "no_fault_flights": len(has_fault) - nf,
        "recovered_fraction": round(float(recovered.sum()) / nf, 4) if nf else None,
        "recovered_at_flight_end_fraction": round(float((has_fault & correct & f["ok_end"]).sum()) / nf, 4)
        if nf
        else None,
        # every detected fault's delay after the cut, for the campaign report's CDF
        "detect_times_s": sorted(round(float(v), 3) for v in dt_detect[np.isfinite(dt_detect)]),
        "recovery_failures": {
            "wrong_or_no_isolation": int((has_fault & ~correct).sum()),
            "far_from_recovery_point": int((has_fault & correct & (f["dist"] > 0.5)).sum()),
            "not_landed": int((has_fault & correct & ~f["landed"]).sum()),
            "geofence_breach": int((has_fault & correct & f["breached"]).sum()),
            "hard_touchdown": int((has_fault & correct & (f["touchdown_mps"] > 0.5)).sum()),
        },
    }


def fault_batch(n: int, seed: int, wind_mps: float, detector: str, spin: bool = True) -> JsonObject:
    """One detector's figures over one batch of 2n flights (`fault_flights`)."""
    return detector_figures(fault_flights(n, seed, wind_mps, detector, spin))


def joined(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Chunks' per-flight results as one, in chunk order."""
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def _tasks(n: int, seed: int, wind_mps: float, params: FlightParams | None = None
           ) -> list[Task[dict[str, np.ndarray]]]:
    """The campaign's chunks: ours, the paper's and the four-motor reference, chunk by chunk."""
    out: list[Task[dict[str, np.ndarray]]] = []
    for j, c in chunks(n, CHUNK_TRIALS):
        s = chunk_seed(seed, j)
        out += [Task(fault_flights, (c, s, wind_mps, name, True, params), 2 * c, f"chunk {j} of the {name} detector")
                for name in ("beavis", "paper")]
        out.append(Task(_four_motor_reference, (c, s, wind_mps, params), c, f"chunk {j} of the four-motor reference"))
    return out


def _running(done: dict[int, dict[str, np.ndarray]]) -> str:
    """The running summary: ours so far."""
    ours = [done[i] for i in sorted(done) if i % 3 == 0]
    if not ours:
        return ""
    fig = detector_figures(joined(ours))
    return f"recovered {fig['recovered_fraction']}, false alarms {fig['false_alarms']}"


def run(n: int = 100, seed: int = 0, wind_mps: float = 1.0, engine: Engine | None = None,
        params: FlightParams | None = None) -> dict:
    """Rotor-fault detection, isolation and recovery, the paper's detector beside ours."""
    p = PlantParams()
    hover_frac = math.sqrt(p.net_accel_mps2 / (4 * p.cz)) / p.thrust_max_n
    results = (engine or Engine()).map(_tasks(n, seed, wind_mps, params), _running)
    beavis, paper = (detector_figures(joined(results[k::3])) for k in (0, 1))
    reference = _reference_figures(joined(results[2::3]))
    out: JsonObject = {"detectors": {"paper": paper, "beavis": beavis}, "four_motor_reference": reference}
    out.update(
        {
            "n": n,
            "seed": seed,
            "wind_mps": wind_mps,
            "flight_s": FAULT_FLIGHT_S,
            "fault": "one random motor stops at a random time in [10, 40] s, half the flights hovering, "
            "half on a waypoint loop",
            "observability": (
                f"trim: the balloon is {p.net_weight_kg * 1000:.1f} g heavy, so hover runs all four motors "
                f"(~{100 * hover_frac:.0f}% thrust each) and the allocation keeps every running motor at or above "
                f"a floor; a cut motor always shows in the residuals"
            ),
            "recovered_means": (
                "correct motor isolated, first touchdown after the switch within 0.5 m of the recovery point, "
                "never outside the geofence, no ground contact faster than 0.5 m/s"
            ),
            "recovered_at_flight_end_means": "the same, but within 0.5 m and on the ground at the end of the "
            "60 s flight",
            "four_motor_reference_means": (
                "the fault flights flown again without the fault: at the fault's time they fly back on all four "
                "motors and descend onto the recovery point, judged by the same landing test"
            ),
            "paper": {"detect_p90_s": 5.5},
        }
    )
    return out
