"""A replay's controls (`beavis-gs replay`): where it is, and play, pause, a jump, the speed. A
station flying a vehicle has no replay: 404."""

from __future__ import annotations

from typing import Any

from fastapi import HTTPException

from groundstation.adapters.recorder.replay import Replay
from groundstation.service.api.deps import StationDep
from groundstation.service.api.models import Problem, ReplayIn, ReplayOut
from groundstation.service.api.routers import router
from protocols.status import ReplayState

routes = router("replay")
NOT_A_REPLAY: dict[int | str, dict[str, Any]] = {
    404: {"model": Problem, "description": "this station flies a vehicle: it is not a replay"}}


def _replay(station: StationDep) -> Replay:
    if station.replay is None:
        raise HTTPException(404, "this station flies a vehicle: it is not a replay")
    return station.replay


@routes.get("/replay", response_model=ReplayOut, responses=NOT_A_REPLAY)
def replay_state(station: StationDep) -> ReplayState:
    return _replay(station).state()


@routes.post("/replay", response_model=ReplayOut,
          responses={**NOT_A_REPLAY, 422: {"model": Problem, "description": "a position outside the flight"}})
def replay_control(body: ReplayIn, station: StationDep) -> ReplayState:
    try:
        return _replay(station).control(body.playing, body.position_s, body.speed)
    except ValueError as exc:
        raise HTTPException(422, str(exc)) from None
