"""What a browser does, done as any API client does it: over the station's own REST API, with its
own pilot lease, so every command and edit meets the same validation and the same lease rules as
a script would. One method per operation, each returning the API's own model: the pydantic model
where the API declares one, else the station's type the API's model is generated from
(`api/models.py`), so a field the API gains is a field here. A refusal comes back as a `Refused`
naming the API's reason (shown to the user)."""

from __future__ import annotations

import itertools
import ssl
import time
from collections.abc import Callable, Hashable
from functools import cache
from pathlib import Path
from typing import Any, TypeVar, cast

import httpx
from pydantic import TypeAdapter

from groundstation.core.mission.energy import EnergyEstimate
from groundstation.core.mission.model import Mission
from groundstation.service.api.guard import UI_HEADER, UI_HEADER_VALUE
from groundstation.service.api.models import (
    CommandOut,
    GroupOut,
    JobOut,
    LeaseGrant,
    LogOut,
    MissionListItem,
    MissionRecord,
)
from protocols.commands import CommandSpec
from protocols.states import UNFINISHED_JOBS
from protocols.status import ParamInfo, Preflight, ReplayState, VehicleSnapshot

T = TypeVar("T")
_NAMES = itertools.count(1)
JOB_POLL_S = 0.5  # log work's progress, read this often while its answer is waited for


class Refused(Exception):
    """The API said no: `reason` is its `detail`, `status` its HTTP status."""

    def __init__(self, reason: str, status: int) -> None:
        super().__init__(reason)
        self.reason = reason
        self.status = status


@cache
def _adapter(tp: Any) -> TypeAdapter[Any]:
    """One adapter per type (building one is the slow part of pydantic's checking)."""
    return TypeAdapter(tp)


def _as(tp: type[T], data: object) -> T:
    """The API's JSON as `tp` (a pydantic model or one of the station's dataclasses), checked."""
    try:
        value: T = _adapter(cast(Hashable, tp)).validate_python(data)
    except ValueError as exc:
        raise Refused(f"the station's answer is not a {tp.__name__}: {exc}", 502) from None
    return value


class ApiClient:
    """One browser's way into the API: observing until it takes the lease."""

    def __init__(self, base_url: str, token: str | None, tls_cert: Path | None = None,
                 vehicles: tuple[str, ...] = ("",)) -> None:
        """`vehicles`: a fleet's ids, in order (("",): a single vehicle's routes); the client
        shows and commands the first until `show` chooses another."""
        headers = {UI_HEADER: UI_HEADER_VALUE, **({"Authorization": f"Bearer {token}"} if token else {})}
        self.http = httpx.Client(base_url=base_url + "/api/v1", headers=headers, timeout=15.0,
                                 verify=True if tls_cert is None else own_certificate(tls_cert))
        self.pilot = f"browser-{next(_NAMES)}"
        self.vehicles = vehicles
        self.shown = vehicles[0]  # the vehicle the calls below are about
        self.leases: dict[str, str] = {}  # the leases this client holds: vehicle id -> lease id

    def show(self, vehicle: str) -> None:
        """Every call from now on about `vehicle` (one of `vehicles`)."""
        if vehicle not in self.vehicles:
            raise Refused(f"no vehicle {vehicle!r}: the fleet is {', '.join(self.vehicles)}", 404)
        self.shown = vehicle

    @property
    def is_pilot(self) -> bool:
        return self.shown in self.leases

    @property
    def lease_id(self) -> str | None:
        return self.leases.get(self.shown)

    @staticmethod
    def _routes(vehicle: str) -> str:
        return f"/vehicles/{vehicle}" if vehicle else ""

    def link(self, path: str) -> str:
        """The page's own link to one of the shown vehicle's routes (a file the browser fetches)."""
        return "/api/v1" + self._routes(self.shown) + path

    def _call(self, method: str, path: str, scoped: bool = True, **kwargs: Any) -> Any:
        """The JSON answer, or Refused with the API's reason. `scoped`: a route of the vehicle
        shown, with its lease (else one of the station's: the fleet's, a replay's)."""
        if scoped:
            path = self._routes(self.shown) + path
            if self.lease_id is not None:
                kwargs["headers"] = {"X-Lease-Id": self.lease_id, **kwargs.get("headers", {})}
        try:
            r = self.http.request(method, path, **kwargs)
        except httpx.HTTPError as exc:
            raise Refused(f"the station did not answer: {exc}", 503) from None
        if r.status_code >= 400:
            raise Refused(_reason(r), r.status_code)
        return r.json() if r.content else None

    # --- the leases ------------------------------------------------------------------------
    def take_over(self) -> None:
        """The lease of every vehicle (a fleet's every one), taken over from whoever holds it."""
        for vehicle in self.vehicles:
            grant = _as(LeaseGrant, self._call("POST", self._routes(vehicle) + "/lease", scoped=False,
                                               json={"pilot": self.pilot, "takeover": True}))
            self.leases[vehicle] = grant.lease_id

    def release(self) -> None:
        for vehicle, lease_id in list(self.leases.items()):
            try:
                self._call("DELETE", self._routes(vehicle) + "/lease", scoped=False, headers={"X-Lease-Id": lease_id})
            except Refused:
                pass  # (someone took it over meanwhile)
            del self.leases[vehicle]

    def group(self, spec: CommandSpec, vehicles: tuple[str, ...]) -> GroupOut:
        """`spec` (land, return, emergency stop) for each of `vehicles`, by this client's leases of them."""
        return _as(GroupOut, self._call("POST", f"/fleet/commands/{spec.path}", scoped=False,
                                        json={"vehicles": list(vehicles)},
                                        headers={"X-Lease-Id": ",".join(self.leases.values())}))

    # --- the vehicle -----------------------------------------------------------------------
    def vehicle(self) -> VehicleSnapshot:
        return _as(VehicleSnapshot, self._call("GET", "/vehicle"))

    def preflight(self, mission_id: str | None = None) -> Preflight:
        params = {} if mission_id is None else {"mission_id": mission_id}
        return _as(Preflight, self._call("GET", "/preflight", params=params))

    def command(self, spec: CommandSpec, query: dict[str, str] | None = None, **args: object) -> CommandOut:
        """Command `spec` (a row of `protocols.commands`) with its body's fields, `query` its query
        parameters (arm's mission_id)."""
        if args and spec.body is None:
            raise TypeError(f"{spec.name} takes no arguments, got {sorted(args)}")
        body = args if spec.body is not None else None
        return _as(CommandOut, self._call("POST", f"/commands/{spec.path}", json=body, params=query))

    # --- missions --------------------------------------------------------------------------
    def missions(self) -> list[MissionListItem]:
        return _as(list[MissionListItem], self._call("GET", "/missions"))

    def mission(self, mission_id: str) -> Mission:
        return _as(Mission, self._call("GET", f"/missions/{mission_id}"))

    def create_mission(self, mission: Mission) -> MissionRecord:
        return _as(MissionRecord, self._call("POST", "/missions", json=mission.model_dump(mode="json")))

    def replace_mission(self, mission_id: str, mission: Mission) -> MissionRecord:
        return _as(MissionRecord, self._call("PUT", f"/missions/{mission_id}", json=mission.model_dump(mode="json")))

    def import_mission(self, content: bytes) -> MissionRecord:
        answer = self._call("POST", "/missions/import", content=content, headers={"Content-Type": "application/json"})
        return _as(MissionRecord, answer)

    def energy(self, mission_id: str) -> EnergyEstimate:
        return _as(EnergyEstimate, self._call("GET", f"/missions/{mission_id}/energy"))

    # --- parameters ------------------------------------------------------------------------
    def params(self) -> list[ParamInfo]:
        return _as(list[ParamInfo], self._call("GET", "/params"))

    def set_param(self, name: str, value: float) -> ParamInfo:
        return _as(ParamInfo, self._call("PUT", f"/params/{name}", json={"value": value}))

    # --- logs ------------------------------------------------------------------------------
    def logs(self) -> list[LogOut]:
        return _as(list[LogOut], self._call("GET", "/logs"))

    def recover_log(self, name: str, progress: Callable[[JobOut], None]) -> LogOut:
        """The recovered file; while the recovery runs as a job, `progress` is told how far it is."""
        answer = self._call("POST", f"/logs/{name}/recover")
        if "job_id" not in answer:
            return _as(LogOut, answer)
        job = _as(JobOut, answer)
        while job.state in UNFINISHED_JOBS:
            progress(job)
            time.sleep(JOB_POLL_S)
            job = _as(JobOut, self._call("GET", f"/jobs/{job.job_id}"))
        return _as(LogOut, self._call("GET", f"/jobs/{job.job_id}/result"))

    # --- a replay --------------------------------------------------------------------------
    def replay(self) -> ReplayState:
        return _as(ReplayState, self._call("GET", "/replay", scoped=False))

    def control_replay(self, playing: bool | None = None, position_s: float | None = None,
                       speed: float | None = None) -> ReplayState:
        change = {k: v for k, v in (("playing", playing), ("position_s", position_s), ("speed", speed))
                  if v is not None}
        return _as(ReplayState, self._call("POST", "/replay", scoped=False, json=change))

    # --- the emulated vehicle's world ------------------------------------------------------
    def _inject(self, what: str, **body: float | None) -> CommandOut:
        return _as(CommandOut, self._call("POST", f"/inject/{what}", json=body or None))

    def fail_motor(self, motor: int) -> CommandOut:
        return self._inject("motor", motor=motor)

    def motors_healthy(self) -> CommandOut:
        return self._inject("clear")

    def gust(self, vx_mps: float, vy_mps: float) -> CommandOut:
        return self._inject("gust", vx_mps=vx_mps, vy_mps=vy_mps)

    def obstacle(self, x_min: float, x_max: float, y_min: float, y_max: float, top_m: float, duration_s: float,
                 temp_c: float | None = None) -> CommandOut:
        return self._inject("obstacle", x_min=x_min, x_max=x_max, y_min=y_min, y_max=y_max, top_m=top_m,
                            duration_s=duration_s, temp_c=temp_c)

    def cut_link(self, duration_s: float) -> CommandOut:
        return self._inject("link_cut", duration_s=duration_s)

    def person(self, x: float, y: float, heading_deg: float, speed_mps: float, length_m: float) -> CommandOut:
        return self._inject("person", person_id=1, x=x, y=y, heading_deg=heading_deg, speed_mps=speed_mps,
                            length_m=length_m)

    def close(self) -> None:
        self.http.close()


def own_certificate(cert: Path) -> ssl.SSLContext:
    """Trust exactly the station's own certificate, whatever names it carries: the UI dials the
    station over loopback, on the socket this process bound, by an address no certificate names."""
    ctx = ssl.create_default_context(cafile=str(cert))
    ctx.check_hostname = False
    ctx.verify_flags |= ssl.VERIFY_X509_PARTIAL_CHAIN  # (a leaf certificate as its own trust anchor)
    return ctx


def _reason(r: httpx.Response) -> str:
    """What the API gave as the reason: its `detail`, or pydantic's list of problems by the field each names."""
    if not r.headers.get("content-type", "").startswith("application/json"):
        return r.text
    detail = r.json().get("detail", r.text)
    if isinstance(detail, list):
        return "; ".join(f"{'.'.join(str(x) for x in d.get('loc', [])[1:])}: {d.get('msg')}" for d in detail[:3])
    return str(detail)
