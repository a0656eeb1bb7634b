"""Closed-loop flights of the real plant against the real flight core (lockstep, no sockets)."""

from __future__ import annotations

import numpy as np
import pytest

from firmware_bridge.plant import FaultPlan, Plant
from firmware_bridge.terrain import Box, Terrain
from firmware_bridge.wind import Gust, WindConfig
from groundstation.core.flight.controller import Mode
from groundstation.core.flight.core import FlightCore
from tests.flights import hover_flight


def test_hold_in_still_air_keeps_altitude_and_heading() -> None:
    """Sensor noise only: +-5 cm in altitude and +-3 deg in heading, 60 s of hold, 16 vehicles."""
    n = 16
    plant = Plant(n, seed=3)
    core = FlightCore(n, seed=3)
    z_err = np.zeros(n)
    yaw_err = np.zeros(n)

    def each(t: float, p: Plant, c: FlightCore) -> None:
        if t > 15.0:  # after take-off and settling
            np.maximum(z_err, np.abs(p.pos[:, 2] - 1.5), out=z_err)
            np.maximum(yaw_err, np.abs(np.degrees(p.psi)), out=yaw_err)

    hover_flight(plant, core, 75.0, each=each)
    assert z_err.max() <= 0.05, z_err
    assert yaw_err.max() <= 3.0, yaw_err
    assert not core.faults.detected.any()


def test_a_shadow_detector_watches_the_same_flight_and_changes_nothing() -> None:
    """The live station runs the paper's detector beside ours, for the pilot to compare: the flight
    is the same to the last PWM step as without it, and its residuals rise well past their hover
    levels after the fault (it does not alarm: ours acts first, and the spin to the recovery point
    breaks the paper's persistence test)."""
    plants = [Plant(4, seed=7, faults=FaultPlan(np.arange(4), np.full(4, 20.0), np.zeros(4))) for _ in range(2)]
    alone, watched = FlightCore(4, seed=7), FlightCore(4, seed=7, shadows=("paper",))
    peaks = {"hover": np.zeros(3), "fault": np.zeros(3)}

    def each(t: float, p: Plant, c: FlightCore) -> None:
        phase = "hover" if 12.0 < t < 20.0 else "fault" if 20.0 < t < 22.0 else None
        if phase:
            ratios = [np.max(v / threshold) for _, v, threshold in c.shadows[0].statistics()]
            np.maximum(peaks[phase], ratios, out=peaks[phase])

    hover_flight(plants[0], alone, 30.0)
    hover_flight(plants[1], watched, 30.0, each=each)
    assert np.array_equal(alone.pwm, watched.pwm)
    assert watched.shadows[0].name == "paper"
    hover, fault = peaks["hover"], peaks["fault"]  # (|e_wz|, |e_az|, persistence) over their thresholds
    assert hover[0] < 1.0 < fault[0] and fault[1] > 2.0 * hover[1], peaks
    beavis = watched.monitor.statistics()
    assert [name for name, _, _ in beavis] == ["CUSUM M1", "CUSUM M2", "CUSUM M3", "CUSUM M4"]
    assert all(v[i] > threshold for i, (_, v, threshold) in enumerate(beavis))  # each vehicle's failed motor


def test_the_faults_pane_plots_each_statistic_over_its_threshold() -> None:
    from groundstation.service.ui.panes.faults import residual_series
    from protocols.messages import FaultResiduals

    def row(t_s: float, cusum: float) -> FaultResiduals:
        return FaultResiduals(t_ns=int(t_s * 1e9), active="beavis", detectors=("beavis", "beavis", "paper"),
                              names=("CUSUM M1", "CUSUM M2", "|e_wz|"), values=(cusum, 0.0, 0.3),
                              thresholds=(60.0, 60.0, 0.15))

    series = residual_series([row(10.0, 30.0), row(10.1, 90.0)])
    assert list(series) == ["beavis", "paper"]
    names, (t, m1, m2) = series["beavis"]
    assert names == ("CUSUM M1", "CUSUM M2") and np.allclose(t, [-0.1, 0.0]) and np.allclose(m1, [0.5, 1.5])
    assert np.allclose(series["paper"][1][1], [2.0, 2.0]) and residual_series([]) == {}


@pytest.mark.parametrize("detector", ["beavis", "paper"])
def test_each_motor_is_isolated_in_a_scripted_flight(detector: str) -> None:
    """Vehicle i loses motor i at 20 s in hover; the detector names the right motor."""
    plant = Plant(4, seed=7, faults=FaultPlan(np.arange(4), np.full(4, 20.0), np.zeros(4)))
    core = FlightCore(4, detector=detector, seed=7)
    hover_flight(plant, core, 30.0)
    st = core.faults
    assert st.detected.all(), st.detected
    assert st.motor.tolist() == [0, 1, 2, 3]
    assert np.all(st.t_detect > 20.0)
    assert np.all(core.setpoints.mode == Mode.RECOVER)
    if detector == "beavis":
        assert np.all(st.t_detect - 20.0 < 1.5)
        assert np.all(st.confidence > 0.9)


def test_after_a_rotor_fault_the_spinning_recovery_lands_on_the_point() -> None:
    """Each motor in turn stops while hovering 1 m off the recovery point in a 0.5 m/s breeze with
    gusts: the vehicle spins on the three left (1-3 rad/s), comes down softly, and touches down
    within 0.5 m of the point, its failed motor never running again."""
    n = 8
    plant = Plant(n, seed=11, wind=WindConfig(steady_mps=0.5, gust_max_mps=0.5),
                  faults=FaultPlan(np.arange(n) % 4, np.full(n, 20.0), np.zeros(n)))
    core = FlightCore(n, seed=11)
    core.setpoints.recovery[:] = (1.0, 0.0, 0.0)
    landed_at = np.full((n, 2), np.nan)
    spin = []
    failed_ran = np.zeros(n, bool)

    def each(t: float, p: Plant, c: FlightCore) -> None:
        rec = c.setpoints.mode == Mode.RECOVER
        new = rec & p.on_ground & np.isnan(landed_at[:, 0])
        landed_at[new] = p.pos[new, :2]
        failed_ran[:] |= rec & (c.thrust[np.arange(n), np.maximum(c.faults.motor, 0)] > 0)
        if rec.any() and t > 25.0:
            spin.extend(np.abs(p.wz[rec & ~p.on_ground]))

    hover_flight(plant, core, 50.0, each=each)
    assert core.faults.motor.tolist() == (np.arange(n) % 4).tolist()
    assert not failed_ran.any()
    assert 1.0 < np.median(spin) < 3.0
    dist = np.hypot(landed_at[:, 0] - 1.0, landed_at[:, 1])
    assert np.all(dist <= 0.5), dist
    assert plant.touchdown_speed_mps.max() <= 0.5


def test_beavis_catches_half_a_motors_thrust_lost() -> None:
    plant = Plant(4, seed=8, faults=FaultPlan(np.arange(4), np.full(4, 20.0), np.full(4, 0.5)))
    core = FlightCore(4, seed=8)
    hover_flight(plant, core, 35.0)
    assert core.faults.detected.all()
    assert core.faults.motor.tolist() == [0, 1, 2, 3]


@pytest.mark.parametrize("detector", ["beavis", "paper"])
def test_a_scripted_gust_raises_no_alarm(detector: str) -> None:
    """A 2 m/s gust from four directions, with a yaw push, while hovering: no fault reported."""
    gusts = tuple(
        Gust(12.0 + 8.0 * k, 3.0, (2.0 * np.cos(a), 2.0 * np.sin(a), 0.2), 0.1 * (-1) ** k)
        for k, a in enumerate(np.radians([0.0, 90.0, 200.0, 300.0]))
    )
    n = 8
    plant = Plant(n, seed=9, wind=WindConfig(scripted=gusts))
    core = FlightCore(n, detector=detector, seed=9)
    moved = np.zeros(n)

    def each(t: float, p: Plant, c: FlightCore) -> None:
        np.maximum(moved, np.hypot(p.pos[:, 0], p.pos[:, 1]), out=moved)

    hover_flight(plant, core, 50.0, each=each)
    assert moved.max() > 0.2  # the gusts really pushed it
    assert not core.faults.detected.any()


def test_a_lasting_tof_step_is_terrain_and_a_spike_is_noise() -> None:
    """A 1 m sheet under a holding vehicle moves the terrain estimate, not the altitude; in
    altitude-following mode the same sheet makes it climb to keep its separation."""
    sheet = Box(-3, 3, -3, 3, 1.0, appears_s=15.0)
    plant = Plant(2, seed=11, terrain=Terrain([sheet]))
    core = FlightCore(2, seed=11)
    core.setpoints.follow_terrain[:] = [False, True]
    hover_flight(plant, core, 25.0, height_m=1.75)
    s = core.state
    assert abs(s.terrain[0] - 1.0) < 0.05 and abs(plant.pos[0, 2] - 1.75) < 0.05  # held altitude
    assert abs(s.terrain[1] - 1.0) < 0.05 and abs(plant.pos[1, 2] - plant.floor_m[1] - 1.75) < 0.1  # kept separation

    # A single wild reading is not a step.
    from groundstation.core.flight.estimator import Estimator
    from protocols.telemetry import SensorSample

    est = Estimator(1)
    one = np.ones(1)

    def sample(z_mm: float) -> SensorSample:
        return SensorSample(one * 0, one * 0, one * 0, one * 0, one, one * z_mm, one * 0, one * 0, one * 100, one * 4)

    for _ in range(200):
        est.update(sample(1500.0), np.zeros(1, bool))
    est.update(sample(400.0), np.zeros(1, bool))
    for _ in range(10):
        st = est.update(sample(1500.0), np.zeros(1, bool))
    assert abs(st.z[0] - 1.5) < 0.01 and st.terrain[0] == 0.0


def _still(n_ticks: int, gyro_dps: np.ndarray, zrange_mm: np.ndarray, flow_dx: np.ndarray | float = 0.0):
    """Samples of one vehicle, level and unaccelerated: its gyro, ToF and flow readings given per tick."""
    from protocols.telemetry import SensorSample

    one = np.ones(1)
    flow = np.broadcast_to(flow_dx, (n_ticks,))
    for k in range(n_ticks):
        yield SensorSample(one * k * 0.01, one * gyro_dps[k], one * 0, one * 0, one, one * zrange_mm[k],
                           one * flow[k], one * 0, one * 100, one * 4)


def test_a_wild_tof_reading_on_the_pad_leaves_the_gyros_bias_as_learnt() -> None:
    """Ten seconds at rest learn a 0.3 deg/s bias from readings with 0.1 deg/s of noise; a ToF spike
    (held two ticks) just before take-off does not start the mean again from the next reading."""
    rng = np.random.default_rng(4)
    gyro = 0.3 + 0.1 * rng.standard_normal(1003)
    gyro[-1] = 0.4  # (the reading after the spike: one sigma high)
    zrange = np.zeros(1003)
    zrange[1000:1002] = 900.0
    core = FlightCore(1, seed=4)
    for sample in _still(1003, gyro, zrange):
        core.step(sample)
    assert core.estimator.gyro_bias_dps[0] == pytest.approx(0.3, abs=0.01)


def test_the_flow_across_a_roofs_edge_is_scaled_by_the_height_the_tof_sees() -> None:
    """At 0.5 m/s and 1.5 m over the floor, then 0.5 m over a 1 m roof: two seconds on the roof are
    1.0 m of flow odometry, though the separation takes the step only once it has lasted."""
    from groundstation.core.flight.estimator import Estimator, EstimatorConfig

    cfg = EstimatorConfig()
    counts_per_m = cfg.flow_counts_per_px * cfg.flow_npix / cfg.flow_thetapix_rad  # (per m of travel over 1 m)
    heights = np.r_[np.full(300, 1.5), np.full(200, 0.5)]
    est = Estimator(1, cfg)
    edge_x = 0.0
    for k, sample in enumerate(_still(500, np.zeros(500), heights * 1000.0, 0.5 * cfg.dt * counts_per_m / heights)):
        s = est.update(sample, np.zeros(1, bool))
        edge_x = float(s.x[0]) if k == 299 else edge_x
    assert s.terrain[0] == pytest.approx(1.0, abs=0.01)
    assert float(s.x[0]) - edge_x == pytest.approx(1.0, abs=0.01)
