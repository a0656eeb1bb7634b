"""One browser's survey being planned, in 3D, beside the waypoint editor: "Draw a survey", then a
click on the floor for each corner (three make a polygon, and from then on every edit is the
mission sent to the API, as the waypoints are), a drag of a corner's gizmo moves it, and the
separation, overlaps and speed are set in the pane. The transects and each planned frame's
footprint are drawn; the planned coverage, the frames and the energy check follow every edit.

A survey needs a mission with a waypoint: a new mission starts with one above the take-off spot
(the survey is flown after it)."""

from __future__ import annotations

from functools import partial

import numpy as np
import viser

from groundstation.core.mission.model import Waypoint
from groundstation.core.mission.survey import Survey, area_m2, expand, footprint_corners, planned_coverage_pct
from groundstation.service.ui.editor import GIZMO_M, MissionEditor, edited

CORNER_COLOUR, TRANSECT_COLOUR, FOOTPRINT_COLOUR = (230, 120, 30), (230, 120, 30), (250, 200, 120)
START = Waypoint.model_construct(x=0.0, y=0.0, z=1.0)  # a new survey mission's first waypoint


class SurveyEditor:
    def __init__(self, client: viser.ClientHandle, editor: MissionEditor) -> None:
        self.client, self.editor = client, editor
        self.drawing = False
        self._drafting = False  # a new survey's first corners, not yet three (its polygon is `_corners`)
        self._corners: list[tuple[float, float]] = []
        self._nodes: list[viser.TransformControlsHandle] = []
        scene = client.scene
        self._outline = scene.add_line_segments("/plan/survey/outline", np.zeros((1, 2, 3)), CORNER_COLOUR,
                                                thickness=0.015, visible=False)
        self._transects = scene.add_line_segments("/plan/survey/transects", np.zeros((1, 2, 3)), TRANSECT_COLOUR,
                                                  thickness=0.008, visible=False)
        self._footprints = scene.add_line_segments("/plan/survey/footprints", np.zeros((1, 2, 3)), FOOTPRINT_COLOUR,
                                                   thickness=0.003, visible=False)
        gui = client.gui
        with gui.add_folder("Survey"):
            self.status = gui.add_markdown("no survey: press Draw a survey, then click its corners on the floor")
            self.draw_button = gui.add_button("Draw a survey", hint="then click the polygon's corners on the floor")
            self.finish = gui.add_button("Finish survey", visible=False)
            self.separation = gui.add_number("separation (m)", initial_value=0.75, min=0.3, max=3.9, step=0.05)
            self.side = gui.add_number("side overlap (%)", initial_value=70.0, min=0.0, max=85.0, step=5.0)
            self.front = gui.add_number("front overlap (%)", initial_value=70.0, min=0.0, max=85.0, step=5.0)
            self.speed = gui.add_number("survey speed (m/s)", initial_value=0.3, min=0.05, max=1.0, step=0.05)
            self.delete = gui.add_button("Delete survey", color="red")
        self.draw_button.on_click(lambda _: self.start())
        self.finish.on_click(lambda _: self.stop())
        self.delete.on_click(lambda _: self._delete())
        for field in (self.separation, self.side, self.front, self.speed):
            field.on_update(lambda _: self._settings_changed())
        editor.on_change.append(self.draw)

    # --- what the browser did ----------------------------------------------------------------
    def start(self) -> None:
        self.drawing, self._drafting, self._corners = True, True, []
        self.editor.click_hook = self.corner
        self.draw_button.visible, self.finish.visible = False, True
        self.status.content = "click the survey's corners on the floor (three at least), then Finish survey"

    def stop(self) -> None:
        self.drawing, self._drafting, self._corners = False, False, []
        self.editor.click_hook = None
        self.draw_button.visible, self.finish.visible = True, False
        self.draw()

    def corner(self, x: float, y: float) -> None:
        """A click on the floor while drawing: the next corner."""
        self._place([*self._polygon(), (round(x, 2), round(y, 2))])

    def _moved(self, k: int, event: viser.TransformControlsEvent) -> None:
        if event.phase != "end":
            return
        polygon = self._polygon()
        polygon[k] = (round(float(event.target.position[0]), 2), round(float(event.target.position[1]), 2))
        self._place(polygon)

    def _place(self, polygon: list[tuple[float, float]]) -> None:
        """The polygon as edited: kept here until it has three corners, then the mission's."""
        if len(polygon) < 3:
            self._corners = polygon
            self.draw()
        else:
            self._commit(polygon)

    def _settings_changed(self) -> None:
        if self._survey() is not None and not self._drafting:
            self._commit(self._polygon())

    def _delete(self) -> None:
        mission = self.editor.mission
        self._corners = []
        if mission is not None and mission.surveys:
            self.editor.commit(mission.model_copy(update={"surveys": mission.surveys[:-1]}))
        self.stop()

    # --- the mission ---------------------------------------------------------------------------
    def _survey(self) -> Survey | None:
        mission = self.editor.mission
        return mission.surveys[-1] if mission is not None and mission.surveys else None

    def _polygon(self) -> list[tuple[float, float]]:
        """The polygon being drawn: the new survey's first corners, else the last survey's."""
        survey = self._survey()
        return list(self._corners) if self._drafting or survey is None else list(survey.polygon)

    def _commit(self, polygon: list[tuple[float, float]]) -> None:
        """The mission with this survey (the last one replaced while it is being drawn), through the API."""
        mission = self.editor.mission or edited(None, [START])
        survey = Survey.model_construct(
            polygon=polygon, separation_m=float(self.separation.value), side_overlap_pct=float(self.side.value),
            front_overlap_pct=float(self.front.value), speed_mps=float(self.speed.value), angle_deg=None,
            cell_m=0.05, after_waypoint=len(mission.waypoints))
        kept = mission.surveys if self._drafting else mission.surveys[:-1]
        if self.editor.commit(mission.model_copy(update={"surveys": [*kept, survey]})):
            self._drafting, self._corners = False, []

    # --- the scene ------------------------------------------------------------------------------
    def draw(self) -> None:
        """The polygon's corners (each in a gizmo), its outline, the transects and the footprints."""
        for node in self._nodes:
            node.remove()
        self._nodes = []
        polygon = self._polygon()
        scene = self.client.scene
        for k, (x, y) in enumerate(polygon):
            node = scene.add_transform_controls(f"/plan/survey/c{k}", scale=GIZMO_M, disable_rotations=True,
                                                active_axes=(True, True, False), position=(x, y, 0.02))
            scene.add_icosphere(f"/plan/survey/c{k}/ball", radius=0.05, color=CORNER_COLOUR)
            node.on_update(partial(self._moved, k))
            self._nodes.append(node)
        closed = len(polygon) >= 3
        if len(polygon) >= 2:
            p = np.array([[x, y, 0.02] for x, y in polygon])
            ends = np.roll(p, -1, axis=0) if closed else p[1:]
            self._outline.points = np.stack([p[: len(ends)], ends], axis=1)
        self._outline.visible = len(polygon) >= 2
        survey = self._survey()
        shown = survey is not None and not self._drafting
        self._transects.visible = self._footprints.visible = shown
        if survey is not None and shown:
            self._draw_plan(survey)
        elif not self.drawing:
            self.status.content = "no survey: press Draw a survey, then click its corners on the floor"

    def _draw_plan(self, survey: Survey) -> None:
        plan = expand(survey)
        z = survey.separation_m
        self._transects.points = np.array([[[a[0], a[1], z], [b[0], b[1], z]] for a, b in plan.legs])
        boxes = [footprint_corners(fx, fy, plan.heading_rad, survey.separation_m) for fx, fy in plan.frames]
        segments = [[[*c[i], 0.01], [*c[(i + 1) % 4], 0.01]] for c in boxes for i in range(4)]
        self._footprints.points = np.array(segments)
        self.status.content = (f"survey: {len(plan.legs)} transects {plan.spacing_m:.2f} m apart, "
                               f"**{len(plan.frames)} frames**, planned coverage "
                               f"**{planned_coverage_pct(survey, plan):.0f} %** of "
                               f"{abs(area_m2(survey.polygon)):.1f} m2 at {survey.separation_m:.2f} m")

