"""The flight core as one step: sensor sample in, motor PWM out (estimator -> fault monitor ->
controller), and the switch into fault-tolerant flight when a motor is isolated."""

from __future__ import annotations

import numpy as np
from numba import njit

from groundstation.core.flight.controller import IDLE, RECOVER, Controller, ControllerConfig, Setpoints
from groundstation.core.flight.estimator import Estimator, EstimatorConfig, State
from groundstation.core.flight.fault_monitor import DETECTORS, BeavisDetector, FaultMonitor, FaultVerdict
from groundstation.core.flight.nominal import NominalModel, pwm_from_thrust1
from groundstation.core.flight.params import FlightParams
from protocols.telemetry import SensorSample

AT_REST_ZRANGE_MM = 60.0  # a disarmed vehicle this close to what is below sits on it
FLYING_SEP_M = 0.2  # the fault monitors judge a vehicle this far up with its motors on


@njit(cache=True)
def _at_rest(mode: np.ndarray, zrange_mm: np.ndarray, sep: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Disarmed and on what is below, by the ToF or, where one wild reading says otherwise, by the
    estimate (which takes no spike): a rest is not ended by a spike, whose mean of the biases
    would start again from one sample."""
    for i in range(mode.size):
        out[i] = mode[i] == IDLE and (zrange_mm[i] < AT_REST_ZRANGE_MM or sep[i] < AT_REST_ZRANGE_MM / 1000.0)
    return out


@njit(cache=True)
def _flying(motors_on: np.ndarray, sep: np.ndarray, out: np.ndarray) -> np.ndarray:
    for i in range(sep.size):
        out[i] = motors_on[i] and sep[i] > FLYING_SEP_M
    return out


@njit(cache=True)
def _isolate(fault_tolerant: bool, detected: np.ndarray, motor: np.ndarray, mode: np.ndarray,
             failed: np.ndarray) -> np.ndarray:
    """The isolated motor per vehicle (-1 none); a vehicle flying when its fault is found switches
    into fault-tolerant flight."""
    for i in range(mode.size):
        failed[i] = motor[i] if detected[i] else -1
        if fault_tolerant and detected[i] and mode[i] != RECOVER and mode[i] != IDLE:
            mode[i] = RECOVER
    return failed


@njit(cache=True)
def _pwm(thrust_max_n: float, thrust: np.ndarray) -> np.ndarray:
    pwm = np.empty_like(thrust)
    for i in range(thrust.shape[0]):
        for j in range(4):
            pwm[i, j] = pwm_from_thrust1(thrust_max_n, thrust[i, j])
    return pwm


class FlightCore:
    """Estimator, fault monitor and controller of N vehicles, stepped together at `dt`."""

    def __init__(
        self,
        n: int,
        *,
        detector: str = "beavis",
        model: NominalModel | None = None,
        controller: ControllerConfig | None = None,
        dt: float = 0.01,
        fault_tolerant: bool = True,
        seed: int = 0,
        shadows: tuple[str, ...] = (),
        params: FlightParams | None = None,
    ) -> None:
        """`shadows`: detectors that watch the same flight without acting on it (a live vehicle
        runs every detector, so the pilot sees each one's evidence; a campaign runs none).
        `params`: a tuned set (params.py) for our detector and the controller, else the defaults."""
        for name in (detector, *shadows):
            if name not in DETECTORS:
                raise ValueError(f"unknown detector {name!r}; choose one of {sorted(DETECTORS)}")
        self.n = n
        self.dt = dt
        self.model = model or NominalModel()
        self.estimator = Estimator(n, EstimatorConfig(dt=dt))
        self._beavis = params.fault_monitor if params is not None else None
        chosen = controller or (params.controller if params is not None else ControllerConfig())
        self.controller = Controller(n, self.model, chosen._replace(dt=dt), seed=seed)
        self._detectors = (detector, *shadows)
        self.monitor: FaultMonitor
        self.shadows: list[FaultMonitor]
        self.reset_faults()
        self.setpoints = Setpoints(n)
        self.fault_tolerant = fault_tolerant
        self.thrust = np.zeros((n, 4))
        self.pwm = np.zeros((n, 4))
        self._rest, self._flying, self._failed = np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, np.int64)
        self.state: State = self.estimator.s

    @property
    def faults(self) -> FaultVerdict:
        return self.monitor.status

    def start_at(self, i: int, x: float, y: float) -> None:
        """Vehicle i's estimate starts at (x, y) on the floor, where it was set down, with its
        setpoint there too (a Crazyflie's kalman.initialX/Y)."""
        self.estimator.s.x[i], self.estimator.s.y[i] = x, y
        self.setpoints.target[i, :2] = x, y

    def reset_faults(self) -> None:
        """Forget the fault monitor's verdict and evidence (after the motor was checked on the ground)."""
        self.monitor, *self.shadows = (
            BeavisDetector(self.n, self.model, self._beavis, dt=self.dt) if name == "beavis"
            else DETECTORS[name](self.n, self.model, dt=self.dt) for name in self._detectors)

    def restart(self, i: int) -> None:
        """Vehicle i starts its setpoint afresh from where it is, integrators cleared (after a float)."""
        self.controller.was_active[i] = False

    def step(self, sample: SensorSample) -> np.ndarray:
        """One 100 Hz tick for every vehicle; returns u16 PWM (N, 4) as floats."""
        sp, t = self.setpoints, float(sample.t_s[0])
        rest = _at_rest(sp.mode, np.asarray(sample.zrange_mm, float), self.state.sep, self._rest)
        s = self.estimator.update(sample, rest)
        flying = _flying(self.controller.motors_on, s.sep, self._flying)
        status = self.monitor.update(s, self.thrust, flying, t)
        for shadow in self.shadows:
            shadow.update(s, self.thrust, flying, t)
        failed = _isolate(self.fault_tolerant, status.detected, status.motor, sp.mode, self._failed)
        self.thrust = self.controller.step(s, sp, failed, t)
        self.pwm = _pwm(self.model.thrust_max_n, self.thrust)
        return self.pwm
