"""The vehicle's parameters as the session offers them: cflib's param table read and written over
the link, each refusal turned into the API's answer (unknown 404, read-only 403, a bad value 422,
no link 503)."""

from __future__ import annotations

from groundstation.adapters.link.errors import LinkError
from groundstation.adapters.link.params import ParamRefused
from groundstation.adapters.link.vehicle import VehicleLink
from groundstation.core.state_table import CommandRefused
from protocols.status import ParamInfo

_STATUS = {"unknown": 404, "read-only": 403, "value": 422}


class VehicleParams:
    """`session.params`: every parameter with its value, and one set."""

    def __init__(self, link: VehicleLink) -> None:
        self.link = link

    def params(self) -> dict[str, ParamInfo]:
        try:
            return self.link.params()
        except LinkError as exc:
            raise CommandRefused(str(exc), 503) from None

    def set_param(self, name: str, value: float) -> float:
        try:
            return self.link.set_param(name, value)
        except ParamRefused as exc:
            raise CommandRefused(str(exc), _STATUS[exc.why]) from None
        except LinkError as exc:
            raise CommandRefused(str(exc), 503) from None
