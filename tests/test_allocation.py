"""The mixer inverts the nominal model wherever the request is feasible, keeps altitude and yaw
ahead of lateral when it is not, and the two F1 inversions agree."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation.flight.allocation import mix, mix_pair, pair_after_failure
from groundstation.flight.nominal import NominalModel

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
    got, lateral = mix(MODEL, *a, M_MAX, FLOOR)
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


def test_blimp_mode_flies_on_the_adjacent_pair_the_paper_names() -> None:
    # M1 fails -> M4 off too, fly on M2 + M3 (paper Sec. 5.3); the same rule around the ring.
    assert pair_after_failure(np.array([0, 1, 2, 3])).tolist() == [[1, 2], [2, 3], [3, 0], [0, 1]]
    m = mix_pair(MODEL, np.array([0]), np.array([0.1]), np.array([0.2]), M_MAX)
    assert m[0, 0] == 0.0 and m[0, 3] == 0.0
    _, _, _, tau = MODEL.forward(m)
    np.testing.assert_allclose(tau[0], 0.2, atol=1e-9)
    assert np.isclose(m[0, 1] + m[0, 2], 0.1)
