"""One frame of the scene: what the camera sees at a stamp, rendered, with the ground truth it implies.

:class:`FrameBuilder` puts the road zones (as convex quads), every mover and prop in front of the camera into
the renderer, then reads the label image back: an object's *visibility* is its unoccluded, in-image pixel
count over its full projected area (so truncation at the image border counts as occlusion). Ground truth
(:class:`FrameTruth`) lists every object whose projection reaches the image: ids, classes, world footprint
centres, the point of the footprint nearest to base_link, distances, full (unclipped) and image-clipped boxes
(tlwh px, continuous coordinates) and visibilities.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stmot_ros.core.calibration import CameraModel, wrap_angle
from stmot_ros.synth import road as R
from stmot_ros.synth.appearance import TextureBank
from stmot_ros.synth.projection import Z_NEAR, CameraGeometry, box_of, clip_box, clip_near
from stmot_ros.synth.render import (PROP_LABEL, ZONE_ASPHALT, ZONE_KERB, ZONE_MARKING, ZONE_SIDEWALK, Drawable,
                                    Renderer)
from stmot_ros.synth.scene import CAR, Scene
from stmot_ros.synth.textures import CAR_PX_PER_M, FACADE_PX_PER_M

VIEW_RANGE = 220.0  # m
_ZONES = [(R.ROAD_EDGES[0], R.ROAD_EDGES[1], ZONE_ASPHALT),
          (R.SIDEWALKS[0][0], R.SIDEWALKS[0][1], ZONE_SIDEWALK), (R.SIDEWALKS[1][0], R.SIDEWALKS[1][1], ZONE_SIDEWALK),
          (R.ROAD_EDGES[0] - 0.15, R.ROAD_EDGES[0], ZONE_KERB), (R.ROAD_EDGES[1], R.ROAD_EDGES[1] + 0.15, ZONE_KERB),
          (R.LANE_LINES[0] - 0.075, R.LANE_LINES[0] + 0.075, ZONE_MARKING),
          (R.LANE_LINES[1] - 0.075, R.LANE_LINES[1] + 0.075, ZONE_MARKING)]
_FACADE_PIECE = 4.0  # m


def _offsets() -> np.ndarray:
    d = [0.3]
    while d[-1] < 200.0:
        d.append(d[-1] + max(0.5, 0.04 * d[-1]))
    return np.array(d)


@dataclass(frozen=True, eq=False)
class FrameTruth:
    """Ground truth of frame ``frame`` (1-based) at ``stamp_ns``; ``t`` s since frame 1. ``ego`` = (x, y, yaw)
    of base_link (m, m, rad in (-pi, pi]), ``speed`` m/s, ``yaw_rate`` rad/s. Per object (N rows): ``ids``,
    ``kinds``, ``world`` (N, 2) footprint centres and ``near`` (N, 2) nearest footprint points (odom, m),
    ``distance`` (N,) m from base_link to the centre, ``boxes_full`` / ``boxes`` (N, 4) tlwh px (unclipped /
    clipped to the image; NaN rows where nothing is inside), ``visibility`` (N,) in [0, 1]."""

    frame: int
    stamp_ns: int
    t: float
    ego: tuple[float, float, float]
    speed: float
    yaw_rate: float
    ids: np.ndarray
    kinds: tuple[str, ...]
    world: np.ndarray
    near: np.ndarray
    distance: np.ndarray
    boxes_full: np.ndarray
    boxes: np.ndarray
    visibility: np.ndarray

    def rows(self, min_visibility: float = 0.0, max_distance: float = math.inf) -> np.ndarray:
        """Indices of the objects with visibility > ``min_visibility``, distance <= ``max_distance`` (m) and
        a box inside the image."""
        return np.flatnonzero((self.visibility > min_visibility) & (self.distance <= max_distance)
                              & np.isfinite(self.boxes[:, 0]))


def _tlwh(box: np.ndarray | None) -> list[float]:
    if box is None:
        return [math.nan] * 4
    return [float(box[0]), float(box[1]), float(box[2] - box[0]), float(box[3] - box[1])]


class FrameBuilder:
    """Renders frames of ``scene`` for camera ``cam`` with ``renderer`` (which decides whether colour is drawn)."""

    def __init__(self, scene: Scene, cam: CameraModel, bank: TextureBank, renderer: Renderer) -> None:
        self.scene, self.cam, self.bank, self.renderer = scene, cam, bank, renderer
        self.geo = CameraGeometry(cam)
        self.offsets = _offsets()
        self.t_on = np.array([m.t_on for m in scene.movers])
        self.t_off = np.array([m.t_off for m in scene.movers])
        self.lats = np.unique(np.array([[a, b] for a, b, _ in _ZONES]).ravel())
        road = scene.road
        # static scenery, placed once: billboards (trees, posts) and facade pieces
        bills = [(i, p) for i, p in enumerate(scene.props) if p.kind != "facade"]
        self.bill_index = [i for i, _ in bills]
        self.bill_s = np.array([p.s0 for _, p in bills])
        bx, by = road.point(self.bill_s, np.array([p.lateral for _, p in bills]))
        self.bill_xy = np.stack([bx, by], axis=1).reshape(-1, 2)
        self.bill_wh = np.array([(p.width, p.height) for _, p in bills]).reshape(-1, 2)
        pieces = []
        for i, p in enumerate(scene.props):
            if p.kind != "facade":
                continue
            n = max(1, math.ceil((p.s1 - p.s0) / _FACADE_PIECE))
            edges = np.linspace(p.s0, p.s1, n + 1)
            right = p.lateral < 0
            for sa, sb in zip(edges[:-1], edges[1:]):
                (xa, xb), (ya, yb) = road.point(np.array([sa, sb]), p.lateral)
                bl, br = ((xb, yb), (xa, ya)) if right else ((xa, ya), (xb, yb))
                quad = np.array([[*bl, 0.0], [*br, 0.0], [*br, p.height], [*bl, p.height]])
                ca = (p.s1 - sb if right else sa - p.s0) * FACADE_PX_PER_M
                cb = (p.s1 - sa if right else sb - p.s0) * FACADE_PX_PER_M
                pieces.append((i, sa, sb, quad, ca, cb))
        self.pieces = pieces
        self.piece_s = np.array([(sa, sb) for _, sa, sb, *_ in pieces]).reshape(-1, 2)
        self.piece_quads = np.array([q for *_, q, _, _ in pieces]).reshape(-1, 4, 3)

    def _quads(self, s_ego: float, pose: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
        road, geo = self.scene.road, self.geo
        s = s_ego + self.offsets
        x, y = road.point(s[:, None], self.lats[None, :])
        pc = geo.world_to_camera(np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1), pose)
        pc = pc.reshape(len(s), len(self.lats), 3)
        corners, zones = [], []
        for la, lb, zone in _ZONES:
            ia, ib = int(np.searchsorted(self.lats, la)), int(np.searchsorted(self.lats, lb))
            corners.append(np.stack([pc[:-1, ia], pc[:-1, ib], pc[1:, ib], pc[1:, ia]], axis=1))  # (n, 4, 3)
            zones.append(np.full(len(s) - 1, zone))
        n0 = math.ceil((s_ego + 0.3) / 9.0)
        starts = np.arange(n0, math.floor((s_ego + 200.0) / 9.0) + 1) * 9.0
        if len(starts):
            ss = np.stack([starts, starts, starts + 3.0, starts + 3.0], axis=1)
            half = 0.075
            ll = np.tile([R.CENTRE_LINE - half, R.CENTRE_LINE + half, R.CENTRE_LINE + half, R.CENTRE_LINE - half],
                         (len(starts), 1))
            dx, dy = road.point(ss, ll)
            c = geo.world_to_camera(np.stack([dx.ravel(), dy.ravel(), np.zeros(dx.size)], axis=1), pose)
            corners.append(c.reshape(-1, 4, 3))
            zones.append(np.full(len(starts), ZONE_MARKING))
        allc, allz = np.concatenate(corners), np.concatenate(zones)
        z = allc[..., 2]
        front = z.min(axis=1) > Z_NEAR
        uv = self.geo.project(allc[front].reshape(-1, 3)).reshape(-1, 4, 2)
        polys, zs = [np.concatenate([uv, uv[:, 3:]], axis=1)], [allz[front]]
        for q, zone in zip(allc[~front & (z.max(axis=1) > Z_NEAR)], allz[~front & (z.max(axis=1) > Z_NEAR)]):
            poly = clip_near(q, Z_NEAR)
            if len(poly) >= 3:
                p = self.geo.project(poly)
                polys.append(np.concatenate([p, np.repeat(p[-1:], 5 - len(p), axis=0)])[None])
                zs.append(np.array([zone]))
        return np.concatenate(zs), np.concatenate(polys)

    def _props(self, s_ego: float, pose: tuple[float, float, float]) -> list[Drawable]:
        geo, bank = self.geo, self.bank
        out: list[Drawable] = []
        near = np.flatnonzero((self.bill_s > s_ego - 10.0) & (self.bill_s < s_ego + VIEW_RANGE))
        if len(near):
            right, _ = geo.camera_axes_world(pose[2])
            xy, wh = self.bill_xy[near], self.bill_wh[near]
            half = 0.5 * wh[:, :1] * right[:2]
            base = np.concatenate([xy - half, np.zeros((len(near), 1))], axis=1)
            tip = np.concatenate([xy + half, np.zeros((len(near), 1))], axis=1)
            up = np.zeros((len(near), 3))
            up[:, 2] = wh[:, 1]
            corners = np.stack([base, tip, base + up, tip + up], axis=1)
            pc = geo.world_to_camera(corners.reshape(-1, 3), pose).reshape(-1, 4, 3)
            ok = pc[..., 2].min(axis=1) > Z_NEAR
            uv = geo.project(pc[ok].reshape(-1, 3)).reshape(-1, 4, 2)
            dist = geo.forward(xy[ok], pose)
            for j, b, dd in zip(near[ok].tolist(), uv, dist.tolist()):
                box = np.array([b[:, 0].min(), b[:, 1].min(), b[:, 0].max(), b[:, 1].max()])
                if self._in_image(box):
                    i = self.bill_index[j]
                    out.append(Drawable(PROP_LABEL, dd, sprite=bank.prop_sprite(i, self.scene.props[i], box)))
        near = np.flatnonzero((self.piece_s[:, 1] > s_ego - 5.0) & (self.piece_s[:, 0] < s_ego + VIEW_RANGE))
        if len(near):
            pc = geo.world_to_camera(self.piece_quads[near].reshape(-1, 3), pose).reshape(-1, 4, 3)
            normal = np.cross(pc[:, 1] - pc[:, 0], pc[:, 3] - pc[:, 0])
            front = (np.einsum("ij,ij->i", normal, pc[:, 0]) < 0) & (pc[..., 2].max(axis=1) > Z_NEAR)
            dist = geo.forward(self.piece_quads[near][:, :2, :2].mean(axis=1), pose)
            for j, q, dd in zip(near[front].tolist(), pc[front], dist[front].tolist()):
                face = geo.face("facade", q)
                if face is None or not self._in_image(box_of(face.outline)):
                    continue
                i, _, _, _, ca, cb = self.pieces[j]
                p = self.scene.props[i]
                size = (max(1, round(cb - ca)), max(4, round(p.height * FACADE_PX_PER_M)))
                if not self.renderer.draw_images:
                    out.append(Drawable(PROP_LABEL, dd, faces=[(face, None, size)]))
                    continue
                levels = bank.facade(i, p)
                sub = []
                for lv in levels:
                    f = levels[0].shape[1] / lv.shape[1]
                    a = min(int(ca / f), lv.shape[1] - 1)
                    sub.append(lv[:, a:max(a + 1, int(round(cb / f)))])
                out.append(Drawable(PROP_LABEL, dd, faces=[(face, sub, size)]))
        return out

    def _in_image(self, box: np.ndarray) -> bool:
        return bool(box[2] > 0 and box[0] < self.cam.width and box[3] > 0 and box[1] < self.cam.height)

    def _movers(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Indices into ``scene.movers`` of the movers active at ``t``, and their world (x, y) (N, 2),
        heading (N,), velocity (vx, vy) (N, 2) and moving flag (N,)."""
        active = np.flatnonzero((self.t_on <= t) & (t <= self.t_off))
        movers = [self.scene.movers[j] for j in active.tolist()]
        rc = np.array([m.road_coords(t) for m in movers]).reshape(-1, 4)
        x, y, h = self.scene.road.centre(rc[:, 0])
        c, sn = np.cos(h), np.sin(h)
        lat, ds, dl = rc[:, 1], rc[:, 2], rc[:, 3]
        pos = np.stack([x - lat * sn, y + lat * c], axis=1)
        vel = np.stack([ds * c - dl * sn, ds * sn + dl * c], axis=1)
        rev = np.array([m.kind == CAR and m.reverse for m in movers], dtype=bool)
        car = np.array([m.kind == CAR for m in movers], dtype=bool)
        moving = (ds != 0) | (dl != 0)
        heading = np.where(car, h + np.where(rev, math.pi, 0.0),
                           np.where(moving, np.arctan2(vel[:, 1], vel[:, 0]), h + math.pi / 2))
        return active, pos, heading, vel, moving

    def build(self, frame: int, stamp_ns: int, t: float) -> tuple[np.ndarray | None, FrameTruth]:
        """Render frame ``frame`` (1-based) at ``t`` (s since frame 1); returns (BGR image or None, truth)."""
        scene, geo, bank = self.scene, self.geo, self.bank
        s_ego = float(scene.ego.s(t))
        ex, ey, eyaw = (float(v) for v in scene.ego.pose(t))
        speed, rate = (float(v) for v in scene.ego.twist(t))
        pose = (ex, ey, eyaw)
        ce, se = math.cos(eyaw), math.sin(eyaw)
        right_axis, _ = geo.camera_axes_world(eyaw)
        drawables = self._props(s_ego, pose)
        views = []
        active, pos, headings, vel, moving = self._movers(t)
        rel = pos - (ex, ey)
        forward = geo.forward(pos, pose).tolist()
        keep = (rel @ np.array([ce, se]) >= -6.0) & (np.hypot(rel[:, 0], rel[:, 1]) <= VIEW_RANGE)
        for j in np.flatnonzero(keep).tolist():
            m = scene.movers[int(active[j])]
            px, py = float(pos[j, 0]), float(pos[j, 1])
            dx, dy = px - ex, py - ey
            heading = float(headings[j])
            if m.kind == CAR:
                faces, _ = geo.cuboid((px, py), heading, m.length, m.width, m.height, pose)
                if not faces:
                    continue
                box = box_of(np.concatenate([f.outline for f in faces]))
                if not self._in_image(box):
                    continue
                tex = bank.car(m) if self.renderer.draw_images else None
                entries = []
                for f in faces:
                    tw = round((m.width if f.name in ("front", "rear", "top") else m.length) * CAR_PX_PER_M)
                    th = round((m.length if f.name == "top" else m.height) * CAR_PX_PER_M)
                    entries.append((f, tex[f.name] if tex else None, (max(8, tw), max(8, th))))
                d = Drawable(m.id, forward[j], faces=entries)
                c, s = math.cos(heading), math.sin(heading)
                lx = min(max(-c * dx - s * dy, -m.length / 2), m.length / 2)
                ly = min(max(s * dx - c * dy, -m.width / 2), m.width / 2)
                near = (px + c * lx - s * ly, py + s * lx + c * ly)
            else:
                bb = geo.billboard((px, py), m.width, m.height, pose)
                if bb is None or not self._in_image(bb[0]):
                    continue
                box = bb[0]
                phase = m.walked(t) / (1.3 * m.height / 1.75) if moving[j] else 0.0
                mirror = bool(moving[j]) and float(right_axis[0] * vel[j, 0] + right_axis[1] * vel[j, 1]) < 0.0
                d = Drawable(m.id, forward[j], sprite=bank.pedestrian(m, phase, mirror, box))
                near = (px, py)
            drawables.append(d)
            views.append((m, d, box, (px, py), near, math.hypot(dx, dy)))
        image, labels = self.renderer.render(pose, self._quads(s_ego, pose), drawables)
        bank.next_frame()
        counts = np.bincount(labels.ravel(), minlength=PROP_LABEL + 1)
        vis = [min(1.0, counts[d.label] / a) if (a := d.area()) > 0 else 0.0 for _, d, *_ in views]
        truth = FrameTruth(
            frame, stamp_ns, t, (ex, ey, wrap_angle(eyaw)), speed, rate,
            np.array([m.id for m, *_ in views], dtype=np.int64), tuple(m.kind for m, *_ in views),
            np.array([v[3] for v in views], dtype=np.float64).reshape(-1, 2),
            np.array([v[4] for v in views], dtype=np.float64).reshape(-1, 2),
            np.array([v[5] for v in views], dtype=np.float64),
            np.array([_tlwh(v[2]) for v in views], dtype=np.float64).reshape(-1, 4),
            np.array([_tlwh(clip_box(v[2], self.cam.width, self.cam.height)) for v in views],
                     dtype=np.float64).reshape(-1, 4),
            np.array(vis, dtype=np.float64))
        return image, truth
