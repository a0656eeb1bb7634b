"""Signs of the plant for each motor configuration (the CFD's four cases) and for yaw, and the
nominal model's agreement with Eq. 1 where the paper's STEP 1 uses it."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_bridge.params import PlantParams
from firmware_bridge.plant import Plant
from firmware_bridge.wind import WindConfig
from groundstation.core.flight.nominal import NominalModel

FULL = 65535.0


def _accel(pwm: list[float], steps: int = 40) -> tuple[np.ndarray, float]:
    """Steady acceleration (earth frame) and yaw acceleration of a vehicle at rest under pwm."""
    plant = Plant(1, start_pos=np.array([0.0, 0.0, 50.0]))
    for _ in range(steps):
        plant.vel[:] = 0.0
        plant.wz[:] = 0.0
        plant.psi[:] = 0.0
        plant.step(np.array([pwm]), 0.01)
    plant.vel[:] = 0.0
    plant.wz[:] = 0.0
    wz_before = plant.wz[0]
    plant.step(np.array([pwm]), 0.01)
    return plant.accel[0].copy(), (plant.wz[0] - wz_before) / 0.01


def test_vertical_follows_the_cfd_for_each_motor_configuration() -> None:
    net = PlantParams().net_accel_mps2
    all_four = _accel([FULL] * 4)[0][2] + net
    opposite = _accel([FULL, 0, FULL, 0])[0][2] + net
    adjacent = _accel([FULL, FULL, 0, 0])[0][2] + net
    single = _accel([FULL, 0, 0, 0])[0][2] + net
    assert all_four > 0.5  # rises
    assert opposite < -0.5  # descends
    assert adjacent < 0 and abs(adjacent) < 0.5 * abs(opposite)  # descends, weakly
    assert abs(single) < 0.02  # negligible


def test_each_motor_pushes_along_its_diagonal_and_pairs_turn_opposite_ways() -> None:
    directions = {0: (-1, -1), 1: (-1, 1), 2: (1, 1), 3: (1, -1)}
    for motor, (sx, sy) in directions.items():
        pwm = [0.0] * 4
        pwm[motor] = FULL
        a, yaw = _accel(pwm)
        assert np.sign(a[0]) == sx and np.sign(a[1]) == sy
        assert abs(a[0]) > 0.3 and np.isclose(
            abs(a[0]), abs(a[1]), rtol=1e-3
        )  # along the diagonal (it turns a hair meanwhile)
        # q1 = M1 + M3 turns +yaw, q2 = M2 + M4 turns -yaw (Eq. 1).
        assert np.sign(yaw) == (1 if motor in (0, 2) else -1)


def test_the_empty_vehicle_sinks_with_its_trim_and_never_spins() -> None:
    a, yaw = _accel([0.0] * 4)
    assert a[2] < 0 and abs(a[2] + PlantParams().net_accel_mps2) < 1e-9
    assert yaw == 0.0


def test_friction_holds_a_landed_vehicle_until_an_updraft_beats_its_weight() -> None:
    """On the floor, motors off, in a 2 m/s breeze: it stays exactly where it landed; an updraft
    whose drag beats its 1 g of net weight lifts it and the breeze carries it off."""
    plant = Plant(2, wind=WindConfig(steady_mps=2.0))
    plant.wind.velocity[1, 2] = 0.2  # the second one also feels an updraft
    start = plant.pos.copy()
    assert plant.on_ground.all()
    for _ in range(3000):
        plant.step(np.zeros((2, 4)), 0.01)
    assert np.array_equal(plant.pos[0], start[0])
    assert np.hypot(*(plant.pos[1, :2] - start[1, :2])) > 1.0


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 0.154), st.floats(0.0, 0.154))
def test_nominal_model_is_eq1_where_step1_uses_it(a: float, b: float) -> None:
    """With M1 = M3 and M2 = M4 the CFD-corrected vertical equals Eq. 1's Cz (q1 q2 - (q1 - q2)^2)."""
    model = NominalModel()
    m = np.array([[a, b, a, b]])
    _, _, az, tau = model.forward(m)
    q1, q2 = 2 * a, 2 * b
    assert np.isclose(az[0], model.cz * (q1 * q2 - (q1 - q2) ** 2), atol=1e-9)
    assert np.isclose(tau[0], model.cpsi * (q1 - q2))


def test_plant_parameters_all_carry_unit_and_provenance() -> None:
    allowed = {
        "paper Table 1",
        "paper Sec. 3.1",
        "paper Sec. 3.2",
        "paper Sec. 6, calibrated",
        "firmware",
        "assumption",
    }
    rows = PlantParams().provenance()
    assert rows
    for row in rows:
        assert row["unit"], row
        assert row["source"] in allowed, row
