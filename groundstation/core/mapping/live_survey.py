"""The live survey on the station: while a mission with a survey flies, its frames and poses from
the bus go to a `SurveyMapper` on a thread of its own (never in the 100 Hz loop's path, nor the
bus's), and the growing maps and the roofs found so far go back on the bus once a second
(`SurveyGrid`, `SurveyStatus`) for the browsers, the logs and Foxglove. What the mapper cannot do
(a frame it cannot read, a map it cannot make) stops this mission's map, is said on the bus (a
survey `SessionEvent` and the status's `error`), and leaves the thread for the next survey.

A fleet survey's map is one map of the whole polygon, built by one `LiveSurvey` over every
vehicle's bus (each frame placed from its own vehicle's poses) and published on the bus of every
vehicle flying a part, so each vehicle's log, report and page has the merged map (a fleet's
vehicle's own `LiveSurvey` is given no part to map: programs/apps/service.py). A part whose
vehicle is lost (its link gone) or leaves it (home, landing, stopped) before its end is said to be
left unflown (`SurveyStatus.unflown`): its strip is mapped as far as it was flown, and the page
outlines the rest; were the vehicle to come back to it, it would be flown on."""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable, Mapping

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
# A part's vehicle in one of these, its part not done, has left it: lost, gone home, landing or stopped.
LEFT = frozenset({SessionState.DISCONNECTED, SessionState.RETURNING, SessionState.LANDING, SessionState.LANDED,
                  SessionState.DISARMED, SessionState.EMERGENCY_STOPPED})
POSE_S = 0.1  # the poses the height map is given (10 Hz, as the campaign's)
DEPTH = 512


def _values(grid: np.ndarray, digits: int) -> tuple[float, ...]:
    return tuple(float(v) for v in np.round(grid, digits).ravel())


Message = FlightState | ThermalFrame | MissionStatus | SessionEvent


class LiveSurvey:
    def __init__(self, bus: Bus | Mapping[str, Bus], mission: Callable[[str], Mission | None]) -> None:
        """`bus`: the vehicle's, or a fleet's buses by vehicle id (their fleet surveys' merged maps);
        `mission(id)`: the mission stored under that id (None: none, or no longer)."""
        self.fleet = not isinstance(bus, Bus)
        self.buses: dict[str, Bus] = {"": bus} if isinstance(bus, Bus) else dict(bus)
        self._mission = mission
        self._queue: queue.Queue[tuple[str, Message] | None] = queue.Queue(maxsize=DEPTH * len(self.buses))
        self._range_m: dict[str, float] = {}
        self.dropped = 0
        self.mission_id: str | None = None
        self.mapper: SurveyMapper | None = None
        self._inside: np.ndarray | None = None
        self._published = 0.0
        self._last_state: dict[str, MissionState] = {}
        self._parts: dict[str, bool] = {}  # a fleet map's vehicles flying a part: done or not
        self._session: dict[str, SessionState] = {}  # each vehicle's session, as its events last said
        self._out: list[Bus] = []  # where the map goes: the vehicle's bus, or those of the fleet flying it
        self._listening: list[tuple[Bus, type, Callable[..., None]]] = []
        for source, b in self.buses.items():
            ranges = b.on(Telemetry, lambda t, source=source: self._range(source, t))  # type: ignore[misc]
            poses = b.on(FlightState, lambda m, source=source: self._offer(source, m),  # type: ignore[misc]
                         interval_s=POSE_S)
            frames = b.on(ThermalFrame, lambda m, source=source: self._offer(source, m))  # type: ignore[misc]
            missions = b.on(MissionStatus, lambda m, source=source: self._offer(source, m))  # type: ignore[misc]
            events = b.on(SessionEvent, lambda m, source=source: self._offer(source, m))  # type: ignore[misc]
            self._listening += [(b, Telemetry, ranges), (b, FlightState, poses), (b, ThermalFrame, frames),
                                (b, MissionStatus, missions), (b, SessionEvent, events)]
        self._thread = threading.Thread(target=self._run, name="survey-map", daemon=True)
        self._thread.start()

    def _range(self, source: str, t: Telemetry) -> None:
        self._range_m[source] = t.zrange_mm / 1000.0

    def _offer(self, source: str, msg: Message) -> None:
        try:
            self._queue.put_nowait((source, msg))
        except queue.Full:
            self.dropped += 1

    def close(self) -> None:
        for b, kind, cb in self._listening:
            b.off(kind, cb)
        self._queue.put(None)
        self._thread.join(timeout=5.0)

    def _run(self) -> None:
        while (item := self._queue.get()) is not None:
            source, msg = item
            try:
                self._take(source, msg)
            except Exception as exc:  # noqa: BLE001 - (any of the mapper's failures): said, and the thread goes on
                self._stopped(msg, exc)

    def _take(self, source: str, msg: Message) -> None:
        if isinstance(msg, MissionStatus):
            self._status(source, msg)
        elif isinstance(msg, SessionEvent):
            self._session[source] = msg.to_state
        elif self.mapper is None:
            return
        elif isinstance(msg, FlightState):
            self.mapper.pose(msg.t_ns, msg.x, msg.y, msg.z, msg.yaw, self._range_m.get(source, math.nan), source)
        else:
            celsius = np.asarray(msg.celsius, dtype=float).reshape(msg.height, msg.width)
            self.mapper.frame(msg.first_chunk_t_ns or msg.t_ns, celsius, source)
        if self.mapper is not None and time.monotonic() - self._published >= PUBLISH_S:
            self._published = time.monotonic()
            self.publish()

    def _stopped(self, msg: Message, exc: Exception) -> None:
        """This mission's map ends where it failed: the last maps stay shown, the reason beside them."""
        what = {MissionStatus: "starting the map", FlightState: "placing a pose"}.get(type(msg), "placing a frame")
        error = f"the survey map stopped {what}: {type(exc).__name__}: {exc}"
        mid = msg.mission_id if isinstance(msg, MissionStatus) else self.mission_id
        try:
            self.publish(error)  # (the last figures, with the reason)
        except Exception:  # noqa: BLE001 - (no map, or one past publishing): the reason alone
            for bus in self._out:
                bus.publish(SurveyStatus(t_ns=time.monotonic_ns(), mission_id=mid, frames=0, coverage_pct=0.0,
                                         surveyed_m2=0.0, roof_x_m=(), roof_y_m=(), roof_area_m2=(),
                                         roof_height_m=(), roof_mean_c=(), roof_max_c=(), roof_warm_share_pct=(),
                                         error=error))
        self.mission_id, self.mapper, self._inside = mid, None, None
        for bus in self._out:
            last = bus.latest(SessionEvent)
            state = last.to_state if last else SessionState.DISCONNECTED
            bus.publish(SessionEvent(t_ns=time.monotonic_ns(), from_state=state, to_state=state, reason=error,
                                     by="auto", kind=EventKind.SURVEY,
                                     severity=severity_of(EventKind.SURVEY, state, error)))

    def _status(self, source: str, m: MissionStatus) -> None:
        """A mission with a survey starting (another one, or this one again) starts a new map; one
        without leaves the last map shown. A fleet survey's map starts with its first part, and
        each part that starts puts its vehicle among those the map goes to."""
        started = m.state == MissionState.CLIMBING and self._last_state.get(source) != MissionState.CLIMBING
        self._last_state[source] = m.state
        if m.mission_id is None or m.state == MissionState.IDLE:
            return
        mapped = self._map_of(m.mission_id)
        if mapped is None:
            return
        map_id, mission = mapped
        again = started and not self.fleet  # (a vehicle's own survey flown again: a new map; a fleet's part: the same)
        if map_id == self.mission_id and not again:
            if self.buses[source] not in self._out:
                self._out.append(self.buses[source])
            self._parts[source] = self._parts.get(source, False) or m.state == MissionState.DONE
            return
        mapper = SurveyMapper.for_mission(mission)
        if mapper is None:
            return
        self.mission_id, self.mapper, self._out = map_id, mapper, [self.buses[source]]
        self._parts = {source: m.state == MissionState.DONE} if self.fleet else {}
        xs, ys = mapper.grid.centres()
        self._inside = np.zeros(mapper.grid.shape, bool)
        for s in mission.surveys:
            self._inside |= covers(s.polygon, xs, ys)

    def _map_of(self, mission_id: str) -> tuple[str, Mission] | None:
        """The map a mission's flight builds here (its id, the mission whose surveys it covers):
        a vehicle's own mission's, or for a fleet, the whole fleet survey a part belongs to."""
        mission = self._mission(mission_id)
        if mission is None:
            return None
        if not self.fleet:
            return mission_id, mission
        if mission.part_of is None:
            return None
        whole = self._mission(mission.part_of.mission_id)
        return None if whole is None else (mission.part_of.mission_id, whole)

    def unflown(self) -> tuple[str, ...]:
        """The vehicles that left their part of this fleet survey before its end."""
        return tuple(v for v, done in self._parts.items() if not done and self._session.get(v) in LEFT)

    def publish(self, error: str = "") -> None:
        """The maps and the roofs so far, on the bus (`error`: why they stop here)."""
        m, inside = self.mapper, self._inside
        assert m is not None and inside is not None
        t_ns, g = time.monotonic_ns(), m.grid
        temp = m.thermal.mean_c()
        heights = m.heights.filled(m.within_m)[0]
        grids = [SurveyGrid(t_ns=t_ns, mission_id=self.mission_id, layer=layer, x0=g.x0, y0=g.y0, cell_m=g.cell_m,
                            width=g.nx, height=g.ny, values=_values(values, digits))
                 for layer, values, digits in (("thermal", temp, 2), ("height", heights, 3))]
        roofs = m.roofs().roofs
        nan = math.nan
        status = SurveyStatus(
            t_ns=t_ns, mission_id=self.mission_id, frames=m.frames_placed,
            coverage_pct=round(100.0 * float((np.isfinite(temp) & inside).sum() / max(inside.sum(), 1)), 1),
            surveyed_m2=round(float(inside.sum() * g.cell_area_m2), 2),
            roof_x_m=tuple(r.x_m for r in roofs), roof_y_m=tuple(r.y_m for r in roofs),
            roof_area_m2=tuple(r.area_m2 for r in roofs), roof_height_m=tuple(r.height_m for r in roofs),
            roof_mean_c=tuple(nan if r.mean_c is None else r.mean_c for r in roofs),
            roof_max_c=tuple(nan if r.max_c is None else r.max_c for r in roofs),
            roof_warm_share_pct=tuple(r.warm_share_pct for r in roofs), error=error, unflown=self.unflown())
        for bus in self._out:
            for grid in grids:
                bus.publish(grid)
            bus.publish(status)
