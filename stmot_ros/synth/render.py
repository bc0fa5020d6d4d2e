"""OpenCV renderer: sky, textured ground and road, then objects far to near (painter's algorithm).

Every frame produces a label image (uint16, H x W): 0 for background, the ground-truth id where an object is
the nearest thing, :data:`PROP_LABEL` where scenery is. The same drawing order and masks give the label image
whether or not colour is drawn, so visibility (the unoccluded fraction of an object, :meth:`Renderer.render`)
and therefore the simulated detections do not depend on ``draw_images``.

Ground: the base_link ground coordinates of every pixel below the horizon are fixed for a fixed camera and
are computed once (:func:`stmot_ros.core.calibration.ground_points`); per frame they are moved into the world
with the ego pose and sample a periodic grey texture (``cv2.remap``, wrapping), at a mip level chosen per band
of rows by the on-ground pixel footprint. Road zones (asphalt, sidewalk, kerb, markings) are convex quads
filled into a zone image; the zone colour times the texture grey gives the ground colour. The sky is a
360-degree panorama shifted with the yaw.

Pixel conventions: inputs are in continuous pixel coordinates (pixel (i, j) spans [i, i + 1) x [j, j + 1));
OpenCV drawing takes pixel-centre integers, hence the -0.5 shifts (with 4 fractional bits for polygons).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from stmot_ros.core.calibration import CameraModel, ground_points
from stmot_ros.synth.projection import Face, plane_homography, polygon_area
from stmot_ros.synth.textures import GROUND_SIZE, GROUND_TEXEL

PROP_LABEL = 65535
ZONE_GRASS, ZONE_ASPHALT, ZONE_SIDEWALK, ZONE_MARKING, ZONE_KERB = 0, 1, 2, 3, 4
_ZONE_BGR = {ZONE_GRASS: (60, 120, 95), ZONE_ASPHALT: (92, 90, 88), ZONE_SIDEWALK: (150, 158, 165),
             ZONE_MARKING: (225, 228, 230), ZONE_KERB: (185, 188, 190)}
_HAZE = (200, 200, 195)
_SHIFT = 4
_ONE = 1 << _SHIFT
MAX_GROUND_DISTANCE = 600.0  # m; rows seeing the ground farther than this are haze
Quads = tuple[np.ndarray, np.ndarray]  # zone ids (n,), convex polygons (n, k, 2) (repeat a vertex to pad)


@dataclass(eq=False)
class Sprite:
    """A billboard: continuous box (u0, v0, u1, v1) px, mip levels of (bgr, alpha) and the alpha coverage of
    the sprite (fraction of the box it fills)."""

    box: np.ndarray
    levels: list[tuple[np.ndarray, np.ndarray]]
    coverage: float


@dataclass(eq=False)
class Drawable:
    """One thing to paint: ``label`` (gt id or PROP_LABEL), ``dist`` (m ahead of the camera, horizontally,
    of the object's reference point; larger is drawn first), and either a ``sprite`` or ``faces`` (each a
    Face with its texture mip levels, or None, and the level-0 texture size)."""

    label: int
    dist: float
    sprite: Sprite | None = None
    faces: list[tuple[Face, list[np.ndarray] | None, tuple[int, int]]] = field(default_factory=list)

    def area(self) -> float:
        """Unoccluded, unclipped area in px^2 (the denominator of the visibility)."""
        if self.sprite is not None:
            b = self.sprite.box
            return float((b[2] - b[0]) * (b[3] - b[1]) * self.sprite.coverage)
        return sum(polygon_area(f.outline) for f, _, _ in self.faces)


class Renderer:
    """Draws frames for one camera; ``sky`` is a (rows >= horizon, 2*pi*fx columns) panorama, ``ground`` the
    mip levels of the grey ground texture. ``draw_images=False`` draws only the label image."""

    def __init__(self, cam: CameraModel, sky: np.ndarray | None, ground: list[np.ndarray] | None,
                 draw_images: bool = True) -> None:
        self.cam = cam
        self.w, self.h = cam.width, cam.height
        self.draw_images = draw_images
        self.k = np.array([[cam.fx, 0.0, cam.cx], [0.0, cam.fy, cam.cy], [0.0, 0.0, 1.0]])
        self.sky = sky
        self.ground = ground
        self.horizon = cam.horizon_row
        cols = np.arange(self.w) + 0.5
        self.sky_rows = int(min(self.h, max(0, math.ceil(self.horizon))))
        self.sky_az = np.arctan((cam.cx - cols) / cam.fx)
        rows = np.arange(self.h) + 0.5
        centre = ground_points(rows, np.full(self.h, cam.cx), cam)
        dist = np.hypot(centre[:, 0], centre[:, 1])
        ok = np.isfinite(dist) & (dist <= MAX_GROUND_DISTANCE)
        self.g0 = int(np.argmax(ok)) if ok.any() else self.h
        gr = rows[self.g0:]
        g = ground_points(gr[:, None], cols[None, :], cam)
        self.gx = g[..., 0].astype(np.float32)
        self.gy = g[..., 1].astype(np.float32)
        # mip level per row from the geometric mean of the along- and across-track footprints
        d = dist[self.g0:]
        foot = np.sqrt(d * d / (cam.mount_height * cam.fy) * d / cam.fx)
        levels = len(ground) - 1 if ground else 0
        lvl = np.clip(np.floor(np.log2(np.maximum(foot / GROUND_TEXEL, 1.0))), 0, levels).astype(int)
        self.bands = []
        start = 0
        for i in range(1, len(lvl) + 1):
            if i == len(lvl) or lvl[i] != lvl[start]:
                self.bands.append((start, i, int(lvl[start])))
                start = i
        lut = np.zeros((256, 1, 3), np.uint8)
        lut[:] = _HAZE
        for z, c in _ZONE_BGR.items():
            lut[z, 0] = c
        self.lut = lut

    # ------------------------------------------------------------------ background
    def _background(self, pose: tuple[float, float, float], quads: Quads) -> np.ndarray:
        img = np.empty((self.h, self.w, 3), np.uint8)
        x, y, yaw = pose
        if self.sky is not None and self.sky_rows:
            period = self.sky.shape[1]
            idx = np.floor((yaw + self.sky_az) / (2 * math.pi) * period).astype(np.int64) % period
            img[:self.sky_rows] = np.take(self.sky[:self.sky_rows], idx, axis=1)
        img[self.sky_rows:self.g0] = _HAZE
        if self.g0 >= self.h:
            return img
        zone = np.zeros((self.h - self.g0, self.w), np.uint8)
        off = np.array([0.5, 0.5 + self.g0])
        zones, polys = quads
        pts = np.round((polys - off) * _ONE).astype(np.int32)
        for z, p in zip(zones.tolist(), pts):
            cv2.fillConvexPoly(zone, p, z, cv2.LINE_8, _SHIFT)
        grey = np.empty(zone.shape, np.uint8)
        c, s = math.cos(yaw), math.sin(yaw)
        assert self.ground is not None
        for r0, r1, lvl in self.bands:
            tex = self.ground[lvl]
            texel = GROUND_TEXEL * (1 << lvl)
            period = GROUND_SIZE * GROUND_TEXEL
            ox, oy = x - period * math.floor(x / period), y - period * math.floor(y / period)
            gx, gy = self.gx[r0:r1], self.gy[r0:r1]
            mx = cv2.addWeighted(gx, c / texel, gy, -s / texel, ox / texel - 0.5)
            my = cv2.addWeighted(gx, s / texel, gy, c / texel, oy / texel - 0.5)
            grey[r0:r1] = cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
        colour = cv2.LUT(cv2.merge([zone, zone, zone]), self.lut)
        img[self.g0:] = cv2.multiply(colour, cv2.merge([grey, grey, grey]), scale=1.0 / 128.0)
        return img

    # ------------------------------------------------------------------ objects
    def _roi(self, box: np.ndarray) -> tuple[int, int, int, int] | None:
        """Pixel index range (c0, r0, c1, r1) of pixels whose centres lie in the box, clipped to the image."""
        c0, r0 = max(0, math.ceil(box[0] - 0.5)), max(0, math.ceil(box[1] - 0.5))
        c1, r1 = min(self.w, math.floor(box[2] - 0.5) + 1), min(self.h, math.floor(box[3] - 0.5) + 1)
        return (c0, r0, c1, r1) if c1 > c0 and r1 > r0 else None

    def _sprite(self, img: np.ndarray | None, labels: np.ndarray, d: Drawable) -> None:
        sp = d.sprite
        assert sp is not None
        roi = self._roi(sp.box)
        if roi is None:
            return
        c0, r0, c1, r1 = roi
        bw, bh = sp.box[2] - sp.box[0], sp.box[3] - sp.box[1]
        lvl = 0
        while lvl + 1 < len(sp.levels) and sp.levels[lvl + 1][1].shape[0] >= bh:
            lvl += 1
        bgr, alpha = sp.levels[lvl]
        th, tw = alpha.shape
        sx, sy = bw / tw, bh / th
        m = np.array([[sx, 0.0, sp.box[0] - 0.5 + 0.5 * sx - c0], [0.0, sy, sp.box[1] - 0.5 + 0.5 * sy - r0]])
        size = (c1 - c0, r1 - r0)
        a = cv2.warpAffine(alpha, m, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        mask = cv2.threshold(a, 127, 1, cv2.THRESH_BINARY)[1]
        np.copyto(labels[r0:r1, c0:c1], d.label, where=mask.view(bool))
        if img is not None:
            col = cv2.warpAffine(bgr, m, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            cv2.copyTo(col, mask, img[r0:r1, c0:c1])  # in place: the destination is a view of the frame

    def _faces(self, img: np.ndarray | None, labels: np.ndarray, d: Drawable) -> None:
        for face, levels, (tw, th) in d.faces:
            o = face.outline
            roi = self._roi(np.array([o[:, 0].min(), o[:, 1].min(), o[:, 0].max(), o[:, 1].max()]))
            if roi is None:
                continue
            c0, r0, c1, r1 = roi
            mask = np.zeros((r1 - r0, c1 - c0), np.uint8)
            pts = np.round((o - np.array([c0 + 0.5, r0 + 0.5])) * _ONE).astype(np.int32)
            cv2.fillConvexPoly(mask, pts, 1, cv2.LINE_8, _SHIFT)
            np.copyto(labels[r0:r1, c0:c1], d.label, where=mask.view(bool))
            if img is None or levels is None:
                continue
            ratio = (tw * th) / max(polygon_area(o), 1.0)
            lvl = int(np.clip(math.floor(0.5 * math.log2(max(ratio, 1.0))), 0, len(levels) - 1))
            tex = levels[lvl]
            hgr = plane_homography(face, self.k, tw, th)
            scale = np.diag([tw / tex.shape[1], th / tex.shape[0], 1.0])
            shift = np.array([[1.0, 0.0, 0.5 * (tw / tex.shape[1]) - 0.5], [0.0, 1.0, 0.5 * (th / tex.shape[0]) - 0.5],
                              [0.0, 0.0, 1.0]])
            to_roi = np.array([[1.0, 0.0, -c0], [0.0, 1.0, -r0], [0.0, 0.0, 1.0]])
            hh = to_roi @ hgr @ shift @ scale
            warped = cv2.warpPerspective(tex, hh, (c1 - c0, r1 - r0), flags=cv2.INTER_LINEAR,
                                         borderMode=cv2.BORDER_REPLICATE)
            cv2.copyTo(warped, mask, img[r0:r1, c0:c1])  # in place

    def render(self, pose: tuple[float, float, float], quads: Quads,
               drawables: list[Drawable]) -> tuple[np.ndarray | None, np.ndarray]:
        """(image or None, labels) of one frame. ``quads`` = (zone ids, convex polygons in continuous pixel
        coordinates) of the road surface, filled in order over the grass; drawables are painted in decreasing
        ``dist``."""
        img = self._background(pose, quads) if self.draw_images else None
        labels = np.zeros((self.h, self.w), np.uint16)
        for d in sorted(drawables, key=lambda d: (-d.dist, d.label)):
            if d.sprite is not None:
                self._sprite(img, labels, d)
            else:
                self._faces(img, labels, d)
        return img, labels

