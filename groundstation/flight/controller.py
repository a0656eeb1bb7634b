"""The host flight controller: the paper's STEP 1 (altitude and yaw -> q1, q2 through F1^-1) and
STEP 2 (lateral, spread over the pairs), with stabilising (negative) feedback, anti-windup, a
duty-cycle cap, and the fault-tolerant blimp mode on two adjacent motors.

It sees the estimator's State and the fault monitor's verdict, never the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from groundstation.flight.allocation import MOTOR_YAW_SIGN_OF_LEFT, PAIR_PUSH_ANGLE, mix, mix_pair
from groundstation.flight.estimator import State
from groundstation.flight.nominal import NominalModel


class Mode(IntEnum):
    IDLE = 0  # motors off (disarmed, landed, or floating)
    HOLD = 1  # hold the target position and heading
    GOTO = 2  # fly to the target at the leg's speed limit, then hold it
    DESCEND = 3  # descend in place and stop the motors on touchdown
    RECOVER = 4  # fault-tolerant: two adjacent motors, steer to the recovery point, land


@dataclass(frozen=True)
class ControllerConfig:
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
    recover_speed: float = 0.4
    recover_sink_limit: float = 0.35  # m/s: ease the pair off when sinking faster
    recover_min_accel: float = 0.08  # m/s^2: a smaller want holds the heading instead of turning
    recover_near_m: float = 0.6  # within this of the point it turns only slowly ...
    recover_near_tau_max: float = 0.08  # rad/s^2: ... towards where the wind wants its push
    recover_near_min_accel: float = 0.15  # m/s^2: and only for a real push (a wind), not for noise
    recover_kp_yaw: float = 1.5  # one motor turns it and pushes it 45 deg off: turn slowly
    recover_kd_yaw: float = 2.5
    recover_tau_max: float = 0.3  # rad/s^2
    recover_brake_share: float = 0.8  # approach no faster than drag can stop it (x this margin)
    recover_speed_gain: float = 1.0  # 1/s
    disturbance_tau_s: float = 1.0
    recover_go_rad: float = 0.17  # aligned within 10 deg: push
    recover_turn_rad: float = 0.52  # off by more than 30 deg: stop pushing and turn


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


def wrap(a: np.ndarray) -> np.ndarray:
    """Angle to (-pi, pi]."""
    return np.remainder(a + np.pi, 2.0 * np.pi) - np.pi


class Controller:
    """Controller for N vehicles; `step` returns motor thrusts (N, 4) in newtons."""

    def __init__(self, n: int, model: NominalModel | None = None, cfg: ControllerConfig | None = None, seed: int = 0) -> None:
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
        self.recover_go = np.zeros(n, dtype=bool)
        self.recover_near = np.zeros(n, dtype=bool)
        self.descent_pair = np.ones(n)  # +1: descend on q1 (M1, M3), -1: on q2 (M2, M4)
        self.disturbance = np.zeros((n, 2))  # m/s^2, earth frame: the wind's push

    def step(self, s: State, sp: Setpoints, failed: np.ndarray, t: float) -> np.ndarray:
        """One control tick. `failed` is the isolated motor per vehicle (-1 none)."""
        cfg, mdl, dt = self.cfg, self.model, self.cfg.dt
        mode = sp.mode
        active = mode != Mode.IDLE
        height = np.where(sp.follow_terrain, s.sep, s.z)

        # A vehicle that just became active holds where it is and starts its integrators afresh.
        start = active & ~self.was_active
        if start.any():
            self.carrot[start, 0] = s.x[start]
            self.carrot[start, 1] = s.y[start]
            self.carrot[start, 2] = height[start]
            self.int_xy[start] = 0.0
        self.was_active = active

        # Carrot: the setpoint walks to the target at the speed limit; its motion is the velocity feed-forward.
        recover = mode == Mode.RECOVER
        goal = np.where(recover[:, None], sp.recovery, sp.target)
        descend = (mode == Mode.DESCEND) | recover
        delta = goal - self.carrot
        dist_xy = np.hypot(delta[:, 0], delta[:, 1])
        speed = np.minimum(np.where(recover, cfg.recover_speed, sp.speed), np.sqrt(2.0 * cfg.brake_accel * dist_xy))
        step_xy = np.minimum(1.0, speed * dt / np.maximum(dist_xy, 1e-9))
        vff = np.empty((self.n, 3))
        vff[:, 0] = delta[:, 0] * step_xy / dt
        vff[:, 1] = delta[:, 1] * step_xy / dt
        vz_lim = np.minimum(cfg.climb_speed_max, np.sqrt(2.0 * cfg.brake_accel * np.abs(delta[:, 2]))) * dt
        dz = np.where(descend, -cfg.descend_speed * dt, np.clip(delta[:, 2], -vz_lim, vz_lim))
        vff[:, 2] = dz / dt

        # Duty-cycle cap: the motors may run only in the first duty_cap share of each period. While
        # they rest the vehicle coasts and the setpoint waits, so the on-time does not have to catch up.
        on = active & (np.remainder(t + self.duty_phase, cfg.duty_period_s) < sp.duty_cap * cfg.duty_period_s)
        on &= ~((mode == Mode.DESCEND) & (s.sep < cfg.touchdown_sep_m))
        vff *= on[:, None]
        self.carrot += vff * dt
        self.carrot[:, 2] = np.where(descend, np.maximum(self.carrot[:, 2], -0.5), self.carrot[:, 2])

        # Disturbance observer: measured horizontal acceleration less what the last command and the
        # drag should have given (the wind's push), low-passed.
        bx, by, _, _ = mdl.forward(self.m)
        c, sn = s.cos_yaw, s.sin_yaw
        ex_acc = c * (s.ax_b - bx) - sn * (s.ay_b - by) + mdl.drag_per_s * s.vx
        ey_acc = sn * (s.ax_b - bx) + c * (s.ay_b - by) + mdl.drag_per_s * s.vy
        k = dt / cfg.disturbance_tau_s
        self.disturbance[:, 0] += k * (ex_acc - self.disturbance[:, 0])
        self.disturbance[:, 1] += k * (ey_acc - self.disturbance[:, 1])

        # Lateral PID (earth frame) with drag compensation, then into the body frame.
        ex = self.carrot[:, 0] - s.x
        ey = self.carrot[:, 1] - s.y
        ax = cfg.kp_xy * ex + cfg.kd_xy * (vff[:, 0] - s.vx) + cfg.ki_xy * self.int_xy[:, 0]
        ay = cfg.kp_xy * ey + cfg.kd_xy * (vff[:, 1] - s.vy) + cfg.ki_xy * self.int_xy[:, 1]
        norm = np.hypot(ax, ay)
        lim = np.minimum(1.0, cfg.lat_accel_max / np.maximum(norm, 1e-9))
        ax = ax * lim + mdl.drag_per_s * s.vx
        ay = ay * lim + mdl.drag_per_s * s.vy
        ax_b = c * ax + sn * ay
        ay_b = -sn * ax + c * ay

        # STEP 1: altitude and yaw -> (a_z, tau_z) -> (q1, q2).
        ez = self.carrot[:, 2] - height
        az = cfg.kp_z * ez + cfg.kd_z * (vff[:, 2] - s.vz) + self.int_z + mdl.drag_per_s * mdl.vertical_drag_ratio * s.vz
        yaw_err = wrap(sp.yaw - s.yaw)
        tau = cfg.kp_yaw * yaw_err - cfg.kd_yaw * s.wz + mdl.yaw_drag_per_s * s.wz
        # Free heading: no heading setpoint, only rate damping; the mixer lets each pair carry its own
        # lateral share, whose torque turns the body until it travels along a two-motor axis.
        tau = np.where(sp.heading_free, -cfg.kd_yaw_free * s.wz, tau)
        d = tau / mdl.cpsi
        # More descent than this yaw torque allows: trade heading. The opposite pair that runs is
        # the one whose torque the heading wants, kept until it clearly wants the other (switching
        # on every sign change would overlap the pairs, and four motors together lift).
        short = az < -mdl.cz * d * d
        if short.any():  # (in free heading the rate damping picks the pair)
            self.descent_pair = np.where(tau * self.descent_pair < -cfg.pair_switch_torque, -self.descent_pair, self.descent_pair)
            d = np.where(short, self.descent_pair * np.sqrt(np.maximum(-az, 0.0) / mdl.cz), d)
            tau = mdl.cpsi * d
        # STEP 2: lateral within the pairs; altitude and yaw keep priority.
        m_max = mdl.thrust_max_n
        free = sp.heading_free & ~short if short.any() else sp.heading_free
        m, self.lateral_scale = mix(mdl, ax_b, ay_b, az, tau, m_max, cfg.thrust_floor_n, free)

        if recover.any():
            m = np.where(recover[:, None], self._blimp(s, sp, failed), m)
            on &= ~(recover & (s.sep < cfg.touchdown_sep_m))

        # Anti-windup: integrate only while the motors run and the request fitted.
        run_z = on & ~recover & (np.abs(ez) < cfg.int_zone_m)
        self.int_z = np.where(run_z, np.minimum(np.maximum(self.int_z + cfg.ki_z * ez * dt, -cfg.z_int_max), cfg.z_int_max), self.int_z * active)
        run_xy = on & (self.lateral_scale >= 1.0)
        for i, e in enumerate((ex, ey)):
            grown = np.minimum(np.maximum(self.int_xy[:, i] + e * dt, -cfg.xy_int_max), cfg.xy_int_max)
            self.int_xy[:, i] = np.where(run_xy, grown, self.int_xy[:, i] * active)

        self.motors_on = on
        self.m = np.where(on[:, None], m, 0.0)
        return self.m

    def _blimp(self, s: State, sp: Setpoints, failed: np.ndarray) -> np.ndarray:
        """Fault-tolerant flight on the two adjacent motors left, like a blimp: it points the pair's
        push at where it wants to go (psi_d = atan2(a_y, a_x) less the pair's angle), pushes only to
        keep up with a speed that falls with distance, and lets drag brake it: braking with thrust
        would mean turning round, which on one pair also pushes it sideways."""
        cfg, mdl = self.cfg, self.model
        dxr, dyr = sp.recovery[:, 0] - s.x, sp.recovery[:, 1] - s.y
        dist = np.hypot(dxr, dyr)
        # Wanted velocity: towards the point, no faster than drag alone can stop it within the
        # distance left; wanted acceleration: what closes the velocity error.
        v_want = np.minimum(cfg.recover_speed, cfg.recover_brake_share * mdl.drag_per_s * dist) / np.maximum(dist, 1e-6)
        # The wind's push is measured (disturbance observer) and cancelled: a balloon sinking for
        # ten seconds in a breeze otherwise lands metres downwind.
        wax = cfg.recover_speed_gain * (v_want * dxr - s.vx) + mdl.drag_per_s * s.vx - self.disturbance[:, 0]
        way = cfg.recover_speed_gain * (v_want * dyr - s.vy) + mdl.drag_per_s * s.vy - self.disturbance[:, 1]
        want = np.hypot(wax, way)
        pair_angle = PAIR_PUSH_ANGLE[np.maximum(failed, 0)]
        # Near the point it turns only slowly (every turn pushes it sideways) and pushes with what
        # the pair's 90 deg cone offers meanwhile.
        self.recover_near = np.where(dist < cfg.recover_near_m, True, np.where(dist > 1.5 * cfg.recover_near_m, False, self.recover_near))
        rerr = wrap(np.arctan2(way, wax) - pair_angle - s.yaw)
        rerr = np.where(want < np.where(self.recover_near, cfg.recover_near_min_accel, cfg.recover_min_accel), 0.0, rerr)
        tau_max = np.where(self.recover_near, cfg.recover_near_tau_max, cfg.recover_tau_max)
        rtau = np.clip(cfg.recover_kp_yaw * rerr - cfg.recover_kd_yaw * s.wz, -tau_max, tau_max)
        # Far from it: on one pair the motor that pushes left yaws right, so turning while
        # pushing diverges; it turns (small differential) until aligned, then pushes along its axis.
        self.recover_go = np.where(np.abs(rerr) < cfg.recover_go_rad, True, np.where(np.abs(rerr) > cfg.recover_turn_rad, False, self.recover_go))
        axis = s.yaw + pair_angle
        axis_x, axis_y = np.cos(axis), np.sin(axis)
        along = np.maximum(wax * axis_x + way * axis_y, 0.0)
        across = -wax * axis_y + way * axis_x
        # In the cone the two motors (45 deg either side of the axis) take the projections of the
        # wanted force on their own directions; what lies outside the cone is not pushed.
        cone = np.minimum(np.abs(across), along)
        push = np.where(self.recover_near, along + cone, along) / mdl.k_lat
        push = np.where((~self.recover_go & ~self.recover_near) | (s.vz < -cfg.recover_sink_limit), 0.0, push)
        side = np.where(self.recover_near, np.sign(across) * cone / mdl.k_lat, 0.0)
        rtau = rtau + mdl.cpsi * side * MOTOR_YAW_SIGN_OF_LEFT[np.maximum(failed, 0)]  # M_left - M_right = side
        return mix_pair(mdl, np.maximum(failed, 0), push, rtau, mdl.thrust_max_n)

