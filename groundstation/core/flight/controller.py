"""The host flight controller: the paper's STEP 1 (altitude and yaw -> q1, q2 through F1^-1) and
STEP 2 (lateral, spread over the pairs), with stabilising (negative) feedback, anti-windup, a
duty-cycle cap, and fault-tolerant flight on the three motors left (spinning, or the paper's blimp).

It sees the estimator's State and the fault monitor's verdict, never the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from groundstation.core.flight.allocation import mix, mix_recovery, mix_spin, recovery_motors
from groundstation.core.flight.estimator import State
from groundstation.core.flight.nominal import MOTOR_DIRECTIONS, MOTOR_YAW_SIGN, SQRT2, NominalModel, wrap


class Mode(IntEnum):
    IDLE = 0  # motors off (disarmed, landed, or floating)
    HOLD = 1  # hold the target position and heading
    GOTO = 2  # fly to the target at the leg's speed limit, then hold it
    DESCEND = 3  # descend in place and stop the motors on touchdown
    RECOVER = 4  # fault-tolerant: the three motors left steer to the recovery point as it sinks, land


# Plain ints to compare the int8 mode array with: numpy converts an IntEnum member anew at every
# comparison, four times the cost of the comparison itself.
IDLE, DESCEND, RECOVER = int(Mode.IDLE), int(Mode.DESCEND), int(Mode.RECOVER)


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
        cfg = self.cfg
        mode = sp.mode
        active = mode != IDLE
        height = np.where(sp.follow_terrain, s.sep, s.z)

        # A vehicle that just became active holds where it is and starts its integrators afresh.
        start = active & ~self.was_active
        if start.any():
            self.carrot[start, 0] = s.x[start]
            self.carrot[start, 1] = s.y[start]
            self.carrot[start, 2] = height[start]
            self.int_xy[start] = 0.0
        self.was_active = active

        recover = mode == RECOVER
        vff, on = self._walk_carrot(s, sp, t, active, recover)
        self._observe_disturbance(s)
        ex, ey = self.carrot[:, 0] - s.x, self.carrot[:, 1] - s.y
        ax_b, ay_b = self._lateral(s, ex, ey, vff)
        ez = self.carrot[:, 2] - height
        m, self.lateral_scale = self._allocate(s, sp, ez, vff, ax_b, ay_b)
        if recover.any():
            m = np.where(recover[:, None], self._recover(s, sp, failed), m)
            on &= ~(recover & (s.sep < cfg.touchdown_sep_m))
        self._integrate(on, active, recover, ex, ey, ez)
        self.motors_on = on
        self.m = np.where(on[:, None], m, 0.0)
        return self.m

    def _walk_carrot(
        self, s: State, sp: Setpoints, t: float, active: np.ndarray, recover: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The carrot, the setpoint that walks to the target at the speed limit (its motion is the
        velocity feed-forward), gated by the duty-cycle cap; (feed-forward velocity, motors on)."""
        cfg, dt, mode = self.cfg, self.cfg.dt, sp.mode
        goal = np.where(recover[:, None], sp.recovery, sp.target)
        descend = (mode == DESCEND) | recover
        delta = goal - self.carrot
        dist_xy = np.hypot(delta[:, 0], delta[:, 1])
        speed = np.minimum(np.where(recover, cfg.recover_speed, sp.speed), np.sqrt(2.0 * cfg.brake_accel * dist_xy))
        step_xy = np.minimum(1.0, speed * dt / np.maximum(dist_xy, 1e-9))
        vff = np.empty((self.n, 3))
        vff[:, 0] = delta[:, 0] * step_xy / dt
        vff[:, 1] = delta[:, 1] * step_xy / dt
        vz_lim = np.minimum(cfg.climb_speed_max, np.sqrt(2.0 * cfg.brake_accel * np.abs(delta[:, 2]))) * dt
        dz = np.where(descend, -cfg.descend_speed * dt, np.minimum(np.maximum(delta[:, 2], -vz_lim), vz_lim))
        vff[:, 2] = dz / dt

        # Duty-cycle cap: the motors may run only in the first duty_cap share of each period. While
        # they rest the vehicle coasts and the setpoint waits, so the on-time does not have to catch up.
        on = active & (np.remainder(t + self.duty_phase, cfg.duty_period_s) < sp.duty_cap * cfg.duty_period_s)
        on &= ~((mode == DESCEND) & (s.sep < cfg.touchdown_sep_m))
        vff *= on[:, None]
        self.carrot += vff * dt
        self.carrot[:, 2] = np.where(descend, np.maximum(self.carrot[:, 2], -0.5), self.carrot[:, 2])
        return vff, on

    def _observe_disturbance(self, s: State) -> None:
        """The wind's push: measured horizontal acceleration less what the last command and the drag
        should have given, low-passed."""
        mdl = self.model
        bx, by = mdl.lateral(*self.m.T)
        c, sn = s.cos_yaw, s.sin_yaw
        ex_acc = c * (s.ax_b - bx) - sn * (s.ay_b - by) + mdl.drag_per_s * s.vx
        ey_acc = sn * (s.ax_b - bx) + c * (s.ay_b - by) + mdl.drag_per_s * s.vy
        k = self.cfg.dt / self.cfg.disturbance_tau_s
        self.disturbance[:, 0] += k * (ex_acc - self.disturbance[:, 0])
        self.disturbance[:, 1] += k * (ey_acc - self.disturbance[:, 1])

    def _lateral(self, s: State, ex: np.ndarray, ey: np.ndarray, vff: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lateral PID (earth frame) with drag compensation, into the body frame."""
        cfg, mdl = self.cfg, self.model
        ax = cfg.kp_xy * ex + cfg.kd_xy * (vff[:, 0] - s.vx) + cfg.ki_xy * self.int_xy[:, 0]
        ay = cfg.kp_xy * ey + cfg.kd_xy * (vff[:, 1] - s.vy) + cfg.ki_xy * self.int_xy[:, 1]
        norm = np.hypot(ax, ay)
        lim = np.minimum(1.0, cfg.lat_accel_max / np.maximum(norm, 1e-9))
        # Drag and the measured wind push are cancelled on top of the feedback.
        ax = ax * lim + mdl.drag_per_s * s.vx - cfg.wind_feedforward * self.disturbance[:, 0]
        ay = ay * lim + mdl.drag_per_s * s.vy - cfg.wind_feedforward * self.disturbance[:, 1]
        c, sn = s.cos_yaw, s.sin_yaw
        return c * ax + sn * ay, -sn * ax + c * ay

    def _allocate(
        self, s: State, sp: Setpoints, ez: np.ndarray, vff: np.ndarray, ax_b: np.ndarray, ay_b: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """STEP 1 (altitude and yaw -> (a_z, tau_z) -> (q1, q2)), then STEP 2 (lateral within the
        pairs, altitude and yaw keeping priority); (motor thrusts, lateral scale)."""
        cfg, mdl = self.cfg, self.model
        az = (
            cfg.kp_z * ez + cfg.kd_z * (vff[:, 2] - s.vz) + self.int_z + mdl.drag_per_s * mdl.vertical_drag_ratio * s.vz
        )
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
            self.descent_pair = np.where(
                tau * self.descent_pair < -cfg.pair_switch_torque, -self.descent_pair, self.descent_pair
            )
            d = np.where(short, self.descent_pair * np.sqrt(np.maximum(-az, 0.0) / mdl.cz), d)
            tau = mdl.cpsi * d
        free = sp.heading_free & ~short if short.any() else sp.heading_free
        return mix(mdl, ax_b, ay_b, az, tau, mdl.thrust_max_n, cfg.thrust_floor_n, free)

    def _integrate(
        self, on: np.ndarray, active: np.ndarray, recover: np.ndarray, ex: np.ndarray, ey: np.ndarray, ez: np.ndarray
    ) -> None:
        """Anti-windup: integrate only while the motors run and the request fitted."""
        cfg, dt = self.cfg, self.cfg.dt
        run_z = on & ~recover & (np.abs(ez) < cfg.int_zone_m)
        grown_z = np.minimum(np.maximum(self.int_z + cfg.ki_z * ez * dt, -cfg.z_int_max), cfg.z_int_max)
        self.int_z = np.where(run_z, grown_z, self.int_z * active)
        run_xy = on & (self.lateral_scale >= 1.0)
        for i, e in enumerate((ex, ey)):
            grown = np.minimum(np.maximum(self.int_xy[:, i] + e * dt, -cfg.xy_int_max), cfg.xy_int_max)
            self.int_xy[:, i] = np.where(run_xy, grown, self.int_xy[:, i] * active)

    def _recover(self, s: State, sp: Setpoints, failed: np.ndarray) -> np.ndarray:
        """Fault-tolerant flight on the three motors left: steer to the recovery point while the
        vehicle sinks (nothing left lifts it), spinning (`sp.recover_spin`) or as the paper's
        blimp with a heading (`_blimp`).

        The approach is drag-braked unless the descent leaves too little time; then it is fast
        enough to arrive as it touches down.
        """
        cfg, mdl = self.cfg, self.model
        f = np.maximum(failed, 0)
        dxr, dyr = sp.recovery[:, 0] - s.x, sp.recovery[:, 1] - s.y
        dist = np.hypot(dxr, dyr)
        ux, uy = dxr / np.maximum(dist, 1e-6), dyr / np.maximum(dist, 1e-6)  # towards the point
        t_left = np.maximum(s.sep, 0.0) / np.maximum(-s.vz, cfg.recover_sink_floor)
        speed = np.maximum(cfg.recover_speed_gain * dist, dist / np.maximum(t_left, cfg.recover_min_time_s))
        v_des = np.minimum(cfg.recover_speed, speed)
        vdx, vdy = v_des * ux, v_des * uy
        # The steady force for that velocity against the wind (disturbance observer) ...
        fx = mdl.drag_per_s * vdx - self.disturbance[:, 0]
        fy = mdl.drag_per_s * vdy - self.disturbance[:, 1]
        # ... plus velocity feedback: the push, in the body frame (newtons).
        wax = fx + cfg.recover_kv * (vdx - s.vx)
        way = fy + cfg.recover_kv * (vdy - s.vy)
        mass = 1.0 / (SQRT2 * mdl.k_lat)
        c, sn = s.cos_yaw, s.sin_yaw
        f_body = mass * np.stack([c * wax + sn * way, -sn * wax + c * way], 1)
        spin = sp.recover_spin
        m = np.zeros((self.n, 4))
        if spin.any():
            m = mix_spin(
                mdl,
                f,
                f_body,
                s.wz,
                window_rad=cfg.recover_window_rad,
                push_gain=cfg.recover_push_gain,
                spin_ref=cfg.recover_spin_rate,
                spin_gain=cfg.recover_spin_gain,
                spin_max=cfg.recover_spin_max,
            )
        if not spin.all():
            m = np.where(spin[:, None], m, self._blimp(s, f, f_body, (vdx, vdy), (fx, fy), (ux, uy)))
        return m

    def _blimp(
        self,
        s: State,
        f: np.ndarray,
        f_body: np.ndarray,
        v_des: tuple[np.ndarray, np.ndarray],
        force: tuple[np.ndarray, np.ndarray],
        towards: tuple[np.ndarray, np.ndarray],
    ) -> np.ndarray:
        """The paper's blimp (Sec. 5.3) on B with A or C beside it, the heading derived from the
        wanted acceleration (psi_d = atan2(a_y, a_x)), not held.

        The heading that matters is B's, the motor opposite the failed one: with A or C beside it,
        it pushes anywhere within 45 deg of B's direction without any torque, so the vehicle turns
        only when the steady force it needs (flying towards the point against the measured wind)
        leaves that cone. A turn the way B turns it costs a push along B, the other way is free,
        so a turn of more than `recover_long_turn_rad` the costly way goes round the free way.
        In calm air the closing-speed error also steers (drag alone brakes an overshoot too slowly).
        """
        cfg, mdl, dt = self.cfg, self.model, self.cfg.dt
        (vdx, vdy), (fx, fy), (ux, uy) = v_des, force, towards
        _, ib, _ = recovery_motors(f)
        ub = MOTOR_DIRECTIONS[ib]
        # The steady force, low-passed, sets the heading, so the vehicle's own push does not drag
        # the reference round; in calm air plus feedback on the speed of closing on the point (it
        # brakes an overshoot), fading out as the wind grows, whose gusts' push is in the wind term.
        calm = np.maximum(1.0 - np.hypot(self.disturbance[:, 0], self.disturbance[:, 1]) / cfg.recover_calm_accel, 0.0)
        closing = cfg.recover_ref_kv * calm * ((vdx - s.vx) * ux + (vdy - s.vy) * uy)
        self.recover_ref += (dt / cfg.recover_ref_tau_s) * (
            np.stack([fx + closing * ux, fy + closing * uy], 1) - self.recover_ref
        )
        ref_x, ref_y = self.recover_ref[:, 0], self.recover_ref[:, 1]
        herr = wrap(np.arctan2(ref_y, ref_x) - s.yaw - np.arctan2(ub[:, 1], ub[:, 0]))
        herr = np.where(np.hypot(ref_x, ref_y) < cfg.recover_min_accel, 0.0, herr)
        sb = MOTOR_YAW_SIGN[ib]
        herr = np.where(
            (np.sign(herr) == sb) & (np.abs(herr) > cfg.recover_long_turn_rad), herr - sb * 2.0 * np.pi, herr
        )
        herr = np.sign(herr) * np.maximum(np.abs(herr) - cfg.recover_cone_rad, 0.0)
        w_des = np.clip(cfg.recover_kp_yaw * herr, -cfg.recover_rate_max, cfg.recover_rate_max)
        tau = np.clip(
            cfg.recover_kd_yaw * (w_des - s.wz) + mdl.yaw_drag_per_s * s.wz, -cfg.recover_tau_max, cfg.recover_tau_max
        )
        f_body = np.where(
            (s.vz < -cfg.recover_sink_limit)[:, None], 0.0, f_body
        )  # sinking too fast: every push sinks it more
        self.recover_turn = np.remainder(self.recover_turn + dt / cfg.recover_share_period_s, 1.0)
        return mix_recovery(mdl, f, f_body, tau, self.recover_turn)
