"""The mixer inverts the nominal model wherever the request is feasible, keeps altitude and yaw
ahead of lateral when it is not, and the two F1 inversions agree."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation.core.flight.allocation import mix, mix_recovery, mix_spin, recovery_motors
from groundstation.core.flight.controller import ControllerConfig
from groundstation.core.flight.nominal import MOTOR_DIRECTIONS, MOTOR_YAW_SIGN, NominalModel

MODEL = NominalModel()
M_MAX = MODEL.thrust_max_n
FLOOR = 0.008

motor = st.floats(FLOOR, 0.9 * M_MAX)


@settings(max_examples=400, deadline=None)
@given(motor, motor, motor, motor)
def test_mixer_inverts_the_nominal_model_for_any_feasible_request(m1: float, m2: float, m3: float, m4: float) -> None:
    """A request made by some motor setting (so it is feasible) is met by the mixer's output."""
    want = MODEL.forward(np.array([[m1, m2, m3, m4]]))
    ax, ay, az, tau = (np.asarray(w) for w in want)
    got, lateral = mix(MODEL, ax, ay, az, tau, M_MAX, FLOOR)
    assert np.all(got >= 0.0) and np.all(got <= M_MAX + 1e-12)
    gx, gy, gz, gt = MODEL.forward(got)
    assert lateral[0] > 0.999  # on the floor boundary the Newton tolerance may trim a hair
    np.testing.assert_allclose([gx[0], gy[0]], [ax[0], ay[0]], atol=1e-4)
    np.testing.assert_allclose(gt[0], tau[0], atol=1e-6)
    np.testing.assert_allclose(gz[0], az[0], atol=1e-3)  # m/s^2, after the mixer's Newton steps


@settings(max_examples=200, deadline=None)
@given(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(0.0, 0.2), st.floats(-0.3, 0.3))
def test_an_infeasible_lateral_request_is_scaled_and_yaw_is_kept(ax: float, ay: float, az: float, tau: float) -> None:
    """Lateral gives way: the push keeps its direction, the motors stay in range, and yaw is met."""
    a = [np.array([v]) for v in (ax, ay, az, tau)]
    got, lateral = mix(MODEL, a[0], a[1], a[2], a[3], M_MAX, FLOOR)
    assert np.all(got >= 0.0) and np.all(got <= M_MAX + 1e-12)
    gx, gy, _, gt = MODEL.forward(got)
    assert 0.0 <= lateral[0] <= 1.0
    np.testing.assert_allclose([gx[0], gy[0]], [lateral[0] * ax, lateral[0] * ay], atol=1e-6)
    np.testing.assert_allclose(gt[0], tau, atol=1e-6)


@settings(max_examples=400, deadline=None)
@given(st.floats(0.0, 0.3), st.floats(0.0, 0.3))
def test_f1_closed_form_equals_newton_raphson(q1: float, q2: float) -> None:
    az, tau = MODEL.f1(np.array([q1]), np.array([q2]))
    c1, c2 = MODEL.f1_inverse(az, tau)
    n1, n2 = MODEL.f1_inverse_newton(az, tau)
    np.testing.assert_allclose([c1[0], c2[0]], [q1, q2], atol=1e-7)
    np.testing.assert_allclose([n1[0], n2[0]], [c1[0], c2[0]], atol=1e-7)


PHASES = (np.arange(200) + 0.5) / 200  # one period of A's and C's turns beside B


def _over_a_period(failed: int, f_body: np.ndarray, tau: float) -> np.ndarray:
    """The recovery allocation at every phase of one period, (phases, 4)."""
    k = len(PHASES)
    return mix_recovery(MODEL, np.full(k, failed), np.tile(f_body, (k, 1)), np.full(k, tau), PHASES)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 3), st.floats(0.0, 0.12), st.floats(-1.0, 1.0))
def test_recovery_pushes_within_45_deg_of_the_opposite_motor_with_no_torque(
    failed: int, push: float, lean: float
) -> None:
    """Any push within the cone around B is met on average with no mean torque, the failed motor
    stays off, and never do its two neighbours (an opposite pair, which sinks hard) run together."""
    _, ib, _ = recovery_motors(np.array(failed))
    ub = MOTOR_DIRECTIONS[ib]
    across = np.array([-ub[1], ub[0]])
    f_body = push * (ub + lean * across) / np.sqrt(1.0 + lean * lean)
    m = _over_a_period(failed, f_body, 0.0)
    assert np.all(m >= 0.0) and np.all(m <= M_MAX + 1e-12)
    assert np.all(m[:, failed] == 0.0)
    assert not np.any((m[:, (failed + 1) % 4] > 0) & (m[:, (failed + 3) % 4] > 0))
    bx, by, _, tau = MODEL.forward(m)
    mass = 1.0 / (np.sqrt(2.0) * MODEL.k_lat)
    np.testing.assert_allclose([bx.mean() * mass, by.mean() * mass], f_body, atol=2e-3 * M_MAX + 0.01 * push)
    assert abs(tau.mean()) <= 0.01 * MODEL.cpsi * M_MAX


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 3), st.floats(0.02, 0.3))
def test_recovery_turns_the_free_way_without_a_net_push(failed: int, tau: float) -> None:
    """The turn B's own torque does not make comes from A and C in turn: the yaw acceleration
    asked for, with no mean push; the other way B turns it and pushes along its direction."""
    _, ib, _ = recovery_motors(np.array(failed))
    free = -MOTOR_YAW_SIGN[ib] * tau
    bx, by, _, got = MODEL.forward(_over_a_period(failed, np.zeros(2), free))
    np.testing.assert_allclose(got.mean(), free, rtol=0.02)
    assert np.hypot(bx.mean(), by.mean()) <= 0.02 * tau / MODEL.cpsi * MODEL.k_lat * np.sqrt(2.0)
    bx, by, _, got = MODEL.forward(_over_a_period(failed, np.zeros(2), -free))
    np.testing.assert_allclose(got.mean(), -free, rtol=0.02)
    push = np.array([bx.mean(), by.mean()])
    np.testing.assert_allclose(push / np.linalg.norm(push), MOTOR_DIRECTIONS[ib], atol=1e-9)


CFG = ControllerConfig()
HEADINGS = (np.arange(360) + 0.5) * (2.0 * np.pi / 360)  # one turn of a spinning vehicle


def _spin_turn(failed: int, push_earth: np.ndarray, spin_rate: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The spinning allocation at every heading of one turn: thrusts (headings, 4), the mean push in
    the earth frame (N) and the mean yaw acceleration."""
    c, s = np.cos(HEADINGS), np.sin(HEADINGS)
    f_body = np.stack([c * push_earth[0] + s * push_earth[1], -s * push_earth[0] + c * push_earth[1]], 1)
    k = len(HEADINGS)
    _, ib, _ = recovery_motors(np.array(failed))
    yaw_rate = -MOTOR_YAW_SIGN[ib] * spin_rate  # the way A and C turn it
    m = mix_spin(
        MODEL,
        np.full(k, failed),
        f_body,
        np.full(k, yaw_rate),
        window_rad=CFG.recover_window_rad,
        push_gain=CFG.recover_push_gain,
        spin_ref=CFG.recover_spin_rate,
        spin_gain=CFG.recover_spin_gain,
        spin_max=CFG.recover_spin_max,
    )
    bx, by, _, tau = MODEL.forward(m)
    mass = 1.0 / (np.sqrt(2.0) * MODEL.k_lat)
    push = mass * np.array([(c * bx - s * by).mean(), (s * bx + c * by).mean()])
    return m, push, tau.mean()


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 3), st.floats(0.004, 0.04), st.floats(-np.pi, np.pi))
def test_spinning_recovery_pushes_along_the_request_over_a_turn(failed: int, size: float, angle: float) -> None:
    """Spinning at its rate, the three motors left push, averaged over a turn, along the push asked
    for in the earth frame, more for a larger request; the failed motor stays off, its two
    neighbours (an opposite pair, which sinks hard) never run together, and the torque left keeps
    the vehicle turning the way A and C turn it."""
    want = size * np.array([np.cos(angle), np.sin(angle)])
    m, push, tau = _spin_turn(failed, want, CFG.recover_spin_rate)
    assert np.all(m >= 0.0) and np.all(m <= M_MAX + 1e-12)
    assert np.all(m[:, failed] == 0.0)
    assert not np.any((m[:, (failed + 1) % 4] > 0) & (m[:, (failed + 3) % 4] > 0))
    assert np.dot(push, want) / (np.linalg.norm(push) * size) > np.cos(np.radians(3.0))
    _, more, _ = _spin_turn(failed, 1.5 * want, CFG.recover_spin_rate)
    assert np.linalg.norm(more) > np.linalg.norm(push)
    _, ib, _ = recovery_motors(np.array(failed))
    assert -MOTOR_YAW_SIGN[ib] * tau > 0.0


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 3))
def test_spinning_recovery_keeps_the_spin_without_a_push_and_eases_off_above_its_limit(failed: int) -> None:
    """With nothing to push, a vehicle spinning too slowly is turned up (the way A and C turn it);
    one spinning faster than the limit gets less of that torque."""
    _, ib, _ = recovery_motors(np.array(failed))
    spin_way = -MOTOR_YAW_SIGN[ib]
    _, _, slow = _spin_turn(failed, np.zeros(2), 0.0)
    _, _, fast = _spin_turn(failed, np.array([0.02, 0.0]), CFG.recover_spin_max + 0.1)
    _, _, steady = _spin_turn(failed, np.array([0.02, 0.0]), CFG.recover_spin_rate)
    assert spin_way * slow > 0.0
    assert spin_way * fast < spin_way * steady
