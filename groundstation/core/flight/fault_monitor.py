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

Each detector's update is one compiled loop over the vehicles, its arrays updated in place.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np
from numba import njit

from groundstation.core.flight.estimator import State
from groundstation.core.flight.nominal import MOTOR_DIRECTIONS, MOTOR_YAW_SIGN, SQRT2, ModelPack, NominalModel, forward1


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



Statistic = tuple[str, np.ndarray, float]  # name (its unit named), value per vehicle, alarm threshold


class FaultMonitor(Protocol):
    name: str
    status: FaultVerdict

    def update(self, s: State, thrust_cmd: np.ndarray, flying: np.ndarray, t: float) -> FaultVerdict: ...

    def statistics(self) -> list[Statistic]:
        """What the detector compares with its thresholds, as of the last update (for a pilot to see)."""
        ...


# The per-vehicle parts take and give scalars, never arrays: an array handed to a compiled function
# costs two atomic reference-count operations, more than the part's arithmetic.
def _lag_alpha(model: NominalModel, dt: float) -> float:
    return float(1.0 - np.exp(-2.0 * dt / model.motor_tau_s))  # thrust ~ rpm^2 settles twice as fast


class PaperConfig(NamedTuple):
    """The paper's detector's thresholds (a NamedTuple: the compiled update reads it as it is)."""

    k_wz: float = 0.15  # rad/s, yaw-rate residual threshold K_omega_z
    k_az: float = 0.05  # m/s^2, vertical-acceleration residual threshold K_a_z
    persistence_s: float = 1.0  # the paper's 1-1.5 s, its lower end
    expect_tau_s: float = 2.0  # how fast the model's expectation is pulled back to the measurement
    az_filter_s: float = 0.3


@njit(cache=True)
def _paper_update(cfg: PaperConfig, mp: ModelPack, dt: float, alpha: float, t: float, cmd: np.ndarray,
                  flying: np.ndarray, yaw: np.ndarray, wz: np.ndarray, vx: np.ndarray, vy: np.ndarray,
                  az: np.ndarray, cos_yaw: np.ndarray, sin_yaw: np.ndarray, lag: np.ndarray, wz_exp: np.ndarray,
                  vy_exp: np.ndarray, az_f: np.ndarray, az_exp_f: np.ndarray, persist: np.ndarray, e_wz: np.ndarray,
                  e_az: np.ndarray, yaw_desired: np.ndarray, detected: np.ndarray, motors: np.ndarray,
                  t_detect: np.ndarray, confidence: np.ndarray) -> None:
    pull = dt / cfg.expect_tau_s
    a = dt / cfg.az_filter_s
    for i in range(wz.size):
        for j in range(4):  # the thrust the motors give, as the nominal first-order lag predicts it
            lag[j, i] += (cmd[i, j] - lag[j, i]) * alpha
        _, ay_nom, az_exp, tau = forward1(mp, lag[0, i], lag[1, i], lag[2, i], lag[3, i])
        vy_b = -sin_yaw[i] * vx[i] + cos_yaw[i] * vy[i]
        # Expected yaw rate and lateral velocity: Eq. 1 integrated, pulled slowly to the measurement.
        wz_exp[i] += dt * (tau - mp.yaw_drag_per_s * wz_exp[i]) + pull * (wz[i] - wz_exp[i])
        vy_exp[i] += dt * (ay_nom - mp.drag_per_s * vy_exp[i]) + pull * (vy_b - vy_exp[i])
        az_f[i] += a * (az[i] - az_f[i])
        az_exp_f[i] += a * (az_exp - az_exp_f[i])

        e_psi = yaw[i] - yaw_desired[i]
        e_wz[i] = wz[i] - wz_exp[i]
        e_az[i] = az_f[i] - az_exp_f[i]
        anomalous = flying[i] and abs(e_psi) > 0 and abs(e_wz[i]) > cfg.k_wz and abs(e_az[i]) > cfg.k_az
        persist[i] = persist[i] + dt if anomalous else 0.0
        moved = vy_b != vy_exp[i]
        if persist[i] >= cfg.persistence_s and moved and not detected[i]:
            if wz[i] < 0:  # the q1 pair
                motors[i] = 0 if vy_b > 0 else 2
            else:
                motors[i] = 3 if vy_b > 0 else 1
            detected[i], t_detect[i], confidence[i] = True, t, 1.0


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
        self.lag = np.zeros((4, n))
        self.alpha = _lag_alpha(self.model, dt)
        self.wz_exp = np.zeros(n)
        self.vy_exp = np.zeros(n)
        self.az_f = np.zeros(n)
        self.az_exp_f = np.zeros(n)
        self.persist = np.zeros(n)
        self.e_wz = np.zeros(n)
        self.e_az = np.zeros(n)
        self.yaw_desired = np.zeros(n)  # only the printed, always-true |e_psi| > 0 test reads it

    def update(self, s: State, thrust_cmd: np.ndarray, flying: np.ndarray, t: float) -> FaultVerdict:
        v = self.status
        _paper_update(self.cfg, self.model.packed, self.dt, self.alpha, float(t), thrust_cmd, np.asarray(flying, bool),
                      s.yaw, s.wz, s.vx, s.vy, s.az, s.cos_yaw, s.sin_yaw, self.lag, self.wz_exp, self.vy_exp,
                      self.az_f, self.az_exp_f, self.persist, self.e_wz, self.e_az, self.yaw_desired,
                      v.detected, v.motor, v.t_detect, v.confidence)
        return v

    def statistics(self) -> list[Statistic]:
        cfg = self.cfg
        return [("|e_wz| (rad/s)", np.abs(self.e_wz), cfg.k_wz), ("|e_az| (m/s2)", np.abs(self.e_az), cfg.k_az),
                ("both for (s)", self.persist, cfg.persistence_s)]


class BeavisConfig(NamedTuple):
    """Our detector's tuning (a NamedTuple: the compiled update reads it as it is)."""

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


@njit(cache=True)
def _vertical_loss(mp: ModelPack, m1: float, m2: float, m3: float, m4: float, az_nom: float) -> tuple[
        float, float, float, float]:
    """Change of the nominal a_z if motor i stopped, for each i. With one motor stopped the
    four-motor lift term vanishes, leaving the other pair's opposite product and the adjacent term."""
    c, cz = mp.adjacent_sink_ratio, mp.cz
    q1, q2 = m1 + m3, m2 + m4
    o13, o24 = 4.0 * m1 * m3, 4.0 * m2 * m4
    return ((-o24 - c * m3 * q2) * cz - az_nom, (-o13 - c * q1 * m4) * cz - az_nom,
            (-o24 - c * m1 * q2) * cz - az_nom, (-o13 - c * q1 * m2) * cz - az_nom)


@njit(cache=True)
def _evidence(cfg: BeavisConfig, ok: bool, m: float, sig_wz: float, sig_ax: float, sig_ay: float, drop: float,
              r0: float, r1: float, r2: float, r3: float, i0: float, i1: float, i2: float, i3: float,
              cusum: float) -> float:
    """One motor's CUSUM of the GLR of "it lost a fraction f in [min_loss, 1] of its thrust", from
    the residuals' deviations r and their inverse noise levels i (yaw, body ax, ay, vertical): h_c
    is the normalised residual in channel c if the motor (giving m, with signature sig and a_z
    change drop) stopped."""
    h0 = m * (-sig_wz * i0)
    h1 = m * (-sig_ax * i1)
    h2 = m * (-sig_ay * i2)
    h3 = drop * i3
    hh = h0 * h0 + h1 * h1 + h2 * h2 + h3 * h3
    rh = r0 * i0 * h0 + r1 * i1 * h1 + r2 * i2 * h2 + r3 * i3 * h3
    f = min(max(rh / max(hh, 1e-12), cfg.min_loss), 1.0)
    llr = f * rh - 0.5 * f * f * hh
    return max(cusum + cfg.evidence_scale * llr, 0.0) if ok else 0.0


@njit(cache=True)
def _beavis_update(cfg: BeavisConfig, mp: ModelPack, dt: float, alpha: float, t: float, sig: np.ndarray,
                   floor2: np.ndarray, cmd: np.ndarray, flying: np.ndarray, wz: np.ndarray, vx: np.ndarray,
                   vy: np.ndarray, ax_b: np.ndarray, ay_b: np.ndarray, az: np.ndarray, cos_yaw: np.ndarray,
                   sin_yaw: np.ndarray, lag: np.ndarray, w_hat: np.ndarray, r: np.ndarray, base: np.ndarray,
                   var: np.ndarray, cusum: np.ndarray, warm: np.ndarray, detected: np.ndarray, motors: np.ndarray,
                   t_detect: np.ndarray, confidence: np.ndarray) -> None:
    g = cfg.yaw_observer_gain
    dev = np.empty(4)
    inv_sd = np.empty(4)
    ms = np.empty(4)
    for i in range(wz.size):
        for j in range(4):  # the thrust the motors give, as the nominal first-order lag predicts it
            lag[j, i] += (cmd[i, j] - lag[j, i]) * alpha
            ms[j] = lag[j, i]
        ax_nom, ay_nom, az_nom, tau = forward1(mp, ms[0], ms[1], ms[2], ms[3])
        c, sn = cos_yaw[i], sin_yaw[i]
        vx_b = c * vx[i] + sn * vy[i]
        vy_b = -sn * vx[i] + c * vy[i]

        # Residual generators.
        pred = w_hat[i] + dt * (tau - mp.yaw_drag_per_s * w_hat[i])
        innov = wz[i] - pred
        w_hat[i] = pred + g * innov
        r[0, i] = innov * (g / dt)
        r[1, i] += cfg.lateral_filter * (ax_b[i] - ax_nom + mp.drag_per_s * vx_b - r[1, i])
        r[2, i] += cfg.lateral_filter * (ay_b[i] - ay_nom + mp.drag_per_s * vy_b - r[2, i])
        r[3, i] += cfg.vertical_filter * (az[i] - az_nom - r[3, i])

        # Baselines and noise learn in flight, and stop once the evidence for a fault is half-way
        # to an alarm: a partial loss is slow to prove and must not be learnt as the new normal.
        top = max(max(cusum[0, i], cusum[1, i]), max(cusum[2, i], cusum[3, i]))
        learn = 1.0 if flying[i] and top < cfg.freeze_ratio * cfg.threshold else 0.0
        for ch in range(4):
            dev[ch] = r[ch, i] - base[ch, i]
            base[ch, i] += (learn * (dt / cfg.baseline_tau_s)) * dev[ch]
            var[ch, i] += (learn * (dt / cfg.noise_tau_s)) * (dev[ch] * dev[ch] - var[ch, i])
            inv_sd[ch] = 1.0 / np.sqrt(max(var[ch, i], floor2[ch]))
        warm[i] = warm[i] + dt if flying[i] else 0.0

        ok = flying[i] and warm[i] > cfg.baseline_tau_s
        drop = _vertical_loss(mp, ms[0], ms[1], ms[2], ms[3], az_nom)
        for j in range(4):
            cusum[j, i] = _evidence(cfg, ok, ms[j], sig[0, j], sig[1, j], sig[2, j], drop[j], dev[0], dev[1], dev[2],
                                    dev[3], inv_sd[0], inv_sd[1], inv_sd[2], inv_sd[3], cusum[j, i])
        top = max(max(cusum[0, i], cusum[1, i]), max(cusum[2, i], cusum[3, i]))
        if top > cfg.threshold:
            best = 0
            for j in range(1, 4):
                if cusum[j, i] > cusum[best, i]:
                    best = j
            total = 0.0
            for j in range(4):
                total += np.exp(min(cusum[j, i] - top, 0.0))
            if not detected[i]:
                detected[i], motors[i], t_detect[i], confidence[i] = True, best, t, 1.0 / total


class BeavisDetector:
    """Model-residual CUSUM over the four single-motor-loss hypotheses.

    Its per-channel and per-motor arrays are kept channel- (motor-) first, (4, N), so that
    `statistics` hands out a row per motor."""

    name = "beavis"

    def __init__(
        self, n: int, model: NominalModel | None = None, cfg: BeavisConfig | None = None, dt: float = 0.01
    ) -> None:
        self.model = model or NominalModel()
        self.cfg = cfg or BeavisConfig()
        self.dt = dt
        self.status = FaultVerdict.clear(n)
        self.lag = np.zeros((4, n))
        self.alpha = _lag_alpha(self.model, dt)
        self.w_hat = np.zeros(n)
        self.r = np.zeros((4, n))  # yaw, lateral x, lateral y, vertical residuals
        self.base = np.zeros((4, n))
        self.floor2 = np.array(self.cfg.noise_floor) ** 2
        self.var = np.repeat(self.floor2[:, None], n, axis=1)
        self.cusum = np.zeros((4, n))  # per motor
        self.warm = np.zeros(n)
        k = self.model.k_lat * SQRT2
        # Residual each motor's whole thrust explains, per newton, (channel, motor): yaw, body ax, body ay.
        self.signature = np.stack(
            [self.model.cpsi * MOTOR_YAW_SIGN, k * MOTOR_DIRECTIONS[:, 0], k * MOTOR_DIRECTIONS[:, 1]]
        )

    def update(self, s: State, thrust_cmd: np.ndarray, flying: np.ndarray, t: float) -> FaultVerdict:
        v = self.status
        _beavis_update(self.cfg, self.model.packed, self.dt, self.alpha, float(t), self.signature, self.floor2,
                       thrust_cmd, np.asarray(flying, bool), s.wz, s.vx, s.vy, s.ax_b, s.ay_b, s.az, s.cos_yaw,
                       s.sin_yaw, self.lag, self.w_hat, self.r, self.base, self.var, self.cusum, self.warm,
                       v.detected, v.motor, v.t_detect, v.confidence)
        return v

    def statistics(self) -> list[Statistic]:
        return [(f"CUSUM M{i + 1}", self.cusum[i], self.cfg.threshold) for i in range(4)]


DETECTORS = {"paper": PaperDetector, "beavis": BeavisDetector}
