"""The Parameters pane: the vehicle's parameters as its TOC lists them, in cfclient's groups (the
name's part before the dot), each editable where the vehicle allows it. A write goes through the
API, so its range check and the lease apply; a refusal is shown and the field goes back to what
the vehicle holds."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from groundstation.ui.client import ApiClient, Refused


class ParametersPane:
    def __init__(self, gui: Any, api: ApiClient, refused: Callable[[str, str], None]) -> None:
        self.gui, self.api, self.refused = gui, api, refused
        self.folder = gui.add_folder("Parameters", expand_by_default=False)
        with self.folder:
            self.note = gui.add_markdown("not read from the vehicle yet")
        self.inputs: dict[str, Any] = {}
        self.writable: list[Any] = []  # for the console to disable while observing
        self._held: dict[str, float] = {}  # what the vehicle last confirmed

    def refresh(self) -> None:
        """The values as the station last read them (a call to the API: every few seconds)."""
        listed = self.api.call("GET", "/params")
        if not self.inputs and listed:
            self._build(listed)
        for p in listed:
            handle = self.inputs.get(p["name"])
            if handle is not None and p["value"] is not None:
                self._held[p["name"]] = p["value"]
                handle.value = p["value"]

    def _build(self, listed: list[dict[str, Any]]) -> None:
        groups: dict[str, list[dict[str, Any]]] = {}
        for p in listed:
            groups.setdefault(p["name"].partition(".")[0], []).append(p)
        self.note.content = f"{len(listed)} parameters in {len(groups)} groups · grey: read-only"
        with self.folder:
            for group, params in sorted(groups.items()):
                with self.gui.add_folder(group, expand_by_default=False):
                    for p in params:
                        self._add(p)

    def _add(self, p: dict[str, Any]) -> None:
        name = p["name"]
        whole = p["type"] != "float"
        handle = self.gui.add_number(name.partition(".")[2] or name, initial_value=p["value"] or 0,
                                     step=1 if whole else 0.01, hint=f"{name} ({p['type']})",
                                     disabled=not p["writable"])
        self.inputs[name] = handle
        if p["writable"]:
            self.writable.append(handle)
            handle.on_update(lambda event: self._write(name, handle) if event.client is not None else None)

    def _write(self, name: str, handle: Any) -> None:
        try:
            confirmed = self.api.call("PUT", f"/params/{name}", json={"value": handle.value})["value"]
        except Refused as exc:
            self.refused(f"Parameter {name} not set", exc.reason)
            confirmed = self._held.get(name, handle.value)
        self._held[name] = confirmed
        handle.value = confirmed
