"""Rotor-fault monitors: which motor stopped (or lost half its thrust or more), when, how sure.

Two detectors behind one interface (`update(state, thrust_cmd, flying, t) -> FaultVerdict`):
- `PaperDetector`: the paper's Algorithm 1 as printed: yaw-rate and vertical-acceleration residuals
  against Eq. 1 above thresholds for a persistence time, the sign of the spin naming the pair and
  the sign of v_y the motor. Two printing slips are kept as they are (`|e_psi| > 0`, always true,
  and the `v_y != v_y_exp` float comparison); one is mended: the printed table puts M2 with M1
  under "omega_z < 0" although Eq. 1 pairs M1 with M3 (q1), so we keep the algorithm's stated logic
  (spin names the pair, v_y the motor) with Eq. 1's labels.
- `BeavisDetector`: residuals of the nominal model in yaw, body-lateral and vertical acceleration,
  compared with what each single-motor loss would cause under the motors' current commands (a
  generalised likelihood ratio with the loss fraction in [0.5, 1]), accumulated by CUSUM, with
  noise levels that follow the recent residuals so that gusts widen the tolerance. A gust pushes
  and turns the balloon, but it does not take away the lift (or the sink) that one motor gives.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from groundstation.core.flight.estimator import State
from groundstation.core.flight.nominal import MOTOR_DIRECTIONS, MOTOR_YAW_SIGN, SQRT2, NominalModel


@dataclass
class FaultVerdict:
    """Latched verdict per vehicle (the bus carries one vehicle's as protocols' FaultStatus)."""

    detected: np.ndarray  # bool
    motor: np.ndarray  # 0..3, -1 while nothing is detected
    t_detect: np.ndarray  # s, nan while nothing is detected
    confidence: np.ndarray  # 0..1

    @classmethod
    def clear(cls, n: int) -> FaultVerdict:
        return cls(np.zeros(n, bool), np.full(n, -1), np.full(n, np.nan), np.zeros(n))

    def latch(self, new: np.ndarray, motor: np.ndarray, t: float, confidence: np.ndarray) -> None:
        new = new & ~self.detected
        if new.any():
            self.detected |= new
            self.motor = np.where(new, motor, self.motor)
            self.t_detect = np.where(new, t, self.t_detect)
            self.confidence = np.where(new, confidence, self.confidence)


Statistic = tuple[str, np.ndarray, float]  # name (its unit named), value per vehicle, alarm threshold


class FaultMonitor(Protocol):
    name: str
    status: FaultVerdict

    def update(self, s: State, thrust_cmd: np.ndarray, flying: np.ndarray, t: float) -> FaultVerdict: ...

    def statistics(self) -> list[Statistic]:
        """What the detector compares with its thresholds, as of the last update (for a pilot to see)."""
        ...


def _max4(a: np.ndarray) -> np.ndarray:
    """The largest of the four rows of a (4, N) array, element by element (exact, and cheaper than
    a reduction)."""
    return np.maximum(np.maximum(a[0], a[1]), np.maximum(a[2], a[3]))


class _MotorLag:
    """The thrust the motors actually give, as the nominal first-order lag predicts it, motor-first
    (4, N)."""

    def __init__(self, n: int, model: NominalModel, dt: float) -> None:
        self.m = np.zeros((4, n))
        self.alpha = 1.0 - np.exp(-2.0 * dt / model.motor_tau_s)  # thrust ~ rpm^2 settles twice as fast

    def update(self, cmd: np.ndarray) -> np.ndarray:
        """Take the commands (N, 4); return the thrusts (4, N)."""
        self.m += (cmd.T - self.m) * self.alpha
        return self.m


@dataclass(frozen=True)
class PaperConfig:
    k_wz: float = 0.15  # rad/s, yaw-rate residual threshold K_omega_z
    k_az: float = 0.05  # m/s^2, vertical-acceleration residual threshold K_a_z
    persistence_s: float = 1.0  # the paper's 1-1.5 s, its lower end
    expect_tau_s: float = 2.0  # how fast the model's expectation is pulled back to the measurement
    az_filter_s: float = 0.3


class PaperDetector:
    """Algorithm 1 of the paper, with thresholds and persistence."""

    name = "paper"

    def __init__(
        self, n: int, model: NominalModel | None = None, cfg: PaperConfig | None = None, dt: float = 0.01
    ) -> None:
        self.model = model or NominalModel()
        self.cfg = cfg or PaperConfig()
        self.dt = dt
        self.status = FaultVerdict.clear(n)
        self.lag = _MotorLag(n, self.model, dt)
        self.wz_exp = np.zeros(n)
        self.vy_exp = np.zeros(n)
        self.az_f = np.zeros(n)
        self.az_exp_f = np.zeros(n)
        self.persist = np.zeros(n)
        self.e_wz = np.zeros(n)
        self.e_az = np.zeros(n)
        self.yaw_desired = np.zeros(n)  # only the printed, always-true |e_psi| > 0 test reads it

    def update(self, s: State, thrust_cmd: np.ndarray, flying: np.ndarray, t: float) -> FaultVerdict:
        mdl, cfg, dt = self.model, self.cfg, self.dt
        m = self.lag.update(thrust_cmd)
        _, ay_nom, az_exp, tau = mdl.forward_motors(*m)
        vy_b = -s.sin_yaw * s.vx + s.cos_yaw * s.vy
        pull = dt / cfg.expect_tau_s
        # Expected yaw rate and lateral velocity: Eq. 1 integrated, pulled slowly to the measurement.
        self.wz_exp += dt * (tau - mdl.yaw_drag_per_s * self.wz_exp) + pull * (s.wz - self.wz_exp)
        self.vy_exp += dt * (ay_nom - mdl.drag_per_s * self.vy_exp) + pull * (vy_b - self.vy_exp)
        a = dt / cfg.az_filter_s
        self.az_f += a * (s.az - self.az_f)
        self.az_exp_f += a * (az_exp - self.az_exp_f)

        e_psi = s.yaw - self.yaw_desired
        e_wz = self.e_wz = s.wz - self.wz_exp
        e_az = self.e_az = self.az_f - self.az_exp_f
        anomalous = flying & (np.abs(e_psi) > 0) & (np.abs(e_wz) > cfg.k_wz) & (np.abs(e_az) > cfg.k_az)
        self.persist = np.where(anomalous, self.persist + dt, 0.0)
        due = self.persist >= cfg.persistence_s
        moved = vy_b != self.vy_exp
        q1_pair = s.wz < 0
        motor = np.where(q1_pair, np.where(vy_b > 0, 0, 2), np.where(vy_b > 0, 3, 1))
        self.status.latch(due & moved, motor, t, np.ones_like(s.wz))
        return self.status

    def statistics(self) -> list[Statistic]:
        cfg = self.cfg
        return [("|e_wz| (rad/s)", np.abs(self.e_wz), cfg.k_wz), ("|e_az| (m/s2)", np.abs(self.e_az), cfg.k_az),
                ("both for (s)", self.persist, cfg.persistence_s)]


@dataclass(frozen=True)
class BeavisConfig:
    yaw_observer_gain: float = 0.1  # per step
    lateral_filter: float = 0.1  # per step, low-pass of the lateral residuals
    vertical_filter: float = 0.05
    baseline_tau_s: float = 3.0  # slow drift (trim, steady wind) the residuals are measured from
    noise_tau_s: float = 4.0  # memory of the adaptive noise level
    noise_floor: tuple[float, float, float, float] = (0.02, 0.03, 0.03, 0.03)  # rad/s^2, then m/s^2
    threshold: float = 60.0  # CUSUM alarm level: no alarm in 1000 gusty flights, see `campaign faults`
    evidence_scale: float = 0.05  # per-step weight of correlated (filtered) samples
    min_loss: float = 0.5
    freeze_ratio: float = 0.5


class BeavisDetector:
    """Model-residual CUSUM over the four single-motor-loss hypotheses.

    Its per-channel and per-motor arrays are kept channel- (motor-) first, (4, N): every operation
    then runs along the batch axis, several times faster than across rows of four."""

    name = "beavis"

    def __init__(
        self, n: int, model: NominalModel | None = None, cfg: BeavisConfig | None = None, dt: float = 0.01
    ) -> None:
        self.model = model or NominalModel()
        self.cfg = cfg or BeavisConfig()
        self.dt = dt
        self.status = FaultVerdict.clear(n)
        self.lag = _MotorLag(n, self.model, dt)
        self.w_hat = np.zeros(n)
        self.r = np.zeros((4, n))  # yaw, lateral x, lateral y, vertical residuals
        self.base = np.zeros((4, n))
        self.floor2 = (np.array(self.cfg.noise_floor) ** 2)[:, None]
        self.var = np.repeat(self.floor2, n, axis=1)
        self.cusum = np.zeros((4, n))  # per motor
        self.warm = np.zeros(n)
        k = self.model.k_lat * SQRT2
        # Residual each motor's whole thrust explains, per newton, (channel, motor): yaw, body ax, body ay.
        self.signature = np.stack(
            [self.model.cpsi * MOTOR_YAW_SIGN, k * MOTOR_DIRECTIONS[:, 0], k * MOTOR_DIRECTIONS[:, 1]]
        )[:, :, None]

    def update(self, s: State, thrust_cmd: np.ndarray, flying: np.ndarray, t: float) -> FaultVerdict:
        mdl, cfg, dt = self.model, self.cfg, self.dt
        m = self.lag.update(thrust_cmd)
        ax_nom, ay_nom, az_nom, tau = mdl.forward_motors(*m)
        c, sn = s.cos_yaw, s.sin_yaw
        vx_b = c * s.vx + sn * s.vy
        vy_b = -sn * s.vx + c * s.vy

        # Residual generators.
        pred = self.w_hat + dt * (tau - mdl.yaw_drag_per_s * self.w_hat)
        innov = s.wz - pred
        g = cfg.yaw_observer_gain
        self.w_hat = pred + g * innov
        r = self.r
        r[0] = innov * (g / dt)
        r[1] += cfg.lateral_filter * (s.ax_b - ax_nom + mdl.drag_per_s * vx_b - r[1])
        r[2] += cfg.lateral_filter * (s.ay_b - ay_nom + mdl.drag_per_s * vy_b - r[2])
        r[3] += cfg.vertical_filter * (s.az - az_nom - r[3])

        # Baselines and noise learn in flight, and stop once the evidence for a fault is half-way
        # to an alarm: a partial loss is slow to prove and must not be learnt as the new normal.
        learn = flying & (_max4(self.cusum) < cfg.freeze_ratio * cfg.threshold)
        dev = self.r - self.base
        self.base += (learn * (dt / cfg.baseline_tau_s)) * dev
        self.var += (learn * (dt / cfg.noise_tau_s)) * (dev * dev - self.var)
        var = np.maximum(self.var, self.floor2)
        self.warm = np.where(flying, self.warm + dt, 0.0)

        # GLR of each hypothesis "motor i lost a fraction f in [min_loss, 1] of its thrust":
        # h[c] (4 motors, n) is the normalised residual in channel c if motor i stopped.
        inv_sd = 1.0 / np.sqrt(var)
        rn = dev * inv_sd
        sig = self.signature
        h0 = m * (-sig[0] * inv_sd[0])
        h1 = m * (-sig[1] * inv_sd[1])
        h2 = m * (-sig[2] * inv_sd[2])
        h3 = self._vertical_loss(m, az_nom) * inv_sd[3]
        hh = h0 * h0 + h1 * h1 + h2 * h2 + h3 * h3
        rh = rn[0] * h0 + rn[1] * h1 + rn[2] * h2 + rn[3] * h3
        f = np.minimum(np.maximum(rh / np.maximum(hh, 1e-12), cfg.min_loss), 1.0)
        llr = f * rh - 0.5 * f * f * hh
        ok = flying & (self.warm > cfg.baseline_tau_s)
        self.cusum = np.where(ok, np.maximum(self.cusum + cfg.evidence_scale * llr, 0.0), 0.0)

        top = _max4(self.cusum)
        alarm = top > cfg.threshold
        if alarm.any():
            best = np.argmax(self.cusum, axis=0)
            conf = 1.0 / np.exp(np.minimum(self.cusum - top, 0.0)).sum(axis=0)
            self.status.latch(alarm, best, t, conf)
        return self.status

    def statistics(self) -> list[Statistic]:
        return [(f"CUSUM M{i + 1}", self.cusum[i], self.cfg.threshold) for i in range(4)]

    def _vertical_loss(self, mt: np.ndarray, az_nom: np.ndarray) -> np.ndarray:
        """Change of the nominal a_z if motor i stopped, for each i, from the thrusts motor-first:
        (4, n). With one motor stopped the four-motor lift term vanishes, leaving the other pair's
        opposite product and the adjacent term."""
        m1, m2, m3, m4 = mt
        c, cz = self.model.adjacent_sink_ratio, self.model.cz
        q1, q2 = m1 + m3, m2 + m4
        o13, o24 = 4.0 * m1 * m3, 4.0 * m2 * m4
        out = np.empty_like(mt)
        out[0] = -o24 - c * m3 * q2
        out[1] = -o13 - c * q1 * m4
        out[2] = -o24 - c * m1 * q2
        out[3] = -o13 - c * q1 * m2
        out *= cz
        out -= az_nom
        return out


DETECTORS = {"paper": PaperDetector, "beavis": BeavisDetector}
