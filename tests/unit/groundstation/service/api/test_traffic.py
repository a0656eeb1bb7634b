"""The fleet's traffic held in flight (groundstation/service/api/traffic.py), judged once at a
time: a mission heading for a vehicle waits for it, goes on once it has gone, and is still held
clear of one whose flight process does not answer (restarting), where it was last seen."""

from __future__ import annotations

import math
from pathlib import Path

from groundstation.core.config import ServeSettings, SessionConfig
from groundstation.core.mission.model import Mission
from groundstation.core.vehicles import vehicle_of
from groundstation.service.api.station import Fleet, Station
from groundstation.service.api.traffic import TrafficMonitor
from groundstation.service.session.boundary import FlightProcessError
from protocols.messages import Battery
from protocols.states import BatteryState, MissionState, SessionState
from protocols.status import Box, FlightSummary, LinkState, MissionProgress, VehicleSnapshot

ACROSS = Mission.model_validate({"geofence": {"min": [-3.0, -3.0, 0.0], "max": [3.0, 3.0, 2.0]},
                                 "recovery": [0.0, 0.0, 1.0],
                                 "waypoints": [{"x": 0.0, "y": 2.0, "z": 1.0, "hold_s": 0.0, "speed_mps": 0.5}]})


def _snapshot(state: SessionState, position: tuple[float, ...],
              mission_id: str | None = None) -> VehicleSnapshot:
    battery = Battery(t_ns=1, vbat_v=4.0, charge_pct=90.0, current_a=0.0, used_mAh=0.0, remaining_s=None,
                      state=BatteryState.OK)
    progress = None if mission_id is None else MissionProgress(mission_id, 0, 1, MissionState.FLYING, (), ())
    return VehicleSnapshot(state=state, link=LinkState(True, "udp://127.0.0.1:1"), emulated=True, position_m=position,
                           yaw_deg=0.0, separation_m=position[2], battery=battery, mission=progress, faults=(),
                           geofence=Box((-3.0, -3.0, 0.0), (3.0, 3.0, 2.0)), recovery=(0.0, 0.0, 1.0), calibrated=True,
                           flight=FlightSummary(None, 0.0, None, None))


class _Flight:
    """A flight process's answers as the monitor asks for them; `gone` answers nothing (restarting)."""

    def __init__(self, snapshot: VehicleSnapshot, mission_id: str | None = None) -> None:
        self.snapshot, self.mission_id, self.gone = snapshot, mission_id, False
        self.commands: list[tuple[str, str]] = []

    def status(self) -> VehicleSnapshot:
        if self.gone:
            raise FlightProcessError("the flight process is restarting")
        return self.snapshot

    def command(self, name: str, by: str) -> None:
        self.commands.append((name, by))
        state = SessionState.HOLDING if name == "pause" else SessionState.MISSION
        self.snapshot = _snapshot(state, self.snapshot.position_m, self.mission_id)


def _fleet(tmp_path: Path) -> tuple[TrafficMonitor, _Flight, _Flight]:
    settings = ServeSettings(session=SessionConfig(), data_dir=tmp_path)
    b1, b2 = Station(settings, vehicle_of(1)), Station(settings, vehicle_of(2))
    mission_id = b1.store.create(ACROSS)
    f1 = _Flight(_snapshot(SessionState.MISSION, (0.0, 0.0, 1.0), mission_id), mission_id)
    f2 = _Flight(_snapshot(SessionState.HOLDING, (0.0, 1.6, 1.0)))  # (in b1's way, 1.6 m off)
    b1.flight, b2.flight = f1, f2  # type: ignore[assignment]
    return TrafficMonitor(Fleet([b1, b2])), f1, f2  # (never started: judged here, one look at a time)


def test_a_mission_waits_for_a_vehicle_in_its_way_and_goes_on_once_it_has_gone(tmp_path: Path) -> None:
    monitor, f1, f2 = _fleet(tmp_path)
    monitor.judge()
    assert f1.commands == [("pause", "traffic")] and monitor.waiting == {"b1": "b2"}
    monitor.judge()
    assert len(f1.commands) == 1  # (still waiting: b2 is still there)
    f2.snapshot = _snapshot(SessionState.HOLDING, (2.5, 1.6, 1.0))
    monitor.judge()
    assert f1.commands[-1] == ("resume", "traffic") and monitor.waiting == {}


def test_a_vehicle_whose_flight_process_does_not_answer_is_kept_clear_of_where_it_was(tmp_path: Path) -> None:
    monitor, f1, f2 = _fleet(tmp_path)
    f1.snapshot = _snapshot(SessionState.MISSION, (0.0, -2.0, 1.0), f1.mission_id)
    monitor.judge()  # (b1 far off yet: nothing to wait for, and b2 seen where it holds)
    assert f1.commands == []
    f2.gone = True
    f1.snapshot = _snapshot(SessionState.MISSION, (0.0, 0.0, 1.0), f1.mission_id)
    monitor.judge()
    assert f1.commands == [("pause", "traffic")] and monitor.waiting == {"b1": "b2"}
    assert math.isclose(monitor._last["b2"].position_m[1], 1.6)
