"""One browser's mission being planned, in 3D: a click on the ground adds a waypoint, a drag of its
gizmo moves it (height included), a click on it selects it for its heading, hold, speed and duty
cap, or its deletion; the path between the waypoints is drawn. Every edit is the mission file sent
to the API (created, then replaced), so it meets the same validation as any client's: a refusal
(a 422 naming the field) is shown and the edit undone. The energy check follows every edit.

Planning is not flying: an observer may plan too; starting the mission needs the lease."""

from __future__ import annotations

import threading
from collections.abc import Callable
from functools import partial

import numpy as np
import viser

from groundstation.core.mission.model import SPEED_MPS, Geofence, Mission, Waypoint
from groundstation.service.ui.client import ApiClient, Refused
from groundstation.service.ui.cockpit import set_value

NEW_NAME = "edited in the browser"
NEW_GEOFENCE = Geofence(min=(-3.0, -3.0, 0.0), max=(3.0, 3.0, 3.0))
NEW_RECOVERY = (0.0, 0.0, 1.0)
NEW_Z_M = 1.2
WAYPOINT_COLOUR, SELECTED_COLOUR = (40, 110, 230), (240, 180, 0)
PICK_M = 0.15
GIZMO_M = 0.5  # the drag handles' length


def ground_point(origin: tuple[float, float, float], direction: tuple[float, float, float],
                 ) -> tuple[float, float] | None:
    """Where a click's ray meets the floor (z = 0), if it does."""
    if direction[2] >= -1e-6:
        return None
    t = -origin[2] / direction[2]
    return origin[0] + t * direction[0], origin[1] + t * direction[1]


def edited(mission: Mission | None, waypoints: list[Waypoint]) -> Mission:
    """`mission` with these waypoints (a new one's defaults where there is none yet), not yet
    validated: the API validates it, as any client's."""
    if mission is None:
        return Mission.model_construct(name=NEW_NAME, geofence=NEW_GEOFENCE, recovery=NEW_RECOVERY,
                                       waypoints=waypoints)
    return mission.model_copy(update={"waypoints": waypoints})


class MissionEditor:
    def __init__(self, client: viser.ClientHandle, api: ApiClient, notify: Callable[[str, str], None]) -> None:
        self.client, self.api, self.notify = client, api, notify
        self.mission: Mission | None = None  # (none until the first waypoint: a mission has one at least)
        self.mission_id: str | None = None
        self.selected: int | None = None
        self.click_hook: Callable[[float, float], None] | None = None  # where a click on the floor goes instead
        self.on_change: list[Callable[[], None]] = []  # told after every redraw (the survey editor's)
        self._lock = threading.Lock()
        self._nodes: list[tuple[viser.IcosphereHandle, viser.TransformControlsHandle]] = []
        self._path = client.scene.add_line_segments("/plan/path", np.zeros((1, 2, 3)), WAYPOINT_COLOUR, thickness=0.01,
                                                    visible=False)
        client.scene.on_click()(self._clicked)
        gui = client.gui
        self.energy = gui.add_markdown("click on the ground to add a waypoint")
        with gui.add_folder("Selected waypoint", expand_by_default=False) as self.folder:
            self.which = gui.add_markdown("none selected: click a waypoint")
            self.free = gui.add_checkbox("free heading", initial_value=True)
            self.heading = gui.add_number("heading (deg)", initial_value=0.0, min=-180.0, max=180.0, step=5.0)
            self.hold = gui.add_number("hold (s)", initial_value=0.0, min=0.0, max=3600.0, step=0.5)
            self.speed = gui.add_number("speed (m/s)", initial_value=SPEED_MPS, min=0.05, max=2.0, step=0.05)
            self.duty = gui.add_number("duty cap (%)", initial_value=100.0, min=1.0, max=100.0, step=5.0)
            self.delete = gui.add_button("Delete waypoint", color="red")
        self.free.on_update(lambda _: self._edit_selected())
        for field in (self.heading, self.hold, self.speed, self.duty):
            field.on_update(lambda _: self._edit_selected())
        self.delete.on_click(lambda _: self._delete_selected())

    @property
    def waypoints(self) -> list[Waypoint]:
        return [] if self.mission is None else list(self.mission.waypoints)

    # --- what the browser did ----------------------------------------------------------------
    def _clicked(self, event: viser.SceneClickEvent) -> None:
        """A click near a waypoint selects it; a click elsewhere on the floor adds one there (or,
        while a survey is drawn, a corner)."""
        if self.click_hook is not None:
            hit = ground_point(event.ray_origin, event.ray_direction)
            if hit is not None:
                self.click_hook(*hit)
            return
        near = self._waypoint_on_ray(np.array(event.ray_origin), np.array(event.ray_direction))
        if near is not None:
            self.select(near)
            return
        hit = ground_point(event.ray_origin, event.ray_direction)
        if hit is None:
            return
        wps = [*self.waypoints, Waypoint.model_construct(x=round(hit[0], 2), y=round(hit[1], 2), z=NEW_Z_M)]
        if self.commit(edited(self.mission, wps)):
            self.select(len(wps) - 1)

    def _waypoint_on_ray(self, origin: np.ndarray, direction: np.ndarray) -> int | None:
        """The waypoint the click's ray passes nearest, within a waypoint's reach on screen (0.15 m)."""
        wps = self.waypoints
        if not wps:
            return None
        pts = np.array([[w.x, w.y, w.z] for w in wps]) - origin
        d = direction / np.linalg.norm(direction)
        miss = np.linalg.norm(pts - np.outer(pts @ d, d), axis=1)
        i = int(np.argmin(miss))
        return i if miss[i] < PICK_M and pts[i] @ d > 0 else None

    def _gizmo(self, i: int, event: viser.TransformControlsEvent) -> None:
        if event.phase == "end":  # (a drag sends its pose all the way; the edit is where it ends)
            self._changed(i, **dict(zip("xyz", (round(float(v), 2) for v in event.target.position), strict=True)))

    def _changed(self, i: int, **fields: float | None) -> None:
        wps = self.waypoints
        wps[i] = wps[i].model_copy(update=fields)
        self.commit(edited(self.mission, wps))

    def _edit_selected(self) -> None:
        if self.selected is None or self._filling:
            return
        self._changed(self.selected, heading_deg=None if self.free.value else float(self.heading.value),
                      hold_s=float(self.hold.value), speed_mps=float(self.speed.value),
                      duty_cap_pct=float(self.duty.value))

    def _delete_selected(self) -> None:
        if self.selected is None:
            return
        wps = self.waypoints
        del wps[self.selected]
        if self.commit(edited(self.mission, wps)):
            self.select(None)

    # --- through the API -----------------------------------------------------------------------
    def commit(self, mission: Mission) -> bool:
        """Send the edited mission; on a refusal show it and keep what was there."""
        with self._lock:
            try:
                record = (self.api.create_mission(mission) if self.mission_id is None
                          else self.api.replace_mission(self.mission_id, mission))
            except Refused as exc:
                self.notify("The mission was not changed", exc.reason)
                self.draw()
                return False
            self.mission, self.mission_id = record.mission, record.id
            self.draw()
        self.check_energy()
        return True

    def load(self, mission_id: str) -> None:
        """Edit a stored mission (its edits replace it)."""
        with self._lock:
            self.mission = self.api.mission(mission_id)
            self.mission_id = mission_id
            self.selected = None
            self.draw()
        self.check_energy()

    def show(self, mission: Mission) -> None:
        """A mission to look at that is not stored (a replay's): drawn; an edit stores it anew."""
        with self._lock:
            self.mission, self.mission_id, self.selected = mission, None, None
            self.draw()

    def new(self) -> None:
        with self._lock:
            self.mission, self.mission_id, self.selected = None, None, None
            self.draw()
        self.energy.content = "click on the ground to add a waypoint"

    def check_energy(self) -> None:
        if self.mission_id is None:
            return
        try:
            e = self.api.energy(self.mission_id)
        except Refused as exc:
            self.energy.content = f"energy check: {exc.reason}"
            return
        ok = e.feasible
        verdict = f"<span style='color:{'green' if ok else 'red'}'>■ {'feasible' if ok else 'NOT ENOUGH ENERGY'}</span>"
        surveys = "" if not e.frames else f" · its surveys take {e.frames} frames"
        self.energy.content = (f"mission `{self.mission_id}` · {len(self.waypoints)} waypoints{surveys}  \n"
                               f"{verdict}: **{e.energy_mAh:.0f} mAh** of {e.available_mAh:.0f} mAh above the "
                               f"low-battery return, about {e.flight_time_s / 60:.1f} min")

    # --- the scene and the selection ---------------------------------------------------------
    _filling = False

    def select(self, i: int | None) -> None:
        self.selected = i
        for j, (ball, _gizmo) in enumerate(self._nodes):
            ball.color = SELECTED_COLOUR if j == i else WAYPOINT_COLOUR
        if i is None:
            self.which.content = "none selected: click a waypoint"
            return
        w = self.waypoints[i]
        self._filling = True  # (filling the fields in is not an edit)
        try:
            self.which.content = f"waypoint **{i + 1}** at ({w.x:.2f}, {w.y:.2f}, {w.z:.2f}) m"
            set_value(self.free, w.heading_deg is None)
            set_value(self.heading, w.heading_deg or 0.0)
            for handle, value in ((self.hold, w.hold_s), (self.speed, w.speed_mps), (self.duty, w.duty_cap_pct)):
                set_value(handle, value)
        finally:
            self._filling = False
        self.folder.expand_by_default = True

    def draw(self) -> None:
        """The waypoints (a ball in a gizmo each) and the path, as the mission now is."""
        for ball, gizmo in self._nodes:
            ball.remove()
            gizmo.remove()
        self._nodes = []
        scene = self.client.scene
        wps = self.waypoints
        for i, w in enumerate(wps):
            gizmo = scene.add_transform_controls(f"/plan/wp{i}", scale=GIZMO_M, disable_rotations=True,
                                                 position=(w.x, w.y, w.z))
            colour = SELECTED_COLOUR if i == self.selected else WAYPOINT_COLOUR
            ball = scene.add_icosphere(f"/plan/wp{i}/ball", radius=0.07, color=colour)
            scene.add_label(f"/plan/wp{i}/label", str(i + 1), position=(0.0, 0.0, 0.12))
            gizmo.on_update(partial(self._gizmo, i))
            self._nodes.append((ball, gizmo))
        if len(wps) >= 2:
            pts = np.array([[w.x, w.y, w.z] for w in wps])
            self._path.points = np.stack([pts[:-1], pts[1:]], axis=1)
        self._path.visible = len(wps) >= 2
        for told in self.on_change:
            told()
