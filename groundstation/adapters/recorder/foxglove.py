"""The flight in Foxglove's well-known messages (foxglove-sdk's typed ones, protobuf-encoded with
their standard schema names), beside our own JSON topics, so that Foxglove and Lichtblick show it
with no set-up:

- `/tf` (`foxglove.FrameTransform`): room -> beavis, the estimated pose;
- `/scene` (`foxglove.SceneUpdate`, 2 Hz): the balloon and the body (locked to `beavis`), the
  trail of the last 60 s, and the mission's waypoints, path, geofence and recovery point;
- `/camera/thermal/image` (`foxglove.RawImage`, rgb8): the thermal frame colour-mapped (the raw
  temperatures stay on `/camera/thermal`);
- `/log` (`foxglove.Log`): the session's events and the station's log lines (`/station/log`);
- `/survey/thermal_map` and `/survey/height_map` (`foxglove.Grid`, one float32 field each,
  `temperature` in C or `height` in m, NaN where nothing was seen): the live survey's maps;
- `/camera/front` (`foxglove.CompressedImage`: the deck's JPEG as it came, a raw stream's frames
  as PNG, so that the topic keeps one schema) at the recorded rate (`camera_fps`; None: every
  frame), and
  `/camera/front/detections` (`foxglove.ImageAnnotations`, stamped with its frame's time so that
  Foxglove's image panel lays them on it): the detector's boxes thin, the tracks thick, the
  target's red with its id.

Written for the recorder; the live Foxglove bridge shows the same."""

from __future__ import annotations

import json
import math
from collections import deque
from typing import Any

import cv2
import foxglove.messages as fm
import numpy as np

from groundstation.core.bus import Interval
from groundstation.core.config import BALLOON_DIAMETER_M
from groundstation.core.thermal import thermal_rgb
from protocols.json_types import JsonObject
from protocols.messages import (
    Detections,
    FlightState,
    FrontFrame,
    LogLine,
    Message,
    SessionEvent,
    SurveyGrid,
    ThermalFrame,
)
from protocols.states import Severity

TF, SCENE, THERMAL_IMAGE, LOG = "/tf", "/scene", "/camera/thermal/image", "/log"
FRONT_IMAGE, FRONT_ANNOTATIONS = "/camera/front", "/camera/front/detections"
CAMERA_FPS = 5.0  # the front camera's frames recorded per second, unless the user says otherwise
SURVEY_LAYERS = {"thermal": ("/survey/thermal_map", "temperature"), "height": ("/survey/height_map", "height")}
WORLD, VEHICLE = "room", "beavis"
SCENE_HZ = 2.0
TRAIL_S, TRAIL_HZ = 60.0, 5.0
LEVELS = {"DEBUG": fm.LogLevel.Debug, "INFO": fm.LogLevel.Info, "WARNING": fm.LogLevel.Warning,
          "ERROR": fm.LogLevel.Error, "CRITICAL": fm.LogLevel.Fatal}

Shown = tuple[str, Any]  # (topic, a foxglove-sdk message: Any, as the SDK's classes share no declared base)


def _stamp(wall_ns: int) -> fm.Timestamp:
    return fm.Timestamp(sec=wall_ns // 1_000_000_000, nsec=wall_ns % 1_000_000_000)


def _yaw(yaw: float) -> fm.Quaternion:
    return fm.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> fm.Pose:
    return fm.Pose(position=fm.Vector3(x=x, y=y, z=z), orientation=_yaw(0.0))


def _colour(r: float, g: float, b: float, a: float = 1.0) -> fm.Color:
    return fm.Color(r=r, g=g, b=b, a=a)


def _points(points: Any) -> list[fm.Point3]:
    return [fm.Point3(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points]


def _box_edges(lo: list[float], hi: list[float]) -> list[fm.Point3]:
    """The twelve edges of an axis-aligned box, as a line list."""
    corners = [(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    edges = [(a, b) for i, a in enumerate(corners) for b in corners[i + 1:]
             if sum(u != v for u, v in zip(a, b, strict=True)) == 1]
    return _points([p for edge in edges for p in edge])


class FoxgloveView:
    """Turns bus messages into Foxglove messages; keeps what a scene needs (the trail, the mission)."""

    def __init__(self, balloon_diameter_m: float = BALLOON_DIAMETER_M, camera_fps: float | None = CAMERA_FPS,
                 frames: str = "") -> None:
        """`frames`: a fleet's vehicle id, the prefix of its own frames (`b2/beavis`), so that every
        vehicle's pose stands in one room."""
        self.balloon_m = balloon_diameter_m
        self._frame = {name: f"{frames}/{name}" if frames else name for name in (VEHICLE, "thermal", "front_camera")}
        self._camera_every = None if camera_fps is None else Interval(1.0 / camera_fps)
        self._trail: deque[tuple[float, float, float]] = deque(maxlen=int(TRAIL_S * TRAIL_HZ))
        self._trail_every = Interval(1.0 / TRAIL_HZ)
        self._scene_every = Interval(1.0 / SCENE_HZ)
        self._mission: JsonObject | None = None

    def set_mission(self, mission_json: str) -> None:
        self._mission = json.loads(mission_json)

    def convert(self, msg: Message, wall_ns: int) -> list[Shown]:
        """`msg`'s Foxglove views."""
        if isinstance(msg, FlightState):
            return self._flight_state(msg, wall_ns)
        if isinstance(msg, ThermalFrame):
            rgb = thermal_rgb(msg)
            return [(THERMAL_IMAGE, fm.RawImage(timestamp=_stamp(wall_ns), frame_id=self._frame["thermal"],
                                                width=msg.width, height=msg.height, encoding="rgb8",
                                                step=3 * msg.width, data=rgb.tobytes()))]
        if isinstance(msg, SurveyGrid) and msg.layer in SURVEY_LAYERS:
            topic, field = SURVEY_LAYERS[msg.layer]
            return [(topic, fm.Grid(
                timestamp=_stamp(wall_ns), frame_id=WORLD, pose=_pose(msg.x0, msg.y0), column_count=msg.width,
                cell_size=fm.Vector2(x=msg.cell_m, y=msg.cell_m), row_stride=4 * msg.width, cell_stride=4,
                fields=[fm.PackedElementField(name=field, offset=0, type=fm.PackedElementFieldNumericType.Float32)],
                data=np.asarray(msg.values, dtype="<f4").tobytes()))]
        if isinstance(msg, FrontFrame):
            return self._front(msg, wall_ns)
        if isinstance(msg, Detections):
            return [(FRONT_ANNOTATIONS, image_annotations(msg, wall_ns - (msg.t_ns - msg.frame_t_ns)))]
        if isinstance(msg, LogLine):
            return [(LOG, fm.Log(timestamp=_stamp(wall_ns), level=LEVELS.get(msg.level, fm.LogLevel.Info),
                                 message=msg.message, name=f"{msg.process}.{msg.name}", file="", line=0))]
        if isinstance(msg, SessionEvent):
            levels = {Severity.ALARM: fm.LogLevel.Error, Severity.WARNING: fm.LogLevel.Warning}
            level = levels.get(msg.severity, fm.LogLevel.Info)
            text = msg.reason if msg.from_state == msg.to_state else f"{msg.from_state} -> {msg.to_state}: {msg.reason}"
            return [(LOG, fm.Log(timestamp=_stamp(wall_ns), level=level, message=text, name=f"session.{msg.kind}",
                                 file="", line=0))]
        return []

    def _front(self, frame: FrontFrame, wall_ns: int) -> list[Shown]:
        if self._camera_every is not None and not self._camera_every.due(frame.t_ns):
            return []
        data, fmt = frame.data, "jpeg"
        if frame.format == "raw":
            pixels = np.frombuffer(frame.data, np.uint8).reshape(frame.height, frame.width)
            data, fmt = cv2.imencode(".png", pixels)[1].tobytes(), "png"
        return [(FRONT_IMAGE, fm.CompressedImage(timestamp=_stamp(wall_ns), frame_id=self._frame["front_camera"],
                                                 data=data, format=fmt))]

    def _flight_state(self, fs: FlightState, wall_ns: int) -> list[Shown]:
        out: list[Shown] = [(TF, fm.FrameTransform(
            timestamp=_stamp(wall_ns), parent_frame_id=WORLD, child_frame_id=self._frame[VEHICLE],
            translation=fm.Vector3(x=fs.x, y=fs.y, z=fs.z), rotation=_yaw(fs.yaw)))]
        if self._trail_every.due(fs.t_ns):
            self._trail.append((fs.x, fs.y, fs.z))
        if self._scene_every.due(fs.t_ns):
            out.append((SCENE, fm.SceneUpdate(entities=self._entities(_stamp(wall_ns)))))
        return out

    def _entities(self, t: fm.Timestamp) -> list[fm.SceneEntity]:
        r = self.balloon_m / 2.0
        vehicle = fm.SceneEntity(
            timestamp=t, frame_id=self._frame[VEHICLE], id="vehicle", frame_locked=True,
            spheres=[fm.SpherePrimitive(pose=_pose(z=0.12 + r), size=fm.Vector3(x=2 * r, y=2 * r, z=2 * r),
                                        color=_colour(0.6, 0.75, 0.92, 0.8))],
            cubes=[fm.CubePrimitive(pose=_pose(), size=fm.Vector3(x=0.09, y=0.09, z=0.03),
                                    color=_colour(0.2, 0.2, 0.24))])
        entities = [vehicle]
        if len(self._trail) >= 2:
            entities.append(fm.SceneEntity(timestamp=t, frame_id=WORLD, id="trail", lines=[fm.LinePrimitive(
                type=fm.LinePrimitiveLineType.LineStrip, pose=_pose(), thickness=0.015, scale_invariant=False,
                points=_points(self._trail), color=_colour(0.27, 0.27, 0.9))]))
        if self._mission is not None:
            entities.append(self._plan(t, self._mission))
        return entities

    @staticmethod
    def _plan(t: fm.Timestamp, mission: JsonObject) -> fm.SceneEntity:
        wps = [(w["x"], w["y"], w["z"]) for w in mission.get("waypoints", [])]
        fence = mission["geofence"]
        rec = mission["recovery"]
        ball = fm.Vector3(x=0.14, y=0.14, z=0.14)
        return fm.SceneEntity(
            timestamp=t, frame_id=WORLD, id="mission",
            spheres=[*(fm.SpherePrimitive(pose=_pose(*w), size=ball, color=_colour(0.16, 0.43, 0.9)) for w in wps),
                     fm.SpherePrimitive(pose=_pose(rec[0], rec[1], 0.0), size=fm.Vector3(x=0.3, y=0.3, z=0.02),
                                        color=_colour(0.24, 0.7, 0.35))],
            lines=[fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineStrip, pose=_pose(), thickness=0.01,
                                    scale_invariant=False, points=_points(wps), color=_colour(0.16, 0.43, 0.9)),
                   fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineList, pose=_pose(), thickness=0.01,
                                    scale_invariant=False, points=_box_edges(fence["min"], fence["max"]),
                                    color=_colour(0.24, 0.47, 0.86))])


def image_annotations(d: Detections, frame_wall_ns: int) -> fm.ImageAnnotations:
    """One frame's boxes as Foxglove draws them over the image: the detector's thin and grey, the
    tracks thick and green, the target's red, each track labelled with its id."""
    t = _stamp(frame_wall_ns)
    points, texts = [], []

    def box(x0: float, y0: float, x1: float, y1: float, colour: fm.Color, width: float) -> fm.PointsAnnotation:
        corners = [fm.Point2(x=x0, y=y0), fm.Point2(x=x1, y=y0), fm.Point2(x=x1, y=y1), fm.Point2(x=x0, y=y1)]
        return fm.PointsAnnotation(timestamp=t, type=fm.PointsAnnotationType.LineLoop, points=corners,
                                   outline_color=colour, thickness=width)

    for x0, y0, x1, y1 in zip(d.det_x0, d.det_y0, d.det_x1, d.det_y1, strict=True):
        points.append(box(x0, y0, x1, y1, _colour(0.8, 0.8, 0.8, 0.8), 1.0))
    for tid, x0, y0, x1, y1 in zip(d.track_id, d.track_x0, d.track_y0, d.track_x1, d.track_y1, strict=True):
        colour = _colour(1.0, 0.2, 0.2) if tid == d.target_id else _colour(0.2, 0.9, 0.3)
        points.append(box(x0, y0, x1, y1, colour, 3.0 if tid == d.target_id else 2.0))
        label = f"person {tid}" + (" (target)" if tid == d.target_id else "")
        texts.append(fm.TextAnnotation(timestamp=t, position=fm.Point2(x=x0, y=max(0.0, y0 - 2.0)), text=label,
                                       font_size=12.0, text_color=colour, background_color=_colour(0, 0, 0, 0.6)))
    return fm.ImageAnnotations(points=points, texts=texts)
