"""What the AI-deck's front camera (Himax HM01B0, greyscale) sees from the vehicle's pose: the
room's floor, walls and ceiling, the world's boxes and roofs, and the people walking in it,
through a pinhole model with the lens's fall-off, blur and the sensor's noise.

The field of view is Bitcraze's figure for the AI-deck's camera module (protocols.cpx.HM01B0_FOV_DEG).
The camera looks along the vehicle's heading, level (the board hangs level under the balloon).

The background is ray cast per pixel (numpy); people and boxes' edges come from the same pinhole
projection. Each person is drawn as their limbs (OpenCV's anti-aliased thick lines, capsules) and
torso (the convex hull of its box), in their clothes' brightness, and kept only where nearer than
what is behind; the renderer also says where each person is in the picture (`Seen`), the ideal
detector a campaign compares a real one with.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from numba import njit

from firmware_bridge.people import Figure, Limb, Person, figure
from firmware_bridge.terrain import Box
from protocols.cpx import HM01B0_FOV_DEG
from protocols.world import World

NEAR_M = 0.15  # nothing nearer than this is drawn (it would fill the lens)
FLOOR_TILE_M = 0.6
SHIFT = 4  # cv2's sub-pixel drawing: fractional bits
SUBPIXEL = 1 << SHIFT
BODY_DEPTH_M = 0.25  # what is nearer than a person's feet by less than this does not hide them


@dataclass(frozen=True)
class FrontCameraParams:
    width_px: int = 324
    height_px: int = 324
    hfov_deg: float = HM01B0_FOV_DEG  # Bitcraze, AI-deck camera module datasheet (HM01B0-MNA / -ANA)
    rate_hz: float = 15.0
    read_noise_dn: float = 2.5
    shot_noise: float = 0.015  # the noise's variance per DN of signal
    blur_sigma_px: float = 0.7
    vignetting: float = 0.35  # the corner's loss of light, as a fraction
    gain: float = 1.0  # the scene's light (a dim room < 1)

    @property
    def focal_px(self) -> float:
        return self.width_px / 2.0 / math.tan(math.radians(self.hfov_deg) / 2.0)


@dataclass(frozen=True)
class Seen:
    """A person in the picture: the box of what of them shows (x0, y0, x1, y1 in pixels), how much
    of their figure shows, and how far they are along the camera's axis."""

    person_id: int
    box: tuple[float, float, float, float]
    visible_fraction: float
    distance_m: float


class FrontCamera:
    """Renders frames from poses. One per vehicle; its noise comes from its own generator."""

    def __init__(self, params: FrontCameraParams | None = None, world: World | None = None,
                 rng: np.random.Generator | None = None) -> None:
        self.p = params or FrontCameraParams()
        self.world = world or World()
        self.rng = rng or np.random.default_rng(0)
        w, h, f = self.p.width_px, self.p.height_px, self.p.focal_px
        jj, ii = np.meshgrid(np.arange(w, dtype=np.float32) + 0.5, np.arange(h, dtype=np.float32) + 0.5)
        self._right = ((jj - w / 2.0) / f).ravel()  # each pixel's ray: ahead 1, right, up
        self._up = (-(ii - h / 2.0) / f).ravel()
        r2 = ((jj - w / 2.0) ** 2 + (ii - h / 2.0) ** 2) / ((w / 2.0) ** 2 + (h / 2.0) ** 2)
        self._light = (1.0 - self.p.vignetting * r2).astype(np.float32)

    def render(self, pos: Sequence[float], psi: float, t: float, people: Sequence[Person] = (),
               boxes: Sequence[Box] = (), light: float = 1.0) -> tuple[np.ndarray, list[Seen]]:
        """The frame (uint8, height x width) from the camera at `pos` facing `psi`, at time t, the
        room's light `light` times the camera's own gain (a lamp dimmed, a cloud: < 1)."""
        c = np.asarray(pos, dtype=np.float32)
        fwd = np.array([math.cos(psi), math.sin(psi), 0.0], dtype=np.float32)
        right = np.array([math.sin(psi), -math.cos(psi), 0.0], dtype=np.float32)
        dx = fwd[0] + self._right * right[0]
        dy = fwd[1] + self._right * right[1]
        dz = self._up
        shade, depth = self._room(c, dx, dy, dz)
        for box in boxes:
            if box.there(t) and box.top_m > 0.02:
                self._box(box, c, dx, dy, dz, shade, depth)
        img = shade.reshape(self.p.height_px, self.p.width_px)
        along = depth.reshape(img.shape)  # (a ray's t is its distance along the axis: ahead is 1)
        seen = self._people(img, along, c, fwd, right, people, t)
        return self._sensor(img, light), seen

    # --- the room -----------------------------------------------------------------------------
    def _room(self, c: np.ndarray, dx: np.ndarray, dy: np.ndarray,
              dz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        walls = self.world.walls
        shade, depth = np.empty_like(dz), np.empty_like(dz)
        _room_rays(c, dx, dy, dz, (*walls.min, *walls.max, walls.height_m), FLOOR_TILE_M, shade, depth)
        return shade, depth

    def _box(self, box: Box, c: np.ndarray, dx: np.ndarray, dy: np.ndarray, dz: np.ndarray,
             shade: np.ndarray, depth: np.ndarray) -> None:
        """A box (its axis-aligned bounds) drawn where it is nearer than what is there, each face
        lit by its orientation."""
        lo = np.array([box.x_min, box.y_min, 0.0], dtype=np.float32)
        hi = np.array([box.x_max, box.y_max, box.top_m], dtype=np.float32)
        tone = 0.55 if box.temp_c is None else float(np.clip(0.35 + (box.temp_c - 10.0) / 60.0, 0.2, 0.8))
        lit = np.array([tone * 0.85, tone * 0.7, tone * 1.15], dtype=np.float32)  # (faces across x, y, z)
        _box_rays(lo, hi, c, dx, dy, dz, lit, shade, depth)

    # --- people ---------------------------------------------------------------------------------
    def _people(self, img: np.ndarray, along: np.ndarray, c: np.ndarray, fwd: np.ndarray, right: np.ndarray,
                people: Sequence[Person], t: float) -> list[Seen]:
        """The people drawn far to near; each one's Seen for the pixels no nearer person covers."""
        figures = [figure(p, t) for p in people]
        ahead = [float((f.position - c) @ fwd) for f in figures]
        drawn: list[tuple[Figure, float, tuple[np.ndarray, int, int], int]] = []
        for fig, dist in sorted(zip(figures, ahead, strict=True), key=lambda fa: -fa[1]):  # far to near
            if dist > NEAR_M:
                shown = self._draw(img, along, fig, dist, c, fwd, right)
                if shown is not None:
                    drawn.append((fig, dist, *shown))
        seen = []
        for k, (fig, dist, (shows, r0, c0), total) in enumerate(drawn):
            shows = shows.copy()
            for _, _, nearer, _ in drawn[k + 1:]:
                _hide_behind(shows, (r0, c0), nearer)
            rows, cols = np.nonzero(shows)
            if rows.size:
                box = (float(c0 + cols.min()), float(r0 + rows.min()), float(c0 + cols.max() + 1),
                       float(r0 + rows.max() + 1))
                seen.append(Seen(fig.person.person_id, box, rows.size / total, dist))
        return sorted(seen, key=lambda s: s.person_id)

    def _project(self, pts: np.ndarray, c: np.ndarray, fwd: np.ndarray,
                 right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rel = pts - c
        ahead = rel @ fwd
        f = self.p.focal_px
        u = self.p.width_px / 2.0 + f * (rel @ right) / np.maximum(ahead, NEAR_M)
        v = self.p.height_px / 2.0 - f * rel[..., 2] / np.maximum(ahead, NEAR_M)
        return np.stack([u, v], axis=-1), ahead

    def _draw(self, img: np.ndarray, along: np.ndarray, fig: Figure, dist: float, c: np.ndarray,
              fwd: np.ndarray, right: np.ndarray) -> tuple[tuple[np.ndarray, int, int], int] | None:
        """One person onto `img` where nearer than what is there: the pixels where they show (a
        window of the frame, and its top row and left column) and the count of their figure's, or
        None if nothing of them shows. (Windows, not whole frames: a person is a small part of a
        frame, and each whole-frame pass cost as much as drawing them.)"""
        h, w = img.shape
        layer = np.zeros((h, w), dtype=np.float32)
        mask = np.zeros((h, w), dtype=np.uint8)
        parts: list[tuple[float, Limb | np.ndarray]] = [
            (float((0.5 * (limb.a + limb.b) - c) @ fwd), limb) for limb in fig.limbs]
        parts += [(float((block.mean(axis=0) - c) @ fwd), block) for block in fig.torso]
        for _, part in sorted(parts, key=lambda p: -p[0]):  # far to near
            if isinstance(part, Limb):
                self._limb(layer, mask, part, c, fwd, right)
            else:
                self._block(layer, mask, fig.person, part, c, fwd, right)
        x, y, bw, bh = cv2.boundingRect(mask)  # (of its nonzero pixels)
        inside = mask[y:y + bh, x:x + bw] > 0
        total = int(inside.sum())
        if total == 0:
            return None
        # (the floor they stand on does not hide their feet)
        shows = inside & (along[y:y + bh, x:x + bw] > dist - BODY_DEPTH_M)
        rows, cols = np.nonzero(shows)
        if rows.size == 0:
            return None
        r0, r1, c0, c1 = y + rows.min(), y + rows.max() + 1, x + cols.min(), x + cols.max() + 1
        lit = self._volume(layer[r0:r1, c0:c1], mask[r0:r1, c0:c1], dist)
        window = shows[r0 - y:r1 - y, c0 - x:c1 - x]
        img[r0:r1, c0:c1][window] = lit[window]
        return (shows, y, x), total

    def _limb(self, layer: np.ndarray, mask: np.ndarray, limb: Limb, c: np.ndarray, fwd: np.ndarray,
              right: np.ndarray) -> None:
        uv, ahead = self._project(np.stack([limb.a, limb.b]), c, fwd, right)
        if ahead.min() < NEAR_M:
            return
        width_px = max(1, round(self.p.focal_px * limb.width_m / float(ahead.mean())))
        a, b = (np.round(uv * SUBPIXEL).astype(np.int64)).tolist()
        cv2.line(layer, a, b, limb.shade, width_px, cv2.LINE_AA, SHIFT)
        cv2.line(mask, a, b, 255, width_px, cv2.LINE_8, SHIFT)

    def _block(self, layer: np.ndarray, mask: np.ndarray, person: Person, corners: np.ndarray, c: np.ndarray,
               fwd: np.ndarray, right: np.ndarray) -> None:
        """A convex part of the torso, in the shirt's brightness (and its stripes)."""
        uv, ahead = self._project(corners, c, fwd, right)
        if ahead.min() < NEAR_M:
            return
        hull = cv2.convexHull(np.round(uv * SUBPIXEL).astype(np.int32))
        cv2.fillConvexPoly(layer, hull, person.shirt, cv2.LINE_AA, SHIFT)
        cv2.fillConvexPoly(mask, hull, 255, cv2.LINE_8, SHIFT)
        if person.stripes:
            part = np.zeros_like(mask)
            cv2.fillConvexPoly(part, hull, 255, cv2.LINE_8, SHIFT)
            rows = np.arange(mask.shape[0], dtype=np.float32)[:, None]
            top, bottom = float(uv[:, 1].min()), float(uv[:, 1].max())
            band = np.floor((rows - top) / max(1.0, (bottom - top) / (2 * person.stripes + 1))) % 2 == 1
            layer[(part > 0) & band] = person.shirt * 0.45

    def _volume(self, layer: np.ndarray, mask: np.ndarray, dist: float) -> np.ndarray:
        """A body's light: its edges darker than its middle (round limbs lit from the front), its top
        lighter than its feet (light from the ceiling)."""
        sigma = max(0.8, self.p.focal_px * 0.025 / dist)
        inner = cv2.GaussianBlur(mask.astype(np.float32) / 255.0, (0, 0), sigma)
        top_down = np.linspace(1.08, 0.88, layer.shape[0], dtype=np.float32)[:, None]
        return layer * (0.62 + 0.38 * np.clip(2.0 * inner - 0.6, 0.0, 1.0)) * top_down

    # --- the sensor -----------------------------------------------------------------------------
    def _sensor(self, img: np.ndarray, light: float = 1.0) -> np.ndarray:
        """The lens's blur and fall-off, the sensor's noise, and its 8 bits."""
        p = self.p
        blurred = cv2.GaussianBlur(img, (0, 0), p.blur_sigma_px)
        noise = self.rng.standard_normal(img.shape, dtype=np.float32)
        out = np.empty(img.shape, dtype=np.uint8)
        _expose(blurred.ravel(), np.float32(255.0 * p.gain * light), self._light.ravel(),
                np.float32(p.read_noise_dn ** 2), np.float32(p.shot_noise), noise.ravel(), out.ravel())
        return out


def _hide_behind(shows: np.ndarray, at: tuple[int, int], nearer: tuple[np.ndarray, int, int]) -> None:
    """`shows` (a window of the frame whose top left is `at`) cleared where the nearer person's
    window shows them."""
    mask, r1, c1 = nearer
    r0, c0 = at
    top, left = max(r0, r1), max(c0, c1)
    bottom, end = min(r0 + shows.shape[0], r1 + mask.shape[0]), min(c0 + shows.shape[1], c1 + mask.shape[1])
    if top < bottom and left < end:
        shows[top - r0:bottom - r0, left - c0:end - c0] &= ~mask[top - r1:bottom - r1, left - c1:end - c1]


@njit(cache=True)
def _room_rays(c: np.ndarray, dx: np.ndarray, dy: np.ndarray, dz: np.ndarray,
               walls: tuple[float, float, float, float, float], tile_m: float, shade: np.ndarray,
               depth: np.ndarray) -> None:
    """Each ray's distance along the axis to the room (floor, ceiling or wall: `walls` is x_min,
    y_min, x_max, y_max, height) and the shade there: the floor's tiles and grout, the walls'
    panels and their skirting, the ceiling. Compiled: a frame's 105 000 rays through numpy's
    whole-array passes took 7 ms, most of a frame's rendering. float32 throughout, as the frame."""
    f32 = np.float32
    big = f32(1e6)
    cx, cy, cz = c[0], c[1], c[2]
    x_lo, y_lo, x_hi, y_hi = f32(walls[0]) - cx, f32(walls[1]) - cy, f32(walls[2]) - cx, f32(walls[3]) - cy
    up, tile, grout_w, skirting_m = f32(walls[4]) - cz, f32(tile_m), f32(0.02), f32(0.1)
    for i in range(dz.size):
        ex, ey, ez = dx[i], dy[i], dz[i]
        t_floor = -cz / ez if ez < 0 else big
        t_ceiling = up / ez if ez > 0 else big
        tx = x_hi / ex if ex > 0 else (x_lo / ex if ex < 0 else big)
        ty = y_hi / ey if ey > 0 else (y_lo / ey if ey < 0 else big)
        d = min(min(t_floor, t_ceiling), min(tx, ty))
        x, y, z = cx + d * ex, cy + d * ey, cz + d * ez
        if d == t_floor:
            xt, yt = x / tile, y / tile
            tiles = (np.floor(xt) + np.floor(yt)) % f32(2)
            grout = abs(xt - np.round(xt)) < grout_w or abs(yt - np.round(yt)) < grout_w
            value = np.float64(f32(0.42) + f32(0.06) * tiles) - 0.12 * grout
        elif d == t_ceiling:
            value = np.float64(f32(0.82))
        else:
            along = y if tx < ty else x
            value = np.float64(f32(0.66) + f32(0.04) * (np.floor(along / f32(1.2)) % f32(2))) - 0.3 * (z < skirting_m)
        shade[i] = f32(value)  # (the sums in float64 where they mix a float32 with a Python one, as numpy's were)
        depth[i] = d


@njit(cache=True)
def _box_rays(lo: np.ndarray, hi: np.ndarray, c: np.ndarray, dx: np.ndarray, dy: np.ndarray, dz: np.ndarray,
              lit: np.ndarray, shade: np.ndarray, depth: np.ndarray) -> None:
    """Each ray's entry into an axis-aligned box (`lo`, `hi`: its corners) by the slabs' method,
    drawn (`lit` by the face it enters through) where nearer than what is there. Compiled, as the
    room's rays: numpy's whole-array passes took 5 ms a box. float32, as the frame; a ray along a
    face's plane enters it from the start or never."""
    f32 = np.float32
    inf = f32(np.inf)
    for i in range(dz.size):
        near, far, face = f32(0.0), inf, 0
        for axis in range(3):
            d = dx[i] if axis == 0 else (dy[i] if axis == 1 else dz[i])
            if d == 0:
                t_in = -inf if lo[axis] <= c[axis] <= hi[axis] else inf
                t_out = inf
            else:
                t0, t1 = (lo[axis] - c[axis]) / d, (hi[axis] - c[axis]) / d
                t_in, t_out = min(t0, t1), max(t0, t1)
            if t_in > near:
                face = axis
            near, far = max(near, t_in), min(far, t_out)
        if near < far and np.float64(near) > NEAR_M and near < depth[i]:  # (NEAR_M in float64, as numpy's was)
            shade[i] = lit[face]
            depth[i] = near


@njit(cache=True)
def _expose(blurred: np.ndarray, gain: np.float32, fall_off: np.ndarray, read_var: np.float32, shot: np.float32,
            noise: np.ndarray, out: np.ndarray) -> None:
    """The sensor's reading of each pixel's light: its signal through the gain and the lens's
    fall-off, its read and shot noise from `noise` (standard normal draws), clipped to 8 bits.
    Compiled: five whole-frame numpy passes took 1 ms a frame. float32 throughout."""
    for i in range(out.size):
        dn = blurred[i] * gain * fall_off[i]
        dn = dn + np.sqrt(read_var + shot * max(dn, np.float32(0.0))) * noise[i]
        out[i] = np.uint8(min(max(dn, np.float32(0.0)), np.float32(255.0)))
