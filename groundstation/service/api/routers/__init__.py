"""One router per resource under /api/v1: state, missions, commands, params, the emulator, logs,
the lease, and the topic stream."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Depends

from groundstation.service.api.deps import auth
from groundstation.service.api.models import Problem

V1 = "/api/v1"
ERRORS: dict[int | str, dict[str, Any]] = {code: {"model": Problem} for code in (401, 403, 409, 503)}


def router(tag: str) -> APIRouter:
    """A router of the resources tagged `tag`, every call behind the bearer token: served under
    /api/v1, and a vehicle's also under /api/v1/vehicles/{vehicle_id} (service.py mounts them)."""
    return APIRouter(tags=[tag], dependencies=[Depends(auth)], responses=ERRORS)
