"""What a browser does, done as any API client does it: over the station's own REST API, with its
own pilot lease, so every command and edit meets the same validation and the same lease rules as
a script would. A refusal comes back as a `Refused` naming the API's reason (shown to the user)."""

from __future__ import annotations

import itertools
import ssl
from pathlib import Path
from typing import Any

import httpx

from groundstation.api.guard import UI_HEADER, UI_HEADER_VALUE

_NAMES = itertools.count(1)


class Refused(Exception):
    """The API said no: `reason` is its `detail`, `status` its HTTP status."""

    def __init__(self, reason: str, status: int) -> None:
        super().__init__(reason)
        self.reason = reason
        self.status = status


class ApiClient:
    """One browser's way into the API: observing until it takes the lease."""

    def __init__(self, base_url: str, token: str | None, tls_cert: Path | None = None) -> None:
        headers = {UI_HEADER: UI_HEADER_VALUE, **({"Authorization": f"Bearer {token}"} if token else {})}
        self.http = httpx.Client(base_url=base_url + "/api/v1", headers=headers, timeout=15.0,
                                 verify=True if tls_cert is None else own_certificate(tls_cert))
        self.pilot = f"browser-{next(_NAMES)}"

    @property
    def is_pilot(self) -> bool:
        return "X-Lease-Id" in self.http.headers

    @property
    def lease_id(self) -> str | None:
        return self.http.headers.get("X-Lease-Id")

    def call(self, method: str, path: str, **kwargs: Any) -> Any:
        """The JSON answer, or Refused with the API's reason."""
        try:
            r = self.http.request(method, path, **kwargs)
        except httpx.HTTPError as exc:
            raise Refused(f"the station did not answer: {exc}", 503) from None
        if r.status_code >= 400:
            raise Refused(_reason(r), r.status_code)
        return r.json() if r.content else None

    def take_over(self) -> None:
        grant = self.call("POST", "/lease", json={"pilot": self.pilot, "takeover": True})
        self.http.headers["X-Lease-Id"] = grant["lease_id"]

    def release(self) -> None:
        if self.is_pilot:
            try:
                self.call("DELETE", "/lease")
            except Refused:
                pass  # (someone took it over meanwhile)
            del self.http.headers["X-Lease-Id"]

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
