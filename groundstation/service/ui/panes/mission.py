"""The Mission pane (Plan): the stored missions, a new one, a mission file imported or exported,
and the mission being planned in the scene (`editor.MissionEditor`) with its energy check. A plan
needs no lease: an observer may plan too; flying it (on Fly) needs the lease."""

from __future__ import annotations

from groundstation.service.ui.cockpit import Cockpit, Now, set_value
from groundstation.service.ui.editor import MissionEditor
from groundstation.service.ui.survey_editor import SurveyEditor

NONE = "(none)"


class MissionPane:
    def __init__(self, cockpit: Cockpit) -> None:
        self.cockpit = cockpit
        gui = cockpit.gui
        with gui.add_folder("Mission"):
            self.stored = gui.add_dropdown("stored missions", (NONE,))
            new = gui.add_button("New mission", hint="plan a new one: click on the ground to add waypoints")
            upload = gui.add_upload_button("Import a mission file", mime_type="application/json")
            self.export = gui.add_markdown("")
            self.editor = MissionEditor(cockpit.client, cockpit.api, cockpit.refused)
            self.survey = SurveyEditor(cockpit.client, self.editor)
        self._ids: dict[str, str] = {}  # the dropdown's label -> mission id
        self.stored.on_update(lambda _: cockpit.attempt(self._load_stored))
        new.on_click(lambda _: self.editor.new())
        upload.on_upload(lambda _: cockpit.attempt(lambda: self.editor.load(
            cockpit.api.import_mission(upload.value.content).id)))

    def _load_stored(self) -> None:
        mission_id = self._ids.get(self.stored.value)
        if mission_id is not None and mission_id != self.editor.mission_id:
            self.editor.load(mission_id)

    def refresh(self) -> None:
        """The stored missions in the dropdown (every few seconds: it is a call to the API)."""
        self._ids = {f"{m.name or 'unnamed'} · {m.id}": m.id for m in self.cockpit.api.missions() if m.valid}
        current = next((k for k, v in self._ids.items() if v == self.editor.mission_id), NONE)
        self.stored.options = (NONE, *self._ids)
        if self.stored.value != current:
            set_value(self.stored, current)
        mid = self.editor.mission_id
        self.export.content = "" if mid is None else f"[export the mission file](/api/v1/missions/{mid}/export)"

    def draw(self, now: Now) -> None:
        pass  # (the plan is drawn as it is edited; the lists come with `refresh`)
