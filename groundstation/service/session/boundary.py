"""What the API process may ask of the flight session, and nothing else: `FlightApi`, a typed
Protocol made of one per part of the session (commands, readouts, params, world). The session's
parts implement them in the flight process (`served`), `FlightClient` in the API process by
calling across, a replay by refusing every command; the type checker holds each to it, so a
renamed method is an error before anything runs.

The pilot's commands cross as one method, `command`, named by the table (`protocols.commands`),
so that a new command is a row there and its handler, with nothing to add on the way.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

from groundstation.core.mission.energy import EnergyEstimate
from groundstation.core.mission.model import Mission
from protocols.control_lines import Injection, SimTruth
from protocols.status import FlightSummary, LoopStats, ParamInfo, VehicleSnapshot


class CommandsApi(Protocol):
    """The session's commands (`session.commands`)."""

    def command(self, /, name: str, by: str = "pilot", **args: object) -> object:
        """The table's command `name` with its body model's fields as keyword arguments."""
        ...

    def check_mission(self, mission: Mission) -> EnergyEstimate: ...
    def pilot_lost(self, pilot: str, why: str) -> None: ...


class ReadoutsApi(Protocol):
    """The session's read-outs (`session.readouts`)."""

    def status(self) -> VehicleSnapshot: ...
    def flight_summary(self) -> FlightSummary: ...
    def loop_stats(self, window_s: float = 60.0) -> LoopStats: ...


class ParamsApi(Protocol):
    """The vehicle's parameters (`session.params`)."""

    def params(self) -> dict[str, ParamInfo]: ...
    def set_param(self, name: str, value: float) -> float: ...


class WorldApi(Protocol):
    """The emulated world (`session.world`)."""

    def inject(self, what: Injection) -> None: ...
    def truth(self) -> SimTruth: ...


class FlightApi(CommandsApi, ReadoutsApi, ParamsApi, WorldApi, Protocol):
    """What the API process may ask of the flight session: the session's parts' methods, by name."""


class FlightProcessError(RuntimeError):
    """The flight process died or stopped answering."""


if TYPE_CHECKING:  # (the flight process imports it when it runs: the API process never needs the session's code)
    from groundstation.service.session.session import Session


def served(session: Session) -> dict[str, Callable[..., object]]:
    """Each FlightApi method by name, bound to the session's part that carries it. The assignments
    hold each part to its protocol, so a renamed method is a type error before anything runs."""
    commands: CommandsApi = session.commands
    readouts: ReadoutsApi = session.readouts
    params: ParamsApi = session.params
    world: WorldApi = session.world
    parts: list[tuple[object, type]] = [
        (commands, CommandsApi), (readouts, ReadoutsApi), (params, ParamsApi), (world, WorldApi)]
    return {name: getattr(part, name) for part, api in parts for name in vars(api) if not name.startswith("_")}
