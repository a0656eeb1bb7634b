"""The 3D scene every browser shares: the room (ground grid, geofence, recovery point, the terrain
boxes the station knows of, coloured by their temperature, and the world's roofs), the vehicle
at its estimated pose (the balloon, the body with its four motors coloured by thrust and a failed
one in red, the heading arrow, the ToF ray down to what lies below), the setpoint, a trail of the
last 60 s (the whole flight's is kept for the browsers that ask for it), and with the emulated
vehicle a faint ghost at the simulator's true position.

It draws what the bus says, nothing more: `draw` takes the newest messages and the snapshot."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np
import viser

from protocols.control_lines import SimTruth
from protocols.messages import FaultStatus, FlightState, MotorCommandSent, Setpoint
from protocols.status import RoofOutline, TerrainBox, VehicleSnapshot
from protocols.telemetry import PWM_MAX

TRAIL_S = 60.0
TRAIL_HZ = 5.0
WHOLE_TRAIL_SEGMENTS = 3000  # the whole flight's trail, drawn with at most this many segments
SINGLE_COLOUR = (150, 190, 235)  # a single vehicle's balloon
TRAIL_COLOUR = (70, 70, 230)  # red and green equal: told apart from the plan's and the geofence's blues
FENCE_COLOUR = (60, 120, 220)
UNFLOWN_COLOUR = (220, 40, 40)  # a fleet survey's strip its vehicle left
ARM_M = 0.08  # body centre to a motor (the paper's d_separation)
MOTOR_DIRS = np.array([[-1.0, -1.0], [-1.0, 1.0], [1.0, 1.0], [1.0, -1.0]]) / math.sqrt(2.0)  # M1..M4 (Eq. 1)
FAILED = (220, 30, 30)
ROOF_COLOUR = (120, 120, 130)
ROOM_C = 21.0


def _yaw_wxyz(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0))


def _thrust_colour(pwm: int) -> tuple[int, int, int]:
    """Grey at rest, through green to orange at full power."""
    f = min(max(pwm / PWM_MAX, 0.0), 1.0)
    return (int(90 + 165 * f), int(90 + 110 * (1 - abs(2 * f - 1))), int(90 * (1 - f)))


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    """#rrggbb as (r, g, b)."""
    h = hex_colour.lstrip("#")
    return (int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16))


def _temperature_colour(temp_c: float | None) -> tuple[int, int, int]:
    """Sand at room temperature, to red at 30 degC above it and blue at 30 degC below."""
    room = np.array([170.0, 160.0, 135.0])
    f = 0.0 if temp_c is None else min(max((temp_c - ROOM_C) / 30.0, -1.0), 1.0)
    end = np.array([240.0, 60.0, 20.0]) if f > 0 else np.array([40.0, 110.0, 240.0])
    r, g, b = (room + abs(f) * (end - room)).astype(int)
    return (int(r), int(g), int(b))


def trail_segments(points: list[tuple[float, float, float]], most: int) -> np.ndarray | None:
    """`points` as line segments, (N, 2, 3), every k-th point where there are more than `most`
    (the newest always the end); None with fewer than two."""
    if len(points) < 2:
        return None
    step = -(-len(points) // most)  # (ceil: at most `most` segments)
    pts = np.array(points[::-1][::step][::-1])
    return np.stack([pts[:-1], pts[1:]], axis=1) if len(pts) >= 2 else None


def roof_segments(roofs: tuple[RoofOutline, ...]) -> np.ndarray | None:
    """Each roof's outline at its height and on the floor, and its corners' uprights: (N, 2, 3)."""
    segments = []
    for roof in roofs:
        c = np.array(roof.corners, dtype=float)
        nxt = np.roll(c, -1, axis=0)
        for z0, z1, a, b in ((roof.height_m, roof.height_m, c, nxt), (0.0, 0.0, c, nxt), (0.0, roof.height_m, c, c)):
            segments.append(np.stack([np.column_stack([a, np.full(len(a), z0)]),
                                      np.column_stack([b, np.full(len(b), z1)])], axis=1))
    return np.concatenate(segments) if segments else None


class VehicleDrawing:
    """One vehicle in the scene, everything under `root` ("" for the first, so a single vehicle's
    paths are as they always were): its balloon in its colour, the body and motors, the heading,
    the ToF ray, the setpoint, the last minute's trail, its mission's track and, with the emulated
    vehicle, the ghost at the simulator's truth."""

    def __init__(self, s: viser.SceneApi, root: str, balloon_diameter_m: float, colour: tuple[int, int, int],
                 trail_colour: tuple[int, int, int], label: str | None) -> None:
        self.frame = s.add_frame(f"{root}/vehicle", show_axes=False)
        self.balloon_radius_m = r = balloon_diameter_m / 2.0
        self.balloon_centre_m = (0.0, 0.0, 0.12 + r)  # in the vehicle's frame
        s.add_icosphere(f"{root}/vehicle/balloon", radius=r, color=colour, opacity=0.85,
                        position=self.balloon_centre_m)
        s.add_box(f"{root}/vehicle/body", color=(50, 50, 60), dimensions=(0.09, 0.09, 0.03))
        if label is not None:
            s.add_label(f"{root}/vehicle/label", label, position=(0.0, 0.0, 0.12 + 2 * r + 0.1))
        self.motors = [s.add_cylinder(f"{root}/vehicle/m{i + 1}", radius=0.018, height=0.03,
                                      color=_thrust_colour(0), position=(ARM_M * d[0], ARM_M * d[1], 0.0))
                       for i, d in enumerate(MOTOR_DIRS)]
        ahead = np.array([[[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]]])
        s.add_line_segments(f"{root}/vehicle/heading", ahead, (240, 180, 0), thickness=0.012)
        self.tof = s.add_line_segments(f"{root}/tof", np.zeros((1, 2, 3)), (255, 60, 60), thickness=0.004)
        self.setpoint = s.add_icosphere(f"{root}/setpoint", radius=0.05, color=(240, 180, 0), opacity=0.6)
        self.trail = s.add_line_segments(f"{root}/trail", np.zeros((1, 2, 3)), trail_colour, thickness=3.0,
                                         thickness_units="screen")  # (as legible zoomed out as close up)
        self.track = s.add_line_segments(f"{root}/track", np.zeros((1, 2, 3)), colour, thickness=1.5,
                                         thickness_units="screen", visible=False)
        # (a fleet survey's part its vehicle left: the strip outlined, where the rest was to be flown)
        self.unflown = s.add_line_segments(f"{root}/unflown", np.zeros((1, 2, 3)), UNFLOWN_COLOUR, thickness=4.0,
                                           thickness_units="screen", visible=False)
        self.ghost = s.add_icosphere(f"{root}/ghost", radius=r, color=(255, 120, 255), opacity=0.15, visible=False)
        # (a fleet's ghosts go unlabelled: their labels would cover the vehicles' own)
        self.ghost_label = s.add_label(f"{root}/ghost/label", "simulator truth", position=(0.0, 0.0, r + 0.1),
                                       visible=False) if label is None else None
        self.trail_colour = trail_colour
        self._trail: deque[tuple[float, float, float]] = deque(maxlen=int(TRAIL_S * TRAIL_HZ))
        self._flight: list[tuple[float, float, float]] = []  # since the last arming
        self.position = np.zeros(3)

    def add_trail_point(self, fs: FlightState) -> None:
        self._trail.append((fs.x, fs.y, fs.z))
        self._flight.append((fs.x, fs.y, fs.z))

    def new_flight(self) -> None:
        """Armed: the whole flight's trail starts again."""
        self._flight = []

    def whole_trail(self) -> np.ndarray | None:
        """The whole flight's trail as segments, (N, 2, 3)."""
        return trail_segments(self._flight, WHOLE_TRAIL_SEGMENTS)

    def draw_pose(self, fs: FlightState | None, sp: Setpoint | None) -> None:
        """At the pose rate (view.POSE_HZ)."""
        if fs is not None:
            self.position = np.array([fs.x, fs.y, fs.z])
            self.frame.position = self.position
            self.frame.wxyz = _yaw_wxyz(fs.yaw)
            self.tof.points = np.array([[[fs.x, fs.y, fs.z], [fs.x, fs.y, fs.z - max(fs.sep, 0.0)]]])
        if sp is not None:
            self.setpoint.position = np.array(sp.target)

    def draw_track(self, points: np.ndarray | None) -> None:
        """The mission it flies, (k, 3) in the world's frame from where it started; None: none."""
        self.track.visible = points is not None and len(points) >= 2
        if points is not None and len(points) >= 2:
            self.track.points = np.stack([points[:-1], points[1:]], axis=1)

    def draw_unflown(self, polygon: Sequence[tuple[float, float]] | None, z: float = 0.0) -> None:
        """The outline of a strip its vehicle left unflown, at height `z`; None: none."""
        self.unflown.visible = polygon is not None
        if polygon is not None:
            corners = np.array([(x, y, z) for x, y in polygon])
            self.unflown.points = np.stack([corners, np.roll(corners, -1, axis=0)], axis=1)

    def draw_state(self, cmd: MotorCommandSent | None, fault: FaultStatus | None, truth: SimTruth | None) -> None:
        """At the pane rate (view.PANE_HZ): motors, the trail, the ghost."""
        failed = fault.motor if fault is not None and fault.detected else None
        for i, motor in enumerate(self.motors):
            motor.color = FAILED if failed == i + 1 else _thrust_colour(cmd.pwm[i] if cmd is not None else 0)
        if len(self._trail) >= 2:
            pts = np.array(self._trail)
            self.trail.points = np.stack([pts[:-1], pts[1:]], axis=1)
        self.ghost.visible = truth is not None
        if self.ghost_label is not None:
            self.ghost_label.visible = truth is not None
        if truth is not None:
            r = float(self.ghost.radius)
            self.ghost.position = (truth.position_m[0], truth.position_m[1], truth.position_m[2] + 0.12 + r)


class Scene:
    """The room every vehicle flies in, and every vehicle (`vehicles`: its `VehicleDrawing` by id)."""

    def __init__(self, server: viser.ViserServer, balloon_diameter_m: float,
                 fleet: tuple[tuple[str, str], ...] = ()) -> None:
        """`fleet`: a fleet's vehicles (id, #rrggbb), each drawn in its colour with its label and
        trail; () for a single vehicle (drawn as ever, its id "")."""
        s = server.scene
        s.set_up_direction("+z")
        s.add_grid("/world/grid", width=10.0, height=10.0, cell_size=0.5, section_size=1.0, position=(0.0, 0.0, 0.0))
        self.fence = s.add_box("/world/geofence", color=FENCE_COLOUR, dimensions=(1.0, 1.0, 1.0), wireframe=True)
        self.recovery = s.add_cylinder("/world/recovery", radius=0.15, height=0.01, color=(60, 180, 90))
        s.add_label("/world/recovery/label", "recovery", position=(0.0, 0.0, 0.05))
        self.vehicles: dict[str, VehicleDrawing] = {}
        for k, (vehicle, colour) in enumerate(fleet or (("", ""),)):
            root = "" if k == 0 else f"/fleet/{vehicle}"
            rgb = _rgb(colour) if fleet else SINGLE_COLOUR
            self.vehicles[vehicle] = VehicleDrawing(s, root, balloon_diameter_m, rgb, rgb if fleet else TRAIL_COLOUR,
                                                    vehicle if fleet else None)
        first = next(iter(self.vehicles.values()))
        self.balloon_radius_m, self.balloon_centre_m = first.balloon_radius_m, first.balloon_centre_m
        self._scene = s
        self._boxes: list[viser.BoxHandle] = []
        self._roofs: tuple[RoofOutline, ...] = ()

    def draw_world(self, snap: VehicleSnapshot | None) -> None:
        """At the pane rate: the room as the (first vehicle's) session has it."""
        if snap is not None:
            lo, hi = np.array(snap.geofence.min), np.array(snap.geofence.max)
            size = hi - lo
            self.fence.dimensions = (float(size[0]), float(size[1]), float(size[2]))
            self.fence.position = (lo + hi) / 2.0
            self.recovery.position = (snap.recovery[0], snap.recovery[1], 0.005)
            self._draw_terrain(snap.terrain)
            if snap.roofs != self._roofs:
                self._roofs = snap.roofs
                self._draw_roofs(snap.roofs)

    def _draw_roofs(self, roofs: tuple[RoofOutline, ...]) -> None:
        """The world's roofs as wire prisms with their names: what the station was told, no leaks."""
        segments = roof_segments(roofs)
        if segments is not None:
            self._scene.add_line_segments("/world/roofs", segments, ROOF_COLOUR, thickness=2.0,
                                          thickness_units="screen")
        for i, roof in enumerate(roofs):
            x, y = np.mean(np.array(roof.corners), axis=0)
            self._scene.add_label(f"/world/roofs/{i}", roof.name or f"roof {i + 1}",
                                  position=(float(x), float(y), roof.height_m + 0.05))

    def _draw_terrain(self, boxes: tuple[TerrainBox, ...]) -> None:
        while len(self._boxes) > len(boxes):
            self._boxes.pop().remove()
        for i, box in enumerate(boxes):
            lo, hi = np.array(box.min), np.array(box.max)
            size = np.maximum(hi - lo, 0.005)  # (a flat patch on the floor still shows)
            dims = (float(size[0]), float(size[1]), float(size[2]))
            colour = _temperature_colour(box.temp_c)
            if i == len(self._boxes):
                self._boxes.append(self._scene.add_box(f"/world/terrain/{i}", colour, dims, position=(lo + hi) / 2.0))
            else:
                self._boxes[i].dimensions, self._boxes[i].color = dims, colour
                self._boxes[i].position = (lo + hi) / 2.0
