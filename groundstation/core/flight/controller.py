"""The host flight controller: the paper's STEP 1 (altitude and yaw -> q1, q2 through F1^-1) and
STEP 2 (lateral, spread over the pairs), with stabilising (negative) feedback, anti-windup, a
duty-cycle cap, and fault-tolerant flight on the three motors left (spinning, or the paper's blimp).

It sees the estimator's State and the fault monitor's verdict, never the simulator. Its step is
one compiled loop over the vehicles (`_step`): each vehicle's arithmetic in registers, the same at
N = 1 for the live station as at N = 1000 for a campaign, and no vehicle's branch taken for another.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit

from groundstation.core.flight.allocation import mix1, mix_recovery1, mix_spin1, recovery_motors1
from groundstation.core.flight.estimator import State
from groundstation.core.flight.nominal import MOTOR_DIRECTIONS, MOTOR_YAW_SIGN, SQRT2, ModelPack, NominalModel, wrap1


class Mode(IntEnum):
    IDLE = 0  # motors off (disarmed, landed, or floating)
    HOLD = 1  # hold the target position and heading
    GOTO = 2  # fly to the target at the leg's speed limit, then hold it
    DESCEND = 3  # descend in place and stop the motors on touchdown
    RECOVER = 4  # fault-tolerant: the three motors left steer to the recovery point as it sinks, land


# Plain ints to compare the int8 mode array with: numpy converts an IntEnum member anew at every
# comparison, four times the cost of the comparison itself (and the compiled step takes no enum).
IDLE, DESCEND, RECOVER = int(Mode.IDLE), int(Mode.DESCEND), int(Mode.RECOVER)


class ControllerConfig(NamedTuple):
    """The controller's gains and limits (a NamedTuple: the compiled step reads it as it is)."""

    dt: float = 0.01
    kp_xy: float = 0.8
    kd_xy: float = 1.6
    ki_xy: float = 0.05
    kp_z: float = 4.0
    kd_z: float = 3.2
    ki_z: float = 1.2
    kp_yaw: float = 6.0
    kd_yaw: float = 4.0
    kd_yaw_free: float = 1.0  # free heading: rate damping only, light enough to let it weathervane
    lat_accel_max: float = 1.0  # m/s^2
    z_int_max: float = 0.6  # m/s^2 of trim the altitude integrator may learn
    xy_int_max: float = 1.0  # m s
    climb_speed_max: float = 0.6  # m/s, vertical carrot speed
    descend_speed: float = 0.3  # m/s in DESCEND
    touchdown_sep_m: float = 0.06
    thrust_floor_n: float = 0.008  # every running motor at least this (5%): keeps each one observable
    duty_period_s: float = 2.0  # motors may run for duty_cap x period in each period
    pair_switch_torque: float = 0.3  # rad/s^2 of opposing yaw request before a descent swaps pairs
    brake_accel: float = 0.3  # m/s^2 the carrot plans to stop with (descent authority is small)
    int_zone_m: float = 0.25  # integrate altitude error only this close to the setpoint
    recover_speed: float = 0.6  # m/s towards the recovery point ...
    recover_speed_gain: float = 0.3  # 1/s: ... no faster than drag alone stops it in the distance left ...
    recover_sink_floor: float = 0.1  # m/s: ... unless the time left to touchdown at this sink is shorter
    recover_min_time_s: float = 1.0
    recover_kv: float = 0.6  # 1/s: velocity feedback on the push
    recover_sink_limit: float = 0.35  # m/s: stop pushing when sinking faster (a soft touchdown first)
    recover_min_accel: float = 0.08  # m/s^2: a smaller steady force holds the heading
    recover_ref_tau_s: float = 1.0  # low-pass of the steady force the heading follows
    recover_ref_kv: float = 0.6  # 1/s: velocity feedback in that force ...
    recover_calm_accel: float = 0.2  # m/s^2: ... fading out as the measured wind push grows to this
    recover_cone_rad: float = 0.35  # heading error left alone (the no-torque cone is 45 deg)
    recover_long_turn_rad: float = 1.75  # a costly turn longer than this goes round the free way
    recover_kp_yaw: float = 1.5  # 1/s: heading error -> yaw rate
    recover_rate_max: float = 1.0  # rad/s
    recover_kd_yaw: float = 2.5  # 1/s: yaw rate error -> yaw acceleration
    recover_tau_max: float = 0.6  # rad/s^2
    recover_share_period_s: float = 0.2  # A and C take turns beside B within this period
    recover_window_rad: float = float(np.radians(60.0))  # spinning: a motor fires this close to the push
    recover_push_gain: float = 2.5  # spinning: thrust per newton of push at the middle of a motor's window
    recover_spin_rate: float = 2.0  # rad/s: spinning slower than this, A or C adds thrust ...
    recover_spin_gain: float = 0.4  # N per rad/s: ... this much per rad/s short
    recover_spin_max: float = 3.0  # rad/s: spinning faster, A and C ease off
    disturbance_tau_s: float = 1.0
    wind_feedforward: float = 1.0  # share of the measured wind push the lateral loop cancels


class Setpoints:
    """What each of N vehicles is asked to do; the mission layer writes it, the controller reads it."""

    def __init__(self, n: int) -> None:
        self.mode = np.zeros(n, dtype=np.int8)
        self.target = np.zeros((n, 3))  # x, y and z (z is a separation when follow_terrain)
        self.yaw = np.zeros(n)  # rad
        self.heading_free = np.zeros(n, dtype=bool)
        self.follow_terrain = np.zeros(n, dtype=bool)
        self.speed = np.full(n, 0.5)  # m/s
        self.duty_cap = np.ones(n)  # 0..1
        self.recovery = np.zeros((n, 3))
        self.recover_spin = np.ones(n, dtype=bool)  # fault-tolerant flight spins (else the heading-held blimp)


@njit(cache=True)
def _blimp(cfg: ControllerConfig, mp: ModelPack, f: int, yaw: float, wz: float, vx: float, vy: float, vz: float,
           fbx: float, fby: float, vdx: float, vdy: float, fx: float, fy: float, ux: float, uy: float,
           wind_x: float, wind_y: float, ref_x: float, ref_y: float, turn: float) -> tuple[
        float, float, float, float, float, float, float]:
    """The paper's blimp (Sec. 5.3) on B with A or C beside it, the heading derived from the
    wanted acceleration (psi_d = atan2(a_y, a_x)), not held.

    The heading that matters is B's, the motor opposite the failed one: with A or C beside it,
    it pushes anywhere within 45 deg of B's direction without any torque, so the vehicle turns
    only when the steady force it needs (flying towards the point against the measured wind)
    leaves that cone. A turn the way B turns it costs a push along B, the other way is free,
    so a turn of more than `recover_long_turn_rad` the costly way goes round the free way.
    In calm air the closing-speed error also steers (drag alone brakes an overshoot too slowly).
    Returns the thrusts, the steady force's reference and whose turn it is beside B.
    """
    dt = cfg.dt
    _, ib, _ = recovery_motors1(f)
    # The steady force, low-passed, sets the heading, so the vehicle's own push does not drag
    # the reference round; in calm air plus feedback on the speed of closing on the point (it
    # brakes an overshoot), fading out as the wind grows, whose gusts' push is in the wind term.
    calm = max(1.0 - np.hypot(wind_x, wind_y) / cfg.recover_calm_accel, 0.0)
    closing = cfg.recover_ref_kv * calm * ((vdx - vx) * ux + (vdy - vy) * uy)
    k = dt / cfg.recover_ref_tau_s
    ref_x += k * (fx + closing * ux - ref_x)
    ref_y += k * (fy + closing * uy - ref_y)
    herr = wrap1(np.arctan2(ref_y, ref_x) - yaw - np.arctan2(MOTOR_DIRECTIONS[ib, 1], MOTOR_DIRECTIONS[ib, 0]))
    if np.hypot(ref_x, ref_y) < cfg.recover_min_accel:
        herr = 0.0
    sb = MOTOR_YAW_SIGN[ib]
    if np.sign(herr) == sb and abs(herr) > cfg.recover_long_turn_rad:
        herr = herr - sb * 2.0 * np.pi
    herr = np.sign(herr) * max(abs(herr) - cfg.recover_cone_rad, 0.0)
    w_des = min(max(cfg.recover_kp_yaw * herr, -cfg.recover_rate_max), cfg.recover_rate_max)
    tau = min(max(cfg.recover_kd_yaw * (w_des - wz) + mp.yaw_drag_per_s * wz, -cfg.recover_tau_max),
              cfg.recover_tau_max)
    if vz < -cfg.recover_sink_limit:  # sinking too fast: every push sinks it more
        fbx, fby = 0.0, 0.0
    turn = np.remainder(turn + dt / cfg.recover_share_period_s, 1.0)
    m1, m2, m3, m4 = mix_recovery1(mp, f, fbx, fby, tau, turn)
    return m1, m2, m3, m4, ref_x, ref_y, turn


@njit(cache=True)
def _recover(cfg: ControllerConfig, mp: ModelPack, failed: int, spin: bool, x: float, y: float, yaw: float,
             wz: float, vx: float, vy: float, vz: float, sep: float, c: float, sn: float, rx: float, ry: float,
             wind_x: float, wind_y: float, ref_x: float, ref_y: float, turn: float) -> tuple[
        float, float, float, float, float, float, float]:
    """Fault-tolerant flight on the three motors left: steer to the recovery point while the
    vehicle sinks (nothing left lifts it), spinning (`Setpoints.recover_spin`) or as the paper's
    blimp with a heading (`_blimp`).

    The approach is drag-braked unless the descent leaves too little time; then it is fast
    enough to arrive as it touches down. Returns the thrusts and the blimp's state (`_blimp`).
    """
    f = max(failed, 0)
    dxr, dyr = rx - x, ry - y
    dist = np.hypot(dxr, dyr)
    ux, uy = dxr / max(dist, 1e-6), dyr / max(dist, 1e-6)  # towards the point
    t_left = max(sep, 0.0) / max(-vz, cfg.recover_sink_floor)
    speed = max(cfg.recover_speed_gain * dist, dist / max(t_left, cfg.recover_min_time_s))
    v_des = min(cfg.recover_speed, speed)
    vdx, vdy = v_des * ux, v_des * uy
    # The steady force for that velocity against the wind (disturbance observer) ...
    fx = mp.drag_per_s * vdx - wind_x
    fy = mp.drag_per_s * vdy - wind_y
    # ... plus velocity feedback: the push, in the body frame (newtons).
    wax = fx + cfg.recover_kv * (vdx - vx)
    way = fy + cfg.recover_kv * (vdy - vy)
    mass = 1.0 / (SQRT2 * mp.k_lat)
    fbx, fby = mass * (c * wax + sn * way), mass * (-sn * wax + c * way)
    if spin:
        m1, m2, m3, m4 = mix_spin1(mp, f, fbx, fby, wz, cfg.recover_window_rad, cfg.recover_push_gain,
                                   cfg.recover_spin_rate, cfg.recover_spin_gain, cfg.recover_spin_max)
        return m1, m2, m3, m4, ref_x, ref_y, turn
    return _blimp(cfg, mp, f, yaw, wz, vx, vy, vz, fbx, fby, vdx, vdy, fx, fy, ux, uy, wind_x, wind_y, ref_x, ref_y,
                  turn)


@njit(cache=True)
def _walk_carrot(cfg: ControllerConfig, t: float, g0: float, g1: float, g2: float, c0: float, c1: float, c2: float,
                 speed_sp: float, duty_phase: float, duty_cap: float, active: bool, descend: bool, recover: bool,
                 touching: bool) -> tuple[float, float, float, bool, float, float, float]:
    """The carrot, the setpoint that walks to the goal at the speed limit (its motion is the
    velocity feed-forward), gated by the duty-cycle cap; (feed-forward velocity, motors on, the
    carrot)."""
    dt = cfg.dt
    d0, d1, d2 = g0 - c0, g1 - c1, g2 - c2
    dist_xy = np.hypot(d0, d1)
    speed = min(cfg.recover_speed if recover else speed_sp, np.sqrt(2.0 * cfg.brake_accel * dist_xy))
    step_xy = min(1.0, speed * dt / max(dist_xy, 1e-9))
    v0, v1 = d0 * step_xy / dt, d1 * step_xy / dt
    vz_lim = min(cfg.climb_speed_max, np.sqrt(2.0 * cfg.brake_accel * abs(d2))) * dt
    v2 = (-cfg.descend_speed * dt if descend else min(max(d2, -vz_lim), vz_lim)) / dt
    # Duty-cycle cap: the motors may run only in the first duty_cap share of each period. While
    # they rest the vehicle coasts and the setpoint waits, so the on-time does not have to catch up.
    on = active and np.remainder(t + duty_phase, cfg.duty_period_s) < duty_cap * cfg.duty_period_s
    on = on and not touching
    gate = 1.0 if on else 0.0
    v0, v1, v2 = v0 * gate, v1 * gate, v2 * gate
    c2 = c2 + v2 * dt
    return v0, v1, v2, on, c0 + v0 * dt, c1 + v1 * dt, max(c2, -0.5) if descend else c2


@njit(cache=True)
def _observe_disturbance(cfg: ControllerConfig, mp: ModelPack, ax_m: float, ay_m: float, vx: float, vy: float,
                         c: float, sn: float, m1: float, m2: float, m3: float, m4: float, wind_x: float,
                         wind_y: float) -> tuple[float, float]:
    """The wind's push: measured horizontal acceleration less what the last command (m1..m4) and
    the drag should have given, low-passed."""
    k = mp.k_lat
    rx, ry = ax_m - k * (m3 + m4 - m1 - m2), ay_m - k * (m3 + m2 - m1 - m4)
    ex_acc = c * rx - sn * ry + mp.drag_per_s * vx
    ey_acc = sn * rx + c * ry + mp.drag_per_s * vy
    kd = cfg.dt / cfg.disturbance_tau_s
    return wind_x + kd * (ex_acc - wind_x), wind_y + kd * (ey_acc - wind_y)


@njit(cache=True)
def _lateral(cfg: ControllerConfig, mp: ModelPack, ex: float, ey: float, v0: float, v1: float, vx: float, vy: float,
             c: float, sn: float, int_x: float, int_y: float, wind_x: float, wind_y: float) -> tuple[float, float]:
    """Lateral PID (earth frame) with drag compensation, into the body frame."""
    ax = cfg.kp_xy * ex + cfg.kd_xy * (v0 - vx) + cfg.ki_xy * int_x
    ay = cfg.kp_xy * ey + cfg.kd_xy * (v1 - vy) + cfg.ki_xy * int_y
    lim = min(1.0, cfg.lat_accel_max / max(np.hypot(ax, ay), 1e-9))
    # Drag and the measured wind push are cancelled on top of the feedback.
    ax = ax * lim + mp.drag_per_s * vx - cfg.wind_feedforward * wind_x
    ay = ay * lim + mp.drag_per_s * vy - cfg.wind_feedforward * wind_y
    return c * ax + sn * ay, -sn * ax + c * ay


@njit(cache=True)
def _allocate(cfg: ControllerConfig, mp: ModelPack, ez: float, v2: float, vz: float, int_z: float, yaw_err: float,
              wz: float, ax_b: float, ay_b: float, free: bool, pair: float) -> tuple[
        float, float, float, float, float, float]:
    """STEP 1 (altitude and yaw -> (a_z, tau_z) -> (q1, q2)), then STEP 2 (lateral within the
    pairs, altitude and yaw keeping priority); (motor thrusts, lateral scale, descent pair)."""
    az = cfg.kp_z * ez + cfg.kd_z * (v2 - vz) + int_z + mp.drag_per_s * mp.vertical_drag_ratio * vz
    tau = cfg.kp_yaw * yaw_err - cfg.kd_yaw * wz + mp.yaw_drag_per_s * wz
    # Free heading: no heading setpoint, only rate damping; the mixer lets each pair carry its own
    # lateral share, whose torque turns the body until it travels along a two-motor axis.
    if free:
        tau = -cfg.kd_yaw_free * wz
    d = tau / mp.cpsi
    # More descent than this yaw torque allows: trade heading. The opposite pair that runs is
    # the one whose torque the heading wants, kept until it clearly wants the other (switching
    # on every sign change would overlap the pairs, and four motors together lift).
    short = az < -mp.cz * d * d
    if short:  # (in free heading the rate damping picks the pair)
        if tau * pair < -cfg.pair_switch_torque:
            pair = -pair
        d = pair * np.sqrt(max(-az, 0.0) / mp.cz)
        tau = mp.cpsi * d
    m1, m2, m3, m4, lateral = mix1(mp, ax_b, ay_b, az, tau, mp.thrust_max_n, cfg.thrust_floor_n, free and not short, 6)
    return m1, m2, m3, m4, lateral, pair


@njit(cache=True)
def _integrate(cfg: ControllerConfig, on: bool, active: bool, recover: bool, fitted: bool, ex: float, ey: float,
               ez: float, int_x: float, int_y: float, int_z: float) -> tuple[float, float, float]:
    """Anti-windup: integrate only while the motors run and the request fitted; the integrators."""
    dt, still = cfg.dt, 1.0 if active else 0.0
    if on and not recover and abs(ez) < cfg.int_zone_m:
        int_z = min(max(int_z + cfg.ki_z * ez * dt, -cfg.z_int_max), cfg.z_int_max)
    else:
        int_z = int_z * still
    if on and fitted:
        lim = cfg.xy_int_max
        return min(max(int_x + ex * dt, -lim), lim), min(max(int_y + ey * dt, -lim), lim), int_z
    return int_x * still, int_y * still, int_z


@njit(cache=True)
def _step(cfg: ControllerConfig, mp: ModelPack, t: float, failed: np.ndarray,
          x: np.ndarray, y: np.ndarray, z: np.ndarray, vx: np.ndarray, vy: np.ndarray, vz: np.ndarray,
          yaw: np.ndarray, wz: np.ndarray, sep: np.ndarray, ax_m: np.ndarray, ay_m: np.ndarray,
          cos_yaw: np.ndarray, sin_yaw: np.ndarray,
          mode: np.ndarray, target: np.ndarray, yaw_sp: np.ndarray, heading_free: np.ndarray,
          follow_terrain: np.ndarray, speed_sp: np.ndarray, duty_cap: np.ndarray, recovery: np.ndarray,
          recover_spin: np.ndarray,
          carrot: np.ndarray, int_xy: np.ndarray, int_z: np.ndarray, was_active: np.ndarray,
          duty_phase: np.ndarray, motors_on: np.ndarray, lateral_scale: np.ndarray, m_last: np.ndarray,
          descent_pair: np.ndarray, disturbance: np.ndarray, recover_ref: np.ndarray, recover_turn: np.ndarray,
          m_out: np.ndarray) -> None:
    """One control tick of every vehicle, into `m_out` (N, 4) in newtons."""
    for i in range(x.size):
        active, recover = mode[i] != IDLE, mode[i] == RECOVER
        height = sep[i] if follow_terrain[i] else z[i]
        c, sn = cos_yaw[i], sin_yaw[i]
        # A vehicle that just became active holds where it is and starts its integrators afresh.
        if active and not was_active[i]:
            carrot[i, 0], carrot[i, 1], carrot[i, 2] = x[i], y[i], height
            int_xy[i, 0], int_xy[i, 1] = 0.0, 0.0
        was_active[i] = active
        g = recovery if recover else target
        v0, v1, v2, on, carrot[i, 0], carrot[i, 1], carrot[i, 2] = _walk_carrot(
            cfg, t, g[i, 0], g[i, 1], g[i, 2], carrot[i, 0], carrot[i, 1], carrot[i, 2], speed_sp[i], duty_phase[i],
            duty_cap[i], active, mode[i] == DESCEND or recover, recover,
            mode[i] == DESCEND and sep[i] < cfg.touchdown_sep_m)
        disturbance[i, 0], disturbance[i, 1] = _observe_disturbance(
            cfg, mp, ax_m[i], ay_m[i], vx[i], vy[i], c, sn, m_last[i, 0], m_last[i, 1], m_last[i, 2], m_last[i, 3],
            disturbance[i, 0], disturbance[i, 1])
        ex, ey, ez = carrot[i, 0] - x[i], carrot[i, 1] - y[i], carrot[i, 2] - height
        ax_b, ay_b = _lateral(cfg, mp, ex, ey, v0, v1, vx[i], vy[i], c, sn, int_xy[i, 0], int_xy[i, 1],
                              disturbance[i, 0], disturbance[i, 1])
        m1, m2, m3, m4, lateral_scale[i], descent_pair[i] = _allocate(
            cfg, mp, ez, v2, vz[i], int_z[i], wrap1(yaw_sp[i] - yaw[i]), wz[i], ax_b, ay_b, heading_free[i],
            descent_pair[i])
        if recover:
            m1, m2, m3, m4, recover_ref[i, 0], recover_ref[i, 1], recover_turn[i] = _recover(
                cfg, mp, failed[i], recover_spin[i], x[i], y[i], yaw[i], wz[i], vx[i], vy[i], vz[i], sep[i], c, sn,
                recovery[i, 0], recovery[i, 1], disturbance[i, 0], disturbance[i, 1], recover_ref[i, 0],
                recover_ref[i, 1], recover_turn[i])
            on = on and not sep[i] < cfg.touchdown_sep_m
        int_xy[i, 0], int_xy[i, 1], int_z[i] = _integrate(cfg, on, active, recover, lateral_scale[i] >= 1.0, ex, ey, ez,
                                                          int_xy[i, 0], int_xy[i, 1], int_z[i])
        motors_on[i] = on
        if not on:
            m1, m2, m3, m4 = 0.0, 0.0, 0.0, 0.0
        m_out[i, 0], m_out[i, 1], m_out[i, 2], m_out[i, 3] = m1, m2, m3, m4


class Controller:
    """Controller for N vehicles; `step` returns motor thrusts (N, 4) in newtons."""

    def __init__(
        self, n: int, model: NominalModel | None = None, cfg: ControllerConfig | None = None, seed: int = 0
    ) -> None:
        self.model = model or NominalModel()
        self.cfg = cfg or ControllerConfig()
        self.n = n
        self.carrot = np.zeros((n, 3))
        self.int_xy = np.zeros((n, 2))
        self.int_z = np.zeros(n)
        self.was_active = np.zeros(n, dtype=bool)
        self.duty_phase = np.random.default_rng(seed).uniform(0.0, self.cfg.duty_period_s, n)
        self.motors_on = np.zeros(n, dtype=bool)
        self.lateral_scale = np.ones(n)
        self.m = np.zeros((n, 4))
        self.descent_pair = np.ones(n)  # +1: descend on q1 (M1, M3), -1: on q2 (M2, M4)
        self.disturbance = np.zeros((n, 2))  # m/s^2, earth frame: the wind's push
        self.recover_ref = np.zeros((n, 2))  # m/s^2, earth frame: the steady force the heading follows
        self.recover_turn = np.zeros(n)  # 0..1: whose turn beside B, A's first

    def step(self, s: State, sp: Setpoints, failed: np.ndarray, t: float) -> np.ndarray:
        """One control tick. `failed` is the isolated motor per vehicle (-1 none)."""
        m = np.empty((self.n, 4))
        _step(self.cfg, self.model.packed, float(t), np.asarray(failed, dtype=np.int64),
              s.x, s.y, s.z, s.vx, s.vy, s.vz, s.yaw, s.wz, s.sep, s.ax_b, s.ay_b, s.cos_yaw, s.sin_yaw,
              sp.mode, sp.target, sp.yaw, sp.heading_free, sp.follow_terrain, sp.speed, sp.duty_cap, sp.recovery,
              sp.recover_spin, self.carrot, self.int_xy, self.int_z, self.was_active, self.duty_phase,
              self.motors_on, self.lateral_scale, self.m, self.descent_pair, self.disturbance, self.recover_ref,
              self.recover_turn, m)
        self.m = m
        return m
