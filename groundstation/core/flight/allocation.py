"""Control allocation: requested accelerations -> four motor thrusts within 0..M_max.

Derived from Eq. 1 (the paper's printed mixing neither keeps M1 + M3 = q1 nor inverts Eq. 1):
    M3 - M1 = (a_x + a_y) / (2 k),  M4 - M2 = (a_x - a_y) / (2 k),  M1 + M3 = q1,  M2 + M4 = q2
with k = Eq. 1's lateral gain. Altitude and yaw take priority: q1 and q2 are kept and the lateral
request is scaled down, its direction kept, until every motor fits.

Each allocation is a compiled function of one vehicle (`mix1`, `mix_recovery1`, `mix_spin1`),
which the controller's compiled step calls per vehicle; `mix`, `mix_recovery` and `mix_spin` run
it over a batch for everything else.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from groundstation.core.flight.nominal import (
    MOTOR_DIRECTIONS,
    MOTOR_YAW_SIGN,
    ModelPack,
    NominalModel,
    f1_inverse_q2,
    vertical_split1,
)

Thrusts = tuple[float, float, float, float]


@njit(cache=True)
def mix1(mp: ModelPack, ax_b: float, ay_b: float, az: float, tau: float, m_max: float, m_floor: float,
         free_yaw: bool, iterations: int) -> tuple[float, float, float, float, float]:
    """One vehicle's motor thrusts for body (a_x, a_y), a_z and tau_z, and the fraction of the
    lateral request that fitted (1 = all of it); see `mix`."""
    a = az / mp.cz
    pair_max = 2.0 * m_max
    # A pair has most room for a split at q = M_max (M_max - floor): ask no more than that, or the
    # pairs are driven to full to make room and all four motors at full lift it away.
    half = 0.5 / mp.k_lat
    s1 = half * (ax_b + ay_b)
    s2 = half * (ax_b - ay_b)
    pre = min(1.0, (m_max - m_floor) / max(max(abs(s1), abs(s2)), 1e-12))
    s1 = s1 * pre
    s2 = s2 * pre

    # d = q1 - q2 for the yaw torque. Yaw torque costs lift (Eq. 1: -Cz d^2): at the requested a_z
    # no pair can exceed 2 M_max only while |d| <= (-P + sqrt(5 P^2 - 4 a)) / 2, P = 2 M_max (from
    # q_hi = P); beyond that the torque is cut, not the altitude.
    d_max = min(pair_max, 0.5 * (-pair_max + np.sqrt(max(5.0 * pair_max**2 - 4.0 * a, pair_max**2))))
    d = tau / mp.cpsi
    if free_yaw:
        d = abs(s1) - abs(s2) + d
    d = min(max(d, -d_max), d_max)

    # q1 and q2 that give a_z with the pairs split: F1^-1, then Newton steps on q2 from above, d held.
    q2_0 = f1_inverse_q2(mp, az, mp.cpsi * d)
    lo = max(abs(s2), abs(s1) - d)
    q2 = max(q2_0, lo) + 0.5 * (abs(s1) + abs(s2)) * (q2_0 > 0)
    s1_sq, s2_sq = s1 * s1, s2 * s2
    for _ in range(iterations):
        v, dv = vertical_split1(mp.adjacent_sink_ratio, q2 + d, q2, s1_sq, s2_sq)
        q2 = max(q2 - (v - a) / max(dv, 1e-6), lo)
    q1 = min(max(q2 + d, 0.0), pair_max)
    q2 = min(q2, pair_max)

    # The share of the split that fits: room for |s| in each pair keeps both motors within
    # [floor, m_max] (floor only where it fits); altitude and yaw come first.
    f1 = min(m_floor, 0.5 * q1)
    f2 = min(m_floor, 0.5 * q2)
    room1 = min(q1 - 2.0 * f1, pair_max - q1)
    room2 = min(q2 - 2.0 * f2, pair_max - q2)
    scale = 1.0 / max(max(abs(s1) / max(room1, 1e-12), abs(s2) / max(room2, 1e-12)), 1.0)
    lateral = pre * scale
    s1 = s1 * scale
    s2 = s2 * scale
    # Where the split had to shrink, the pairs come back down with it (no lift bought for a
    # push that was not made); the lift lost to the smaller split is left to the feedback.
    if scale < 0.999:  # a real cut, not the Newton tolerance on the floor boundary
        q2 = min(max(q2_0, max(abs(s2), abs(s1) - d)), pair_max)
        q1 = min(max(q2 + d, 0.0), pair_max)
    return (min(max((q1 - s1) * 0.5, 0.0), m_max), min(max((q2 - s2) * 0.5, 0.0), m_max),
            min(max((q1 + s1) * 0.5, 0.0), m_max), min(max((q2 + s2) * 0.5, 0.0), m_max), lateral)


@njit(cache=True)
def _mix_batch(mp: ModelPack, ax_b: np.ndarray, ay_b: np.ndarray, az: np.ndarray, tau: np.ndarray, m_max: float,
               m_floor: np.ndarray, free_yaw: np.ndarray, iterations: int) -> tuple[np.ndarray, np.ndarray]:
    m = np.empty((ax_b.size, 4))
    lateral = np.empty(ax_b.size)
    for i in range(ax_b.size):
        m[i, 0], m[i, 1], m[i, 2], m[i, 3], lateral[i] = mix1(
            mp, ax_b[i], ay_b[i], az[i], tau[i], m_max, m_floor[i], free_yaw[i], iterations)
    return m, lateral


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
    free = False if free_yaw is None else free_yaw
    args = np.broadcast_arrays(ax_b, ay_b, az, tau, m_floor, free)
    shape = args[0].shape
    # (copies: a broadcast view is not an array numba may be handed)
    ax, ay, a_z, t_z, floor = (np.array(x, dtype=float).ravel() for x in args[:5])
    m, lateral = _mix_batch(model.packed, ax, ay, a_z, t_z, m_max, floor, np.array(args[5], dtype=bool).ravel(),
                            iterations)
    return m.reshape(shape + (4,)), lateral.reshape(shape)


@njit(cache=True)
def recovery_motors1(failed: int) -> tuple[int, int, int]:
    """For a failed motor (0..3): its two neighbours A and C (opposite each other) and B, the
    motor opposite the failed one."""
    return (failed + 1) % 4, (failed + 2) % 4, (failed + 3) % 4


def recovery_motors(failed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`recovery_motors1` for an array of failed motors."""
    return (failed + 1) % 4, (failed + 2) % 4, (failed + 3) % 4


@njit(cache=True)
def mix_recovery1(mp: ModelPack, failed: int, fx: float, fy: float, tau: float, a_turn: float) -> Thrusts:
    """One vehicle's fault-tolerant allocation (see `mix_recovery`)."""
    ia, ib, ic = recovery_motors1(failed)
    fa = fx * MOTOR_DIRECTIONS[ia, 0] + fy * MOTOR_DIRECTIONS[ia, 1]
    fb = fx * MOTOR_DIRECTIONS[ib, 0] + fy * MOTOR_DIRECTIONS[ib, 1]
    t_max = mp.thrust_max_n
    delta = MOTOR_YAW_SIGN[ib] * tau / mp.cpsi
    b = fb if abs(fa) <= fb - delta else 0.5 * (abs(fa) + delta + fb)
    b = min(max(b, max(delta, 0.0)), t_max)
    shared = min(max(b - delta, 0.0), t_max)
    across = min(max(fa, -shared), shared)
    # A runs for the share (1 + across / shared) / 2 of the time, C for the rest, at `shared`.
    a_on = a_turn < 0.5 * (1.0 + across / max(shared, 1e-9))
    m = [0.0, 0.0, 0.0, 0.0]
    m[ib] = b
    m[ia if a_on else ic] = shared
    return m[0], m[1], m[2], m[3]


@njit(cache=True)
def _mix_recovery_batch(mp: ModelPack, failed: np.ndarray, f_body: np.ndarray, tau: np.ndarray,
                        a_turn: np.ndarray) -> np.ndarray:
    m = np.empty((failed.size, 4))
    for i in range(failed.size):
        m[i, 0], m[i, 1], m[i, 2], m[i, 3] = mix_recovery1(mp, failed[i], f_body[i, 0], f_body[i, 1], tau[i],
                                                           a_turn[i])
    return m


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
    return _mix_recovery_batch(model.packed, np.asarray(failed, dtype=np.int64), np.asarray(f_body, dtype=float),
                               np.asarray(tau, dtype=float), np.asarray(a_turn, dtype=float))


@njit(cache=True)
def mix_spin1(mp: ModelPack, failed: int, fx: float, fy: float, yaw_rate: float, window_rad: float, push_gain: float,
              spin_ref: float, spin_gain: float, spin_max: float) -> Thrusts:
    """One vehicle's spinning fault-tolerant allocation (see `mix_spin`)."""
    ia, ib, ic = recovery_motors1(failed)
    spin_rate = -MOTOR_YAW_SIGN[ib] * yaw_rate
    t_max = mp.thrust_max_n
    size = np.hypot(fx, fy)
    hx = fx / max(size, 1e-12)
    hy = fy / max(size, 1e-12)
    edge = np.cos(window_rad)
    align_a = hx * MOTOR_DIRECTIONS[ia, 0] + hy * MOTOR_DIRECTIONS[ia, 1]
    align_b = hx * MOTOR_DIRECTIONS[ib, 0] + hy * MOTOR_DIRECTIONS[ib, 1]
    m = [0.0, 0.0, 0.0, 0.0]
    for j, align in ((ia, align_a), (ib, align_b), (ic, -align_a)):
        m[j] = min(t_max, push_gain * size * min(max((align - edge) / (1.0 - edge), 0.0), 1.0))
    spinner = ia if align_a >= 0.0 else ic
    m[spinner] = min(t_max, m[spinner] + min(max(spin_gain * (spin_ref - spin_rate), 0.0), t_max))
    if spin_rate > spin_max:
        m[ia] *= 0.5
        m[ic] *= 0.5
    return m[0], m[1], m[2], m[3]


@njit(cache=True)
def _mix_spin_batch(mp: ModelPack, failed: np.ndarray, f_body: np.ndarray, yaw_rate: np.ndarray, window_rad: float,
                    push_gain: float, spin_ref: float, spin_gain: float, spin_max: float) -> np.ndarray:
    m = np.empty((failed.size, 4))
    for i in range(failed.size):
        m[i, 0], m[i, 1], m[i, 2], m[i, 3] = mix_spin1(mp, failed[i], f_body[i, 0], f_body[i, 1], yaw_rate[i],
                                                       window_rad, push_gain, spin_ref, spin_gain, spin_max)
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
    return _mix_spin_batch(model.packed, np.asarray(failed, dtype=np.int64), np.asarray(f_body, dtype=float),
                           np.asarray(yaw_rate, dtype=float), window_rad, push_gain, spin_ref, spin_gain, spin_max)
