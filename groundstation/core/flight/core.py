"""The flight core as one step: sensor sample in, motor PWM out (estimator -> fault monitor ->
controller), and the switch into fault-tolerant flight when a motor is isolated."""

from __future__ import annotations

import numpy as np

from groundstation.core.flight.controller import IDLE, RECOVER, Controller, ControllerConfig, Mode, Setpoints
from groundstation.core.flight.estimator import Estimator, EstimatorConfig, State
from groundstation.core.flight.fault_monitor import DETECTORS, FaultMonitor, FaultVerdict
from groundstation.core.flight.nominal import NominalModel
from protocols.telemetry import SensorSample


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
    ) -> None:
        """`shadows`: detectors that watch the same flight without acting on it (a live vehicle
        runs every detector, so the pilot sees each one's evidence; a campaign runs none)."""
        for name in (detector, *shadows):
            if name not in DETECTORS:
                raise ValueError(f"unknown detector {name!r}; choose one of {sorted(DETECTORS)}")
        self.n = n
        self.dt = dt
        self.model = model or NominalModel()
        self.estimator = Estimator(n, EstimatorConfig(dt=dt))
        self.controller = Controller(n, self.model, controller or ControllerConfig(dt=dt), seed=seed)
        self._detectors = (detector, *shadows)
        self.monitor: FaultMonitor
        self.shadows: list[FaultMonitor]
        self.reset_faults()
        self.setpoints = Setpoints(n)
        self.fault_tolerant = fault_tolerant
        self.thrust = np.zeros((n, 4))
        self.pwm = np.zeros((n, 4))
        self.state: State = self.estimator.s

    @property
    def faults(self) -> FaultVerdict:
        return self.monitor.status

    def reset_faults(self) -> None:
        """Forget the fault monitor's verdict and evidence (after the motor was checked on the ground)."""
        self.monitor, *self.shadows = (DETECTORS[name](self.n, self.model, dt=self.dt) for name in self._detectors)

    def restart(self, i: int) -> None:
        """Vehicle i starts its setpoint afresh from where it is, integrators cleared (after a float)."""
        self.controller.was_active[i] = False

    def step(self, sample: SensorSample) -> np.ndarray:
        """One 100 Hz tick for every vehicle; returns u16 PWM (N, 4) as floats."""
        sp = self.setpoints
        idle = sp.mode == IDLE
        s = self.estimator.update(sample, at_rest=idle & (sample.zrange_mm < 60))
        flying = self.controller.motors_on & (s.sep > 0.2)
        status = self.monitor.update(s, self.thrust, flying, float(sample.t_s[0]))
        for shadow in self.shadows:
            shadow.update(s, self.thrust, flying, float(sample.t_s[0]))
        failed = np.where(status.detected, status.motor, -1)
        if self.fault_tolerant:
            switch = status.detected & (sp.mode != RECOVER) & (sp.mode != IDLE)
            if switch.any():
                sp.mode[switch] = Mode.RECOVER
        self.thrust = self.controller.step(s, sp, failed, float(sample.t_s[0]))
        self.pwm = self.model.pwm_from_thrust(self.thrust)
        return self.pwm
