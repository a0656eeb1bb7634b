"""Control allocation: requested accelerations -> four motor thrusts within 0..M_max.

Derived from Eq. 1 (the paper's printed mixing neither keeps M1 + M3 = q1 nor inverts Eq. 1):
    M3 - M1 = (a_x + a_y) / (2 k),  M4 - M2 = (a_x - a_y) / (2 k),  M1 + M3 = q1,  M2 + M4 = q2
with k = Eq. 1's lateral gain. Altitude and yaw take priority: q1 and q2 are kept and the lateral
request is scaled down, its direction kept, until every motor fits.
"""

from __future__ import annotations

import numpy as np

from groundstation.core.flight.nominal import MOTOR_DIRECTIONS, MOTOR_YAW_SIGN, NominalModel


def mix(
    model: NominalModel,
    ax_b: np.ndarray,
    ay_b: np.ndarray,
    az: np.ndarray,
    tau: np.ndarray,
    m_max: float,
    m_floor: np.ndarray | float = 0.0,
    free_yaw: np.ndarray | None = None,
    iterations: int = 6,
) -> tuple[np.ndarray, np.ndarray]:
    """Motor thrusts (N, 4) for body (a_x, a_y), a_z and tau_z, and the fraction of the lateral
    request that fitted (1 = all of it).

    STEP 1 gives (q1, q2) from F1^-1; splitting a pair for lateral thrust costs lift (CFD), so q2 is
    then raised by Newton steps, q1 - q2 (the yaw torque) held, until the split pairs give a_z
    again. `m_floor` keeps every motor of a running pair at least that high, so that a motor
    failure always shows in the residuals. Where `free_yaw` is set the heading is not held: each
    pair carries its own share of the lateral push, `tau` adds only damping, and the torque left
    turns the body until the push is along a two-motor axis, where it vanishes (the paper's
    cheaper "translation only").
    """
    a = az / model.cz
    pair_max = 2.0 * m_max
    # A pair has most room for a split at q = M_max (M_max - floor): ask no more than that, or the
    # pairs are driven to full to make room and all four motors at full lift it away.
    s1, s2, pre = _split(model, ax_b, ay_b, m_max - m_floor)
    d = _pair_difference(model, a, tau, s1, s2, pair_max, free_yaw)
    q1, q2, q2_0 = _pair_sums(model, az, a, d, s1, s2, pair_max, iterations)
    scale = _fit(q1, q2, s1, s2, m_floor, pair_max)
    lateral = pre * scale
    s1 = s1 * scale
    s2 = s2 * scale
    # Where the split had to shrink, the pairs come back down with it (no lift bought for a
    # push that was not made); the lift lost to the smaller split is left to the feedback.
    cut = scale < 0.999  # a real cut, not the Newton tolerance on the floor boundary
    if cut.any():
        q2 = np.where(cut, np.minimum(np.maximum(q2_0, np.maximum(np.abs(s2), np.abs(s1) - d)), pair_max), q2)
        q1 = np.where(cut, np.minimum(np.maximum(q2 + d, 0.0), pair_max), q1)
    m = np.empty(q1.shape + (4,))
    m[..., 0] = q1 - s1
    m[..., 1] = q2 - s2
    m[..., 2] = q1 + s1
    m[..., 3] = q2 + s2
    m *= 0.5
    return np.minimum(np.maximum(m, 0.0), m_max), lateral


def _split(model: NominalModel, ax_b: np.ndarray, ay_b: np.ndarray,
           split_max: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each pair's split for the lateral request (M3 - M1 and M4 - M2, halved), no more than
    `split_max`; (s1, s2, the share of the request kept)."""
    half = 0.5 / model.k_lat
    s1 = half * (ax_b + ay_b)
    s2 = half * (ax_b - ay_b)
    pre = np.minimum(1.0, split_max / np.maximum(np.maximum(np.abs(s1), np.abs(s2)), 1e-12))
    return s1 * pre, s2 * pre, pre


def _pair_difference(
    model: NominalModel,
    a: np.ndarray,
    tau: np.ndarray,
    s1: np.ndarray,
    s2: np.ndarray,
    pair_max: float,
    free_yaw: np.ndarray | None,
) -> np.ndarray:
    """d = q1 - q2 for the yaw torque. Yaw torque costs lift (Eq. 1: -Cz d^2): at the requested
    a_z no pair can exceed 2 M_max only while |d| <= (-P + sqrt(5 P^2 - 4 a)) / 2, P = 2 M_max
    (from q_hi = P); beyond that the torque is cut, not the altitude."""
    d_max = np.minimum(pair_max, 0.5 * (-pair_max + np.sqrt(np.maximum(5.0 * pair_max**2 - 4.0 * a, pair_max**2))))
    d = tau / model.cpsi
    if free_yaw is not None:
        d = np.where(free_yaw, np.abs(s1) - np.abs(s2) + d, d)
    return np.minimum(np.maximum(d, -d_max), d_max)


def _pair_sums(
    model: NominalModel,
    az: np.ndarray,
    a: np.ndarray,
    d: np.ndarray,
    s1: np.ndarray,
    s2: np.ndarray,
    pair_max: float,
    iterations: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q1 and q2 that give a_z with the pairs split: F1^-1, then Newton steps on q2 from above,
    d held; (q1, q2, F1^-1's q2)."""
    _, q2_0 = model.f1_inverse(az, model.cpsi * d)
    lo = np.maximum(np.abs(s2), np.abs(s1) - d)
    q2 = np.maximum(q2_0, lo) + 0.5 * (np.abs(s1) + np.abs(s2)) * (q2_0 > 0)  # Newton from above
    s1_sq, s2_sq = s1 * s1, s2 * s2
    for _ in range(iterations):
        v, dv = model.vertical_split(q2 + d, q2, s1_sq, s2_sq)
        q2 = np.maximum(q2 - (v - a) / np.maximum(dv, 1e-6), lo)
    return np.minimum(np.maximum(q2 + d, 0.0), pair_max), np.minimum(q2, pair_max), q2_0


def _fit(
    q1: np.ndarray, q2: np.ndarray, s1: np.ndarray, s2: np.ndarray, m_floor: np.ndarray | float, pair_max: float
) -> np.ndarray:
    """The share of the split that fits: room for |s| in each pair keeps both motors within
    [floor, m_max] (floor only where it fits); altitude and yaw come first."""
    f1 = np.minimum(m_floor, 0.5 * q1)
    f2 = np.minimum(m_floor, 0.5 * q2)
    room1 = np.minimum(q1 - 2.0 * f1, pair_max - q1)
    room2 = np.minimum(q2 - 2.0 * f2, pair_max - q2)
    need = np.maximum(np.abs(s1) / np.maximum(room1, 1e-12), np.abs(s2) / np.maximum(room2, 1e-12))
    return 1.0 / np.maximum(need, 1.0)


def recovery_motors(failed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For a failed motor (0..3): its two neighbours A and C (opposite each other) and B, the
    motor opposite the failed one."""
    return (failed + 1) % 4, (failed + 2) % 4, (failed + 3) % 4


def mix_recovery(
    model: NominalModel, failed: np.ndarray, f_body: np.ndarray, tau: np.ndarray, a_turn: np.ndarray
) -> np.ndarray:
    """Fault-tolerant allocation: body force (N, 2) in newtons and yaw acceleration on the three
    motors left, never more than two adjacent ones at a time (A or C with B, the paper's blimp on
    an adjacent pair; A and C together would be an opposite pair, which sinks hard).

    The neighbours take turns (`a_turn`: A's turn, else C's), so the mean thrusts are what count:
    B = b, A + C = b - delta with delta = T_B - (T_A + T_C) the torque, and A - C the push across
    B. Yaw keeps priority; the push is the nearest to the request that leaves the torque. A and C
    alternating at equal thrust turn the vehicle with no net push, so the turn B does not make
    is free.
    """
    ia, ib, ic = recovery_motors(failed)
    ua, ub = MOTOR_DIRECTIONS[ia], MOTOR_DIRECTIONS[ib]
    fa = f_body[:, 0] * ua[:, 0] + f_body[:, 1] * ua[:, 1]
    fb = f_body[:, 0] * ub[:, 0] + f_body[:, 1] * ub[:, 1]
    t_max = model.thrust_max_n
    delta = MOTOR_YAW_SIGN[ib] * tau / model.cpsi
    b = np.where(np.abs(fa) <= fb - delta, fb, 0.5 * (np.abs(fa) + delta + fb))
    b = np.clip(b, np.maximum(delta, 0.0), t_max)
    shared = np.clip(b - delta, 0.0, t_max)
    across = np.clip(fa, -shared, shared)
    # A runs for the share (1 + across / shared) / 2 of the time, C for the rest, at `shared`.
    a_on = a_turn < 0.5 * (1.0 + across / np.maximum(shared, 1e-9))
    m = np.zeros(failed.shape + (4,))
    rows = np.arange(failed.shape[0])
    m[rows, ib] = b
    m[rows, np.where(a_on, ia, ic)] = shared
    return m


def mix_spin(
    model: NominalModel,
    failed: np.ndarray,
    f_body: np.ndarray,
    yaw_rate: np.ndarray,
    *,
    window_rad: float,
    push_gain: float,
    spin_ref: float,
    spin_gain: float,
    spin_max: float,
) -> np.ndarray:
    """Fault-tolerant allocation that turns instead of holding a heading: the body spins the way
    A and C turn it, and each of the three motors left fires while its direction sweeps within
    `window_rad` of the wanted push (body force (N, 2) in newtons), harder the closer it is.

    Spinning makes every direction reachable without first turning B towards it, the turn that
    costs a three-motor vehicle most (see `campaign recovery-bound`). A and C, both turning it the
    same way, fire twice as often as B, so the push itself keeps the spin going; below `spin_ref`
    (rad/s, the yaw rate measured the way A and C turn) the one of A and C nearer the push adds
    thrust for the spin, above `spin_max` they ease off. A and C are opposite each other and
    never fire together (an opposite pair sinks hard); adjacent windows overlap only near their edges.
    """
    ia, ib, ic = recovery_motors(failed)
    spin_rate = -MOTOR_YAW_SIGN[ib] * yaw_rate
    t_max = model.thrust_max_n
    size = np.hypot(f_body[:, 0], f_body[:, 1])
    hx = f_body[:, 0] / np.maximum(size, 1e-12)
    hy = f_body[:, 1] / np.maximum(size, 1e-12)
    edge = np.cos(window_rad)
    rows = np.arange(failed.shape[0])
    m = np.zeros(failed.shape + (4,))
    align_a = hx * MOTOR_DIRECTIONS[ia, 0] + hy * MOTOR_DIRECTIONS[ia, 1]
    for j, align in ((ia, align_a), (ib, hx * MOTOR_DIRECTIONS[ib, 0] + hy * MOTOR_DIRECTIONS[ib, 1]), (ic, -align_a)):
        m[rows, j] = np.minimum(t_max, push_gain * size * np.clip((align - edge) / (1.0 - edge), 0.0, 1.0))
    spinner = np.where(align_a >= 0.0, ia, ic)
    m[rows, spinner] = np.minimum(t_max, m[rows, spinner] + np.clip(spin_gain * (spin_ref - spin_rate), 0.0, t_max))
    fast = spin_rate > spin_max
    m[rows[fast], ia[fast]] *= 0.5
    m[rows[fast], ic[fast]] *= 0.5
    return m
