"""The Parameters pane: the vehicle's parameters as its TOC lists them, in cfclient's groups (the
name's part before the dot), each editable where the vehicle allows it. A write goes through the
API, so its range check and the lease apply; a refusal is shown and the field goes back to what
the vehicle holds."""

from __future__ import annotations

import viser

from groundstation.service.ui.client import Refused
from groundstation.service.ui.cockpit import Cockpit, Now, set_value
from protocols.status import ParamInfo


class ParametersPane:
    def __init__(self, cockpit: Cockpit) -> None:
        self.cockpit, self.gui = cockpit, cockpit.gui
        self.folder = self.gui.add_folder("Parameters")
        with self.folder:
            self.note = self.gui.add_markdown("not read from the vehicle yet")
        self.inputs: dict[str, viser.GuiNumberHandle[float]] = {}
        self._held: dict[str, float] = {}  # what the vehicle last confirmed

    def refresh(self) -> None:
        """The values as the station last read them (a call to the API: every few seconds)."""
        listed = self.cockpit.api.params()
        if not self.inputs and listed:
            self._build(listed)
        for p in listed:
            handle = self.inputs.get(p.name)
            if handle is not None and p.value is not None:
                self._held[p.name] = p.value
                set_value(handle, p.value)

    def _build(self, listed: list[ParamInfo]) -> None:
        groups: dict[str, list[ParamInfo]] = {}
        for p in listed:
            groups.setdefault(p.name.partition(".")[0], []).append(p)
        self.note.content = f"{len(listed)} parameters in {len(groups)} groups · grey: read-only"
        with self.folder:
            for group, params in sorted(groups.items()):
                with self.gui.add_folder(group, expand_by_default=False):
                    for p in params:
                        self._add(p)

    def _add(self, p: ParamInfo) -> None:
        name = p.name
        whole = p.type != "float"
        handle = self.gui.add_number(name.partition(".")[2] or name, initial_value=p.value or 0.0,
                                     step=1.0 if whole else 0.01, hint=f"{name} ({p.type})", disabled=not p.writable)
        self.inputs[name] = handle
        if p.writable:
            self.cockpit.control(handle)
            handle.on_update(lambda event: self._write(name, handle) if event.client is not None else None)

    def _write(self, name: str, handle: viser.GuiNumberHandle[float]) -> None:
        try:
            confirmed = self.cockpit.api.set_param(name, float(handle.value)).value
        except Refused as exc:
            self.cockpit.refused(f"Parameter {name} not set", exc.reason)
            confirmed = self._held.get(name, handle.value)
        if confirmed is not None:
            self._held[name] = confirmed
            set_value(handle, confirmed)

    def draw(self, now: Now) -> None:
        pass  # (read from the API, not the bus: `refresh`)
