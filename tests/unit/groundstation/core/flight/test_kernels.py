"""The compiled steps: each vehicle of a batch flown exactly as it would be flown alone, and the
kernels against the formulas they compile on fixed inputs."""

from __future__ import annotations

import numpy as np

from firmware_bridge.plant import FaultPlan, Plant
from firmware_bridge.wind import WindConfig
from groundstation.core.flight.controller import Mode
from groundstation.core.flight.core import FlightCore
from groundstation.core.flight.nominal import NominalModel, forward1
from groundstation.programs.lockstep.scenario import take_off_at
from protocols.telemetry import SensorSample

DT = 0.01


def _row(sample: SensorSample, i: int) -> SensorSample:
    return SensorSample(*(np.array([getattr(sample, f)[i]]) for f in SensorSample.__dataclass_fields__))


def test_a_batch_flies_each_vehicle_as_it_would_fly_alone() -> None:
    """Four vehicles lose a motor each, two of them recovering as the blimp, in gusts: fed the same
    samples, a flight core of one per vehicle gives the batch's PWM at every tick (no vehicle's
    branch, recovery or pair switch, is taken for another)."""
    n = 4
    plant = Plant(n, seed=4, wind=WindConfig(steady_mps=0.5, gust_max_mps=1.0),
                  faults=FaultPlan(np.arange(n), np.array([14.0, 16.0, 18.0, 99.0]), np.zeros(n)))
    batch = FlightCore(n, seed=4, shadows=("paper",))
    alone = [FlightCore(1, seed=4, shadows=("paper",)) for _ in range(n)]
    for i, core in enumerate(alone):
        core.controller.duty_phase[:] = batch.controller.duty_phase[i]
    blimp = np.array([False, True, True, False])
    batch.setpoints.recover_spin[:] = ~blimp
    for i, core in enumerate(alone):
        core.setpoints.recover_spin[:] = not blimp[i]
    pwm = np.zeros((n, 4))
    for k in range(int(30.0 / DT)):
        sample = plant.step(pwm, DT)
        for core in (batch, *alone):
            take_off_at(core, plant.t, 1.5)
        if k == 2500:  # a descent for the one left whole: the pair switch runs while the others recover
            batch.setpoints.mode[3] = alone[3].setpoints.mode[0] = Mode.DESCEND
        pwm = batch.step(sample)
        for i, core in enumerate(alone):
            assert np.array_equal(core.step(_row(sample, i))[0], pwm[i]), (k, i)
    assert batch.faults.detected.tolist() == [True, True, True, False]


def test_the_model_kernel_is_eq_1() -> None:
    """Eq. 1 with M1 = M3 and M2 = M4 (the paper's STEP 1), and the lateral gain with the X mounting."""
    mdl = NominalModel()
    for m1, m2 in ((0.05, 0.02), (0.1, 0.1), (0.0, 0.07)):
        ax, ay, az, tau = forward1(mdl.packed, m1, m2, m1, m2)
        q1, q2 = 2 * m1, 2 * m2
        assert np.isclose(az, mdl.cz * (q1 * q2 - (q1 - q2) ** 2), rtol=1e-12, atol=1e-15)
        assert np.isclose(tau, mdl.cpsi * (q1 - q2)) and abs(ax) < 1e-15 and abs(ay) < 1e-15
    ax, ay, _, _ = forward1(mdl.packed, 0.0, 0.0, 0.1, 0.1)  # M3 + M4: along +x only
    assert np.isclose(ax, 0.2 / (np.sqrt(2.0) * mdl.mass_kg)) and abs(ay) < 1e-15


def test_the_plant_kernel_starts_a_fall_as_the_net_weight_says() -> None:
    """A vehicle at 1 m, motors off, still air: after one step its speed is the net weight's
    acceleration times dt, and it has moved that speed times dt (semi-implicit Euler)."""
    plant = Plant(1, seed=0, start_pos=np.array([0.0, 0.0, 1.0]))
    plant.step(np.zeros((1, 4)), DT)
    vz = -plant.p.net_accel_mps2 * DT
    assert np.isclose(plant.vel[0, 2], vz, rtol=1e-12) and np.isclose(plant.pos[0, 2], 1.0 + vz * DT, rtol=1e-12)
    assert plant.vel[0, 0] == plant.vel[0, 1] == 0.0 and not plant.on_ground[0]
