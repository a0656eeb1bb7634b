"""The REST and WebSocket API under /api/v1: vehicle state, link health, missions, commands,
params, fault injection (emulated vehicle only), logs, the pilot lease, and a topic stream.

The session itself runs in the flight process; this process serves HTTP, keeps the last value of
every topic for late joiners, and fans the bus out to WebSocket clients at the rate each asks for.
"""

from __future__ import annotations

import asyncio
import math
import re
import secrets
import sys
import threading
import time
from collections import deque
from contextlib import asynccontextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import Depends, FastAPI, Header, HTTPException, Query, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
from pydantic import BaseModel, ConfigDict, Field

from groundstation.bus import Bus
from groundstation.flight_process import FlightProcess, FlightProcessError
from groundstation.mission import Mission, MissionError, MissionStore, parse_mission
from groundstation.recorder import Recorder
from groundstation.session import CommandRefused, SessionConfig
from protocols.appchannel import VehicleStatus
from protocols.messages import TOPICS as BUS_TOPICS
from protocols.messages import SessionEvent, json_schema, to_jsonable

TOPICS: dict[str, type] = {**BUS_TOPICS, "/vehicle/status": VehicleStatus}

EVENT_TOPICS = {"/session/event", "/link/event"}  # delivered whole, never decimated
_LOG_NAME = re.compile(r"^[A-Za-z0-9._-]+\.mcap$")
WEB_DIR = Path(__file__).resolve().parent.parent / "web"


# --- models ------------------------------------------------------------------------------------
class _Out(BaseModel):
    model_config = ConfigDict(extra="allow")


class BatteryOut(_Out):
    vbat_v: float
    charge_pct: float
    current_a: float
    used_mAh: float
    remaining_s: float | None
    state: Literal["ok", "low", "critical"]


class LinkOut(_Out):
    connected: bool
    uri: str


class ReachedOut(BaseModel):
    waypoint: int
    error_m: float


class MissionProgressOut(_Out):
    mission_id: str | None
    leg: int
    of_legs: int
    phase: str
    reached: list[ReachedOut]
    skipped: list[int]


class FaultOut(_Out):
    motor: int
    t_s: float | None
    confidence: float
    detector: str
    cleared: bool = False


class FenceOut(BaseModel):
    min: list[float]
    max: list[float]


class VehicleOut(_Out):
    state: str
    link: LinkOut
    emulated: bool
    position_m: list[float]
    yaw_deg: float
    separation_m: float
    battery: BatteryOut
    mission: MissionProgressOut | None
    faults: list[FaultOut]
    geofence: FenceOut
    recovery: list[float]
    calibrated: bool
    flight: FlightOut
    pilot: str | None = None


class LinkHealthOut(_Out):
    connected: bool
    uri: str
    up_pps: float | None = None
    down_pps: float | None = None
    up_bps: float | None = None
    down_bps: float | None = None
    loss_pct: float | None = None
    rtt_ms: float | None = None
    radio_share: float | None = None


class SessionEventOut(BaseModel):
    t_ns: int
    from_state: str
    to_state: str
    reason: str
    by: str
    kind: str
    motor: int | None = None


class CommandOut(BaseModel):
    ok: bool
    state: str
    detail: str = ""


class Problem(BaseModel):
    detail: str


class TakeoffIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    height_m: float = Field(ge=0.1, le=4.0)


class StartIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    mission_id: str = Field(pattern=r"^[0-9a-f]{12}$")
    override_energy: bool = False


class EnergyOut(BaseModel):
    flight_time_s: float
    energy_mAh: float
    mean_duty_pct: float
    available_mAh: float
    battery_time_s: float
    feasible: bool
    message: str


class StartOut(CommandOut):
    energy: EnergyOut


class MissionRecord(BaseModel):
    id: str
    mission: Mission


class MissionListItem(BaseModel):
    id: str
    name: str
    waypoints: int
    valid: bool
    error: str = ""


class ParamOut(BaseModel):
    name: str
    value: float | None
    type: str
    writable: bool


class ParamIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    value: float


class MotorFaultIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    motor: int = Field(ge=1, le=4, description="1..4")
    health: float = Field(default=0.0, ge=0.0, le=1.0, description="share of its thrust the motor keeps (0 = stopped)")


class ClearFaultsIn(BaseModel):
    model_config = ConfigDict(extra="forbid")


class GustIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    vx_mps: float = Field(ge=-5.0, le=5.0)
    vy_mps: float = Field(ge=-5.0, le=5.0)
    duration_s: float = Field(default=3.0, ge=0.2, le=60.0)


class ObstacleIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    x_min: float = Field(ge=-50, le=50)
    x_max: float = Field(ge=-50, le=50)
    y_min: float = Field(ge=-50, le=50)
    y_max: float = Field(ge=-50, le=50)
    top_m: float = Field(ge=0.0, le=3.0)
    duration_s: float = Field(default=10.0, ge=0.1, le=3600.0)


class LinkCutIn(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    duration_s: float = Field(ge=0.05, le=10.0)


class TruthOut(BaseModel):
    position_m: list[float]
    pwm: list[int]
    armed: bool


class FlightOut(_Out):
    flight_time_s: float | None
    energy_mAh: float
    predicted_energy_mAh: float | None
    predicted_flight_time_s: float | None


class LogOut(BaseModel):
    name: str
    size_bytes: int
    modified_unix_s: float


class LeaseIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    pilot: str = Field(min_length=1, max_length=64, pattern=r"^[\w .@-]+$")
    takeover: bool = Field(default=False, description="take the lease from its current holder (they are told)")


class LeaseOut(BaseModel):
    held: bool
    pilot: str | None = None
    since_unix_s: float | None = None


class LeaseGrant(LeaseOut):
    lease_id: str


class TopicOut(BaseModel):
    topic: str
    schema_: dict = Field(alias="schema")


class LoopStatsOut(_Out):
    window_s: float = 0.0
    ticks: int = 0
    late_ticks: int = 0
    telemetry_gaps: int = 0
    send_errors: int = 0
    ticks_total: int = 0
    latency_ms: dict[str, float | None] = {}


# --- the hub: bus traffic from the flight process to the clients -------------------------------
@dataclass(eq=False)
class _Client:
    topics: set[str]
    latest: dict[str, Any] = field(default_factory=dict)
    events: deque = field(default_factory=lambda: deque(maxlen=1000))
    wake: asyncio.Event = field(default_factory=asyncio.Event)


class Hub:
    """Last value of every topic, the recent session events, and the WebSocket clients; the
    bridged traffic is also published on this process's bus (the recorder listens there)."""

    def __init__(self) -> None:
        self.bus = Bus()
        self.latest: dict[str, Any] = {}
        self.events: deque = deque(maxlen=500)
        self.clients: set[_Client] = set()
        self.loop: asyncio.AbstractEventLoop | None = None
        self._lock = threading.Lock()

    def from_thread(self, batch: list) -> None:
        with self._lock:
            for topic, msg in batch:
                self.latest[topic] = msg
                if topic == "/session/event":
                    self.events.append(msg)
        for topic, msg in batch:
            self.bus.publish(msg, topic)
        if self.loop is not None and self.clients:
            self.loop.call_soon_threadsafe(self._dispatch, batch)

    def _dispatch(self, batch: list) -> None:
        for c in list(self.clients):
            for topic, msg in batch:
                if topic in c.topics:
                    if topic in EVENT_TOPICS:
                        c.events.append((topic, msg))
                        c.wake.set()
                    else:
                        c.latest[topic] = msg

    def get(self, topic: str) -> Any:
        with self._lock:
            return self.latest.get(topic)


# --- the pilot lease ----------------------------------------------------------------------------
class Lease:
    """One pilot at a time; everyone else observes."""

    def __init__(self) -> None:
        self.lease_id: str | None = None
        self.pilot: str | None = None
        self.since: float | None = None
        self._lock = threading.Lock()

    def info(self) -> LeaseOut:
        return LeaseOut(held=self.lease_id is not None, pilot=self.pilot, since_unix_s=self.since)

    def acquire(self, pilot: str, takeover: bool) -> tuple[LeaseGrant, str | None]:
        with self._lock:
            previous = self.pilot
            if self.lease_id is not None and not takeover:
                raise HTTPException(409, f"the pilot lease is held by {self.pilot!r} since {time.ctime(self.since)}; "
                                         "ask them to release it, or acquire with takeover: true")
            self.lease_id, self.pilot, self.since = secrets.token_urlsafe(16), pilot, time.time()
            return LeaseGrant(held=True, pilot=pilot, since_unix_s=self.since, lease_id=self.lease_id), previous

    def release(self, lease_id: str | None) -> None:
        with self._lock:
            if self.lease_id is None or not lease_id or not secrets.compare_digest(lease_id, self.lease_id):
                raise HTTPException(403, "that is not the current pilot lease")
            self.lease_id = self.pilot = self.since = None

    def check(self, lease_id: str | None) -> str:
        with self._lock:
            if self.lease_id is None:
                raise HTTPException(403, "control needs the pilot lease: POST /api/v1/lease first")
            if not lease_id or not secrets.compare_digest(lease_id, self.lease_id):
                raise HTTPException(403, f"the pilot lease is held by {self.pilot!r}; you may observe, or take over "
                                         "with POST /api/v1/lease {\"takeover\": true}")
            return self.pilot


@dataclass
class ServeSettings:
    session: SessionConfig
    data_dir: Path
    token: str | None = None


def create_app(settings: ServeSettings) -> FastAPI:
    hub = Hub()
    lease = Lease()
    store = MissionStore(settings.data_dir / "missions")
    log_dir = Path(settings.session.log_dir) if settings.session.log_dir else None
    state: dict[str, FlightProcess] = {}

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        hub.loop = asyncio.get_running_loop()
        # The recorder runs here, on the bridged bus, not in the flight process: its encoding and
        # compression would otherwise compete with the 100 Hz loop for that process's GIL.
        recorder = Recorder(hub.bus, log_dir) if log_dir is not None else None
        flight_cfg = replace(settings.session, log_dir=None)
        try:
            fp = await asyncio.to_thread(FlightProcess, flight_cfg, hub.from_thread)
        except (CommandRefused, FlightProcessError) as exc:
            print(f"beavis-gs: the vehicle is not reachable: {getattr(exc, 'reason', exc)}", file=sys.stderr, flush=True)
            if recorder is not None:
                recorder.close()
            raise
        state["fp"] = fp
        app.state.vehicle_uri = fp.initial_status["link"]["uri"]
        app.state.vehicle_connected = fp.initial_status["link"]["connected"]
        try:
            yield
        finally:
            await asyncio.to_thread(fp.close)
            if recorder is not None:
                await asyncio.to_thread(recorder.close)

    app = FastAPI(title="beavis-gs", version="0.1.0", lifespan=lifespan, docs_url=None, redoc_url=None,
                  description="Ground station for BEAVIS. Control calls need the pilot lease (header X-Lease-Id); "
                              "with a token configured every call needs Authorization: Bearer <token>.")

    def authorized(authorization: str | None) -> bool:
        if settings.token is None:
            return True
        scheme, _, given = (authorization or "").partition(" ")
        return scheme.lower() == "bearer" and secrets.compare_digest(given.strip().encode(), settings.token.encode())

    def auth(authorization: Annotated[str | None, Header()] = None) -> None:
        if not authorized(authorization):
            raise HTTPException(401, "missing or wrong bearer token", headers={"WWW-Authenticate": "Bearer"})

    def pilot(x_lease_id: Annotated[str | None, Header(description="the lease_id from POST /api/v1/lease")] = None) -> str:
        return lease.check(x_lease_id)

    def call(method: str, timeout_s: float = 10.0, **kw: Any) -> Any:
        fp = state.get("fp")
        if fp is None:
            raise HTTPException(503, "the flight session is not running")
        try:
            return fp.call(method, timeout_s=timeout_s, **kw)
        except CommandRefused as exc:
            raise HTTPException(exc.status, exc.reason) from None
        except FlightProcessError as exc:
            raise HTTPException(503, str(exc)) from None

    def command(method: str, by: str, **kw: Any) -> CommandOut:
        call(method, by=by, **kw)
        return CommandOut(ok=True, state=call("status")["state"])

    errors = {401: {"model": Problem}, 403: {"model": Problem}, 409: {"model": Problem}, 503: {"model": Problem}}
    v1 = "/api/v1"
    common = {"dependencies": [Depends(auth)], "responses": errors}

    @app.get("/", include_in_schema=False)
    def index() -> HTMLResponse:
        page = WEB_DIR / "index.html"  # (a checkout or an editable install has it; a bare wheel may not)
        return HTMLResponse(page.read_text() if page.exists() else '<p>beavis-gs: see <a href="/openapi.json">/openapi.json</a></p>')

    # --- state ----------------------------------------------------------------------------------
    @app.get(f"{v1}/vehicle", response_model=VehicleOut, tags=["state"], **common)
    def vehicle() -> dict:
        out = call("status")
        out["pilot"] = lease.pilot
        return out

    @app.get(f"{v1}/link", response_model=LinkHealthOut, tags=["state"], **common)
    def link() -> dict:
        h = hub.get("/link/health")
        if h is None:
            st = call("status")
            return st["link"]
        return to_jsonable(h)

    @app.get(f"{v1}/events", response_model=list[SessionEventOut], tags=["state"], **common)
    def events(limit: Annotated[int, Query(ge=1, le=500)] = 100) -> list[dict]:
        """The most recent session events (transitions, faults, waypoints, battery, lease), oldest first."""
        return [to_jsonable(e) for e in list(hub.events)[-limit:]]

    @app.get(f"{v1}/topics", response_model=list[TopicOut], tags=["state"], **common)
    def topics() -> list[dict]:
        return [{"topic": t, "schema": json_schema(cls)} for t, cls in sorted(TOPICS.items())]

    @app.get(f"{v1}/loop", response_model=LoopStatsOut, tags=["state"], **common)
    def loop_stats(window_s: Annotated[float, Query(gt=0, le=600)] = 60.0) -> dict:
        """The 100 Hz loop's health: telemetry-to-command latency over the last window_s."""
        return call("loop_stats", window_s=window_s)

    # --- missions -------------------------------------------------------------------------------
    def _get_mission(mission_id: str) -> Mission:
        try:
            return store.get(mission_id)
        except KeyError:
            raise HTTPException(404, f"no mission {mission_id!r}") from None
        except MissionError as exc:
            raise HTTPException(409, f"stored mission {mission_id} no longer validates: {exc}") from None

    @app.get(f"{v1}/missions", response_model=list[MissionListItem], tags=["missions"], **common)
    def list_missions() -> list[MissionListItem]:
        return [MissionListItem(id=i, name=m.name if m else "", waypoints=len(m.waypoints) if m else 0, valid=m is not None, error=e)
                for i, m, e in store.list()]

    @app.post(f"{v1}/missions", response_model=MissionRecord, status_code=201, tags=["missions"], **common)
    def create_mission(mission: Mission) -> MissionRecord:
        return MissionRecord(id=store.create(mission), mission=mission)

    @app.post(f"{v1}/missions/import", response_model=MissionRecord, status_code=201, tags=["missions"],
              openapi_extra={"requestBody": {"required": True, "content": {"application/json": {"schema": Mission.model_json_schema()}}}},
              **common)
    async def import_mission(request: Request) -> MissionRecord:
        """A mission file as the request body, checked as strictly as any other; stored under a new id."""
        body = await request.body()
        try:
            mission = parse_mission(body)
        except MissionError as exc:
            raise HTTPException(422, str(exc)) from None
        return MissionRecord(id=store.create(mission), mission=mission)

    @app.get(f"{v1}/missions/{{mission_id}}", response_model=Mission, tags=["missions"], **common)
    def get_mission(mission_id: str) -> Mission:
        return _get_mission(mission_id)

    @app.get(f"{v1}/missions/{{mission_id}}/export", tags=["missions"], response_class=Response,
             responses={200: {"content": {"application/json": {}}, "description": "the mission file"}, **errors}, dependencies=[Depends(auth)])
    def export_mission(mission_id: str) -> Response:
        m = _get_mission(mission_id)
        return Response(m.model_dump_json(indent=2), media_type="application/json",
                        headers={"Content-Disposition": f'attachment; filename="mission-{mission_id}.json"'})

    @app.put(f"{v1}/missions/{{mission_id}}", response_model=MissionRecord, tags=["missions"], **common)
    def put_mission(mission_id: str, mission: Mission) -> MissionRecord:
        try:
            store.put(mission_id, mission)
        except KeyError:
            raise HTTPException(404, f"no mission {mission_id!r}") from None
        return MissionRecord(id=mission_id, mission=mission)

    @app.delete(f"{v1}/missions/{{mission_id}}", status_code=204, tags=["missions"], **common)
    def delete_mission(mission_id: str) -> Response:
        try:
            store.delete(mission_id)
        except KeyError:
            raise HTTPException(404, f"no mission {mission_id!r}") from None
        return Response(status_code=204)

    @app.get(f"{v1}/missions/{{mission_id}}/energy", response_model=EnergyOut, tags=["missions"], **common)
    def mission_energy(mission_id: str) -> dict:
        """The pre-flight energy check against the battery as it is now."""
        return call("check_mission", mission=_get_mission(mission_id))

    # --- commands (the pilot's) -----------------------------------------------------------------
    cmd = {"response_model": CommandOut, "tags": ["commands"], **common}

    @app.post(f"{v1}/commands/arm", **cmd)
    def arm(by: str = Depends(pilot)) -> CommandOut:
        return command("arm", by)

    @app.post(f"{v1}/commands/disarm", **cmd)
    def disarm(by: str = Depends(pilot)) -> CommandOut:
        return command("disarm", by)

    @app.post(f"{v1}/commands/takeoff", **cmd)
    def takeoff(body: TakeoffIn, by: str = Depends(pilot)) -> CommandOut:
        """Take off to height_m above the floor and hold there."""
        return command("takeoff", by, height_m=body.height_m)

    @app.post(f"{v1}/commands/start", response_model=StartOut, tags=["commands"], **common)
    def start(body: StartIn, by: str = Depends(pilot)) -> StartOut:
        """Start a stored mission (from the floor, armed, or from a hold); refused when the pre-flight
        energy check fails unless override_energy."""
        check = call("start_mission", mission=_get_mission(body.mission_id), mission_id=body.mission_id,
                     override_energy=body.override_energy, by=by)
        return StartOut(ok=True, state=call("status")["state"], detail=check["message"], energy=check)

    def plain(method: str, doc: str):
        """A command with no body (a closure, since a default argument would become a query parameter)."""

        def handler(by: str = Depends(pilot)) -> CommandOut:
            return command(method, by)

        handler.__doc__ = doc
        return handler

    for name, method, doc in (("pause", "pause", "Hold where it is; resume continues."), ("resume", "resume", "Continue a paused mission."),
                              ("skip", "skip", "On to the next waypoint."), ("return", "return_home", "Fly to the recovery point and land."),
                              ("land", "land", "Descend where it is and disarm on touchdown."),
                              ("emergency_stop", "emergency_stop", "Motors off and disarmed at once: BEAVIS floats."),
                              ("clear_faults", "clear_faults", "On the ground, after checking the failed motor: forget the fault.")):
        app.post(f"{v1}/commands/{name}", name=name, **cmd)(plain(method, doc))

    # --- params ---------------------------------------------------------------------------------
    @app.get(f"{v1}/params", response_model=list[ParamOut], tags=["params"], **common)
    def params() -> list[ParamOut]:
        return [ParamOut(name=k, **v) for k, v in call("params").items()]

    @app.get(f"{v1}/params/{{name}}", response_model=ParamOut, tags=["params"], **common)
    def get_param(name: str) -> ParamOut:
        all_params = call("params")
        if name not in all_params:
            raise HTTPException(404, f"the vehicle has no parameter {name!r}")
        return ParamOut(name=name, **all_params[name])

    @app.put(f"{v1}/params/{{name}}", response_model=ParamOut, tags=["params"], **common)
    def set_param(name: str, body: ParamIn, by: str = Depends(pilot)) -> ParamOut:
        call("set_param", name=name, value=body.value)
        return get_param(name)

    # --- the emulated world ---------------------------------------------------------------------
    inj = {"response_model": CommandOut, "tags": ["emulator"], **common}

    @app.post(f"{v1}/inject/motor", **inj)
    def inject_motor(body: MotorFaultIn, by: str = Depends(pilot)) -> CommandOut:
        """Emulated vehicle only: motor keeps `health` of its thrust (0 stops it), sent over the radio."""
        return _inject("motor", body)

    @app.post(f"{v1}/inject/clear", **inj)
    def inject_clear(by: str = Depends(pilot)) -> CommandOut:
        """Emulated vehicle only: every motor back to full health."""
        call("inject", kind="motor", motor=0, health=1.0)
        return CommandOut(ok=True, state=call("status")["state"])

    @app.post(f"{v1}/inject/gust", **inj)
    def inject_gust(body: GustIn, by: str = Depends(pilot)) -> CommandOut:
        return _inject("gust", body)

    @app.post(f"{v1}/inject/obstacle", **inj)
    def inject_obstacle(body: ObstacleIn, by: str = Depends(pilot)) -> CommandOut:
        """Emulated vehicle only: a box on the floor (a table, a roof) from now for duration_s."""
        if body.x_min >= body.x_max or body.y_min >= body.y_max:
            raise HTTPException(422, "obstacle x_min/y_min must be below x_max/y_max")
        return _inject("obstacle", body)

    @app.post(f"{v1}/inject/link_cut", **inj)
    def inject_link_cut(body: LinkCutIn, by: str = Depends(pilot)) -> CommandOut:
        """Emulated vehicle only: the radio goes silent both ways for duration_s."""
        return _inject("link_cut", body)

    def _inject(kind: str, body: BaseModel) -> CommandOut:
        call("inject", kind=kind, **body.model_dump())
        return CommandOut(ok=True, state=call("status")["state"], detail=f"injected {kind}")

    @app.get(f"{v1}/sim/truth", response_model=TruthOut, tags=["emulator"], **common)
    def sim_truth() -> TruthOut:
        """Emulated vehicle only: where the simulated vehicle really is (the station flies on its estimate)."""
        return TruthOut(**call("truth"))

    # --- logs -----------------------------------------------------------------------------------
    @app.get(f"{v1}/logs", response_model=list[LogOut], tags=["logs"], **common)
    def logs() -> list[LogOut]:
        if log_dir is None or not log_dir.exists():
            return []
        return [LogOut(name=p.name, size_bytes=p.stat().st_size, modified_unix_s=p.stat().st_mtime)
                for p in sorted(log_dir.glob("*.mcap"))]

    @app.get(f"{v1}/logs/{{name}}", tags=["logs"], response_class=FileResponse,
             responses={200: {"content": {"application/octet-stream": {}}, "description": "the MCAP file"}, 404: {"model": Problem}, **errors},
             dependencies=[Depends(auth)])
    def log_file(name: str) -> FileResponse:
        if log_dir is None or not _LOG_NAME.match(name) or not (log_dir / name).is_file():
            raise HTTPException(404, f"no log {name!r}")
        return FileResponse(log_dir / name, media_type="application/octet-stream", filename=name)

    # --- the lease ------------------------------------------------------------------------------
    @app.get(f"{v1}/lease", response_model=LeaseOut, tags=["lease"], **common)
    def get_lease() -> LeaseOut:
        return lease.info()

    @app.post(f"{v1}/lease", response_model=LeaseGrant, tags=["lease"], **common)
    def acquire_lease(body: LeaseIn) -> LeaseGrant:
        grant, previous = lease.acquire(body.pilot, body.takeover)
        if previous is not None:
            hub.from_thread([("/session/event", _lease_event(f"{body.pilot} took the pilot lease over from {previous}", body.pilot))])
        return grant

    @app.delete(f"{v1}/lease", status_code=204, tags=["lease"], **common)
    def release_lease(x_lease_id: Annotated[str | None, Header()] = None) -> Response:
        lease.release(x_lease_id)
        return Response(status_code=204)

    def _lease_event(reason: str, by: str) -> SessionEvent:
        last = hub.get("/session/event")
        st = last.to_state if last else "unknown"
        return SessionEvent(time.monotonic_ns(), st, st, reason, by, "lease")

    # --- the stream -----------------------------------------------------------------------------
    @app.websocket(f"{v1}/ws")
    async def stream(ws: WebSocket, topics: str = "", rate_hz: float = 10.0, token: str | None = None) -> None:
        """Messages {"topic", "data"} of the topics asked for (comma-separated; empty: all), each at
        most rate_hz (1..100); session and link events arrive whole and at once."""
        header = ws.headers.get("authorization") or (f"Bearer {token}" if token else None)
        if not authorized(header):
            await ws.close(code=4401, reason="missing or wrong bearer token")
            return
        wanted = {t for t in topics.split(",") if t} or set(TOPICS)
        unknown = wanted - set(TOPICS)
        if unknown or not (math.isfinite(rate_hz) and 1.0 <= rate_hz <= 100.0):
            await ws.close(code=4422, reason=f"unknown topics {sorted(unknown)}" if unknown else "rate_hz must be within 1..100")
            return
        await ws.accept()
        client = _Client(wanted)
        for t in wanted - EVENT_TOPICS:  # late joiners draw at once
            if (m := hub.get(t)) is not None:
                client.latest[t] = m
        hub.clients.add(client)
        period = 1.0 / rate_hz
        # Listen as well as talk: a client that leaves while nothing is due must still end this task.
        incoming = asyncio.ensure_future(ws.receive())
        try:
            while True:
                woken = asyncio.ensure_future(client.wake.wait())
                done, _ = await asyncio.wait({incoming, woken}, timeout=period, return_when=asyncio.FIRST_COMPLETED)
                woken.cancel()
                if incoming in done:
                    if incoming.result()["type"] == "websocket.disconnect":
                        return
                    incoming = asyncio.ensure_future(ws.receive())  # (client messages carry nothing yet)
                client.wake.clear()
                out = list(client.events)
                client.events.clear()
                latest, client.latest = client.latest, {}
                out += list(latest.items())
                for t, m in out:
                    await ws.send_json({"topic": t, "data": to_jsonable(m)})
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            incoming.cancel()
            hub.clients.discard(client)

    @app.exception_handler(FlightProcessError)
    async def _flight_gone(_request: Request, exc: FlightProcessError) -> JSONResponse:
        return JSONResponse({"detail": str(exc)}, status_code=503)

    return app
