"""The live survey on the station: while a mission with a survey flies, its frames and poses from
the bus go to a `SurveyMapper` on a thread of its own (never in the 100 Hz loop's path, nor the
bus's), and the growing maps and the roofs found so far go back on the bus once a second
(`SurveyGrid`, `SurveyStatus`) for the browsers, the logs and Foxglove. What the mapper cannot do
(a frame it cannot read, a map it cannot make) stops this mission's map, is said on the bus (a
survey `SessionEvent` and the status's `error`), and leaves the thread for the next survey."""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable

import numpy as np

from groundstation.core.bus import Bus
from groundstation.core.mapping.mapper import SurveyMapper
from groundstation.core.mission.model import Mission
from protocols.messages import (
    FlightState,
    MissionStatus,
    SessionEvent,
    SurveyGrid,
    SurveyStatus,
    Telemetry,
    ThermalFrame,
    severity_of,
)
from protocols.states import EventKind, MissionState, SessionState
from protocols.world import covers

PUBLISH_S = 1.0
POSE_S = 0.1  # the poses the height map is given (10 Hz, as the campaign's)
DEPTH = 512


def _values(grid: np.ndarray, digits: int) -> tuple[float, ...]:
    return tuple(float(v) for v in np.round(grid, digits).ravel())


class LiveSurvey:
    def __init__(self, bus: Bus, mission: Callable[[str], Mission | None]) -> None:
        """`mission(id)`: the mission stored under that id (None: none, or no longer)."""
        self.bus, self._mission = bus, mission
        self._queue: queue.Queue[FlightState | ThermalFrame | MissionStatus | None] = queue.Queue(maxsize=DEPTH)
        self._range_m = math.nan
        self.dropped = 0
        self.mission_id: str | None = None
        self.mapper: SurveyMapper | None = None
        self._inside: np.ndarray | None = None
        self._published = 0.0
        self._last_state: MissionState | None = None
        ranges = bus.on(Telemetry, self._range)  # (each its own line: mypy infers each kind alone)
        poses = bus.on(FlightState, self._offer, interval_s=POSE_S)
        frames, missions = bus.on(ThermalFrame, self._offer), bus.on(MissionStatus, self._offer)
        self._listening: list[tuple[type, Callable[..., None]]] = [
            (Telemetry, ranges), (FlightState, poses), (ThermalFrame, frames), (MissionStatus, missions)]
        self._thread = threading.Thread(target=self._run, name="survey-map", daemon=True)
        self._thread.start()

    def _range(self, t: Telemetry) -> None:
        self._range_m = t.zrange_mm / 1000.0

    def _offer(self, msg: FlightState | ThermalFrame | MissionStatus) -> None:
        try:
            self._queue.put_nowait(msg)
        except queue.Full:
            self.dropped += 1

    def close(self) -> None:
        for kind, cb in self._listening:
            self.bus.off(kind, cb)
        self._queue.put(None)
        self._thread.join(timeout=5.0)

    def _run(self) -> None:
        while (msg := self._queue.get()) is not None:
            try:
                self._take(msg)
            except Exception as exc:  # noqa: BLE001 - (any of the mapper's failures): said, and the thread goes on
                self._stopped(msg, exc)

    def _take(self, msg: FlightState | ThermalFrame | MissionStatus) -> None:
        if isinstance(msg, MissionStatus):
            self._status(msg)
        elif self.mapper is None:
            return
        elif isinstance(msg, FlightState):
            self.mapper.pose(msg.t_ns, msg.x, msg.y, msg.z, msg.yaw, self._range_m)
        else:
            celsius = np.asarray(msg.celsius, dtype=float).reshape(msg.height, msg.width)
            self.mapper.frame(msg.first_chunk_t_ns or msg.t_ns, celsius)
        if self.mapper is not None and time.monotonic() - self._published >= PUBLISH_S:
            self._published = time.monotonic()
            self.publish()

    def _stopped(self, msg: FlightState | ThermalFrame | MissionStatus, exc: Exception) -> None:
        """This mission's map ends where it failed: the last maps stay shown, the reason beside them."""
        what = {MissionStatus: "starting the map", FlightState: "placing a pose"}.get(type(msg), "placing a frame")
        error = f"the survey map stopped {what}: {type(exc).__name__}: {exc}"
        mid = msg.mission_id if isinstance(msg, MissionStatus) else self.mission_id
        try:
            self.publish(error)  # (the last figures, with the reason)
        except Exception:  # noqa: BLE001 - (no map, or one past publishing): the reason alone
            self.bus.publish(SurveyStatus(t_ns=time.monotonic_ns(), mission_id=mid, frames=0, coverage_pct=0.0,
                                          surveyed_m2=0.0, roof_x_m=(), roof_y_m=(), roof_area_m2=(),
                                          roof_height_m=(), roof_mean_c=(), roof_max_c=(), roof_warm_share_pct=(),
                                          error=error))
        self.mission_id, self.mapper, self._inside = mid, None, None
        last = self.bus.latest(SessionEvent)
        state = last.to_state if last else SessionState.DISCONNECTED
        self.bus.publish(SessionEvent(t_ns=time.monotonic_ns(), from_state=state, to_state=state, reason=error,
                                      by="auto", kind=EventKind.SURVEY,
                                      severity=severity_of(EventKind.SURVEY, state, error)))

    def _status(self, m: MissionStatus) -> None:
        """A mission with a survey starting (another one, or this one again) starts a new map; one
        without leaves the last map shown."""
        started = m.state == MissionState.CLIMBING and self._last_state != MissionState.CLIMBING
        self._last_state = m.state
        if m.mission_id is None or m.state == MissionState.IDLE or (m.mission_id == self.mission_id and not started):
            return
        mission = self._mission(m.mission_id)
        mapper = SurveyMapper.for_mission(mission) if mission is not None else None
        if mission is None or mapper is None:
            return
        self.mission_id, self.mapper = m.mission_id, mapper
        xs, ys = mapper.grid.centres()
        self._inside = np.zeros(mapper.grid.shape, bool)
        for s in mission.surveys:
            self._inside |= covers(s.polygon, xs, ys)

    def publish(self, error: str = "") -> None:
        """The maps and the roofs so far, on the bus (`error`: why they stop here)."""
        m, inside = self.mapper, self._inside
        assert m is not None and inside is not None
        t_ns, g = time.monotonic_ns(), m.grid
        temp = m.thermal.mean_c()
        heights = m.heights.filled(m.within_m)[0]
        for layer, values, digits in (("thermal", temp, 2), ("height", heights, 3)):
            self.bus.publish(SurveyGrid(t_ns=t_ns, mission_id=self.mission_id, layer=layer, x0=g.x0, y0=g.y0,
                                        cell_m=g.cell_m, width=g.nx, height=g.ny, values=_values(values, digits)))
        roofs = m.roofs().roofs
        nan = math.nan
        self.bus.publish(SurveyStatus(
            t_ns=t_ns, mission_id=self.mission_id, frames=m.frames_placed,
            coverage_pct=round(100.0 * float((np.isfinite(temp) & inside).sum() / max(inside.sum(), 1)), 1),
            surveyed_m2=round(float(inside.sum() * g.cell_area_m2), 2),
            roof_x_m=tuple(r.x_m for r in roofs), roof_y_m=tuple(r.y_m for r in roofs),
            roof_area_m2=tuple(r.area_m2 for r in roofs), roof_height_m=tuple(r.height_m for r in roofs),
            roof_mean_c=tuple(nan if r.mean_c is None else r.mean_c for r in roofs),
            roof_max_c=tuple(nan if r.max_c is None else r.max_c for r in roofs),
            roof_warm_share_pct=tuple(r.warm_share_pct for r in roofs), error=error))
