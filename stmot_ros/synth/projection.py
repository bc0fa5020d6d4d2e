"""Pinhole projection of the scene, in exactly the conventions of :class:`stmot_ros.core.calibration.CameraModel`.

World (odom) -> base_link: rotate by -yaw about the ego position (REP 103, z up). base_link -> camera optical
frame (x right, y down, z forward): the camera sits at (mount_x, mount_y, mount_height) and its axes in
base_link are the columns of :func:`msg_adapters.geometry.optical_mount_rotation` (``pitch`` > 0 looks down),
the rotation the bag's ``/tf_static`` carries. Optical -> pixels: ``u = cx + fx x / z``, ``v = cy + fy y / z``
in *continuous* pixel coordinates (pixel edges at integers; pixel (i, j) has its centre at (i + 0.5, j + 0.5)),
so :func:`stmot_ros.core.calibration.ground_points` inverts :meth:`CameraGeometry.project` for ground points.

Shapes: pedestrians, trees and posts are upright billboards facing the camera (their plane spanned by the
camera's horizontal x axis and the world vertical), centred on their footprint point; cars are boxes
(length x width x height) whose camera-facing faces are drawn; facades are vertical quads along the road.
Polygons are clipped against the plane z = ``Z_NEAR`` before projection.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from msg_adapters.geometry import optical_mount_rotation
from stmot_ros.core.calibration import CameraModel

Z_NEAR = 0.3  # m

# cuboid corners: (forward, left, up) signs; faces as corner indices, counter-clockwise seen from outside
_CORNERS = np.array([[sx, sy, sz] for sz in (0, 1) for sy in (-1, 1) for sx in (-1, 1)], dtype=np.float64)
_FACES = {  # name: (corners bottom-left, bottom-right, top-right, top-left seen from outside; outward normal)
    "front": ((1, 3, 7, 5), (1.0, 0.0, 0.0)),
    "rear": ((2, 0, 4, 6), (-1.0, 0.0, 0.0)),
    "left": ((3, 2, 6, 7), (0.0, 1.0, 0.0)),    # texture column 0 at the front
    "right": ((0, 1, 5, 4), (0.0, -1.0, 0.0)),  # texture column 0 at the rear
    "top": ((6, 4, 5, 7), (0.0, 0.0, 1.0)),     # texture row 0 at the front
}


@dataclass(frozen=True)
class Face:
    """A visible planar polygon: ``name``, its clipped outline in pixels (M, 2) (continuous coordinates),
    and the plane's origin and edge vectors in camera coordinates (origin = bottom-left corner, ``e1`` to the
    bottom-right, ``e2`` to the top-left corner, as seen from outside)."""

    name: str
    outline: np.ndarray
    origin: np.ndarray
    e1: np.ndarray
    e2: np.ndarray


class CameraGeometry:
    """World -> camera -> pixel transforms of one :class:`CameraModel`."""

    def __init__(self, cam: CameraModel) -> None:
        self.cam = cam
        self.rot = optical_mount_rotation(cam.pitch)  # columns: optical x, y, z axes in base_link
        self.mount = np.array([cam.mount_x, cam.mount_y, cam.mount_height])
        self.k = np.array([[cam.fx, 0.0, cam.cx], [0.0, cam.fy, cam.cy], [0.0, 0.0, 1.0]])

    def world_to_camera(self, pts: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
        """(N, 3) world points (x, y, z m) -> (N, 3) optical-frame points for ego pose (x, y, yaw)."""
        x, y, yaw = pose
        p = np.asarray(pts, dtype=np.float64).reshape(-1, 3)
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = p[:, 0] - x, p[:, 1] - y
        base = np.stack([c * dx + s * dy, -s * dx + c * dy, p[:, 2]], axis=1)
        return (base - self.mount) @ self.rot

    def forward(self, xy: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
        """Horizontal distance (m) of world points (N, 2) ahead of the camera, along its viewing direction:
        the painter's key (billboards facing the camera are planes of constant forward distance)."""
        x, y, yaw = pose
        p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return math.cos(yaw) * (p[:, 0] - x) + math.sin(yaw) * (p[:, 1] - y) - self.cam.mount_x

    def camera_axes_world(self, yaw: float) -> tuple[np.ndarray, np.ndarray]:
        """The camera's horizontal right axis and its horizontal forward direction in the world frame."""
        c, s = math.cos(yaw), math.sin(yaw)
        return np.array([s, -c, 0.0]), np.array([c, s, 0.0])

    def project(self, pc: np.ndarray) -> np.ndarray:
        """(N, 3) optical-frame points (z > 0) -> (N, 2) continuous pixel coordinates (u, v)."""
        pc = np.asarray(pc, dtype=np.float64).reshape(-1, 3)
        cam = self.cam
        return np.stack([cam.cx + cam.fx * pc[:, 0] / pc[:, 2], cam.cy + cam.fy * pc[:, 1] / pc[:, 2]], axis=1)

    def billboard(self, foot: tuple[float, float], width: float, height: float,
                  pose: tuple[float, float, float]) -> tuple[np.ndarray, float, float] | None:
        """Upright rectangle facing the camera on ground point ``foot``: (tight box (u0, v0, u1, v1) px,
        camera-frame depth z of the foot point, distance from the camera to its centre), or None when any
        corner is closer than Z_NEAR."""
        right, _ = self.camera_axes_world(pose[2])
        fx, fy = foot
        half = 0.5 * width * right
        corners = np.array([[fx - half[0], fy - half[1], 0.0], [fx + half[0], fy + half[1], 0.0],
                            [fx - half[0], fy - half[1], height], [fx + half[0], fy + half[1], height]])
        pc = self.world_to_camera(corners, pose)
        if pc[:, 2].min() <= Z_NEAR:
            return None
        uv = self.project(pc)
        box = np.array([uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max()])
        centre = pc.mean(axis=0)
        return box, float(0.5 * (pc[0, 2] + pc[1, 2])), float(np.linalg.norm(centre))

    def cuboid(self, centre: tuple[float, float], heading: float, length: float, width: float, height: float,
               pose: tuple[float, float, float]) -> tuple[list[Face], float]:
        """Camera-facing faces of a box standing on the ground (footprint centre ``centre``, ``heading`` rad)
        and the distance from the camera to the box centre. Faces entirely behind Z_NEAR are left out."""
        c, s = math.cos(heading), math.sin(heading)
        loc = _CORNERS * np.array([length / 2, width / 2, height])
        world = np.stack([centre[0] + c * loc[:, 0] - s * loc[:, 1], centre[1] + s * loc[:, 0] + c * loc[:, 1],
                          loc[:, 2]], axis=1)
        pc = self.world_to_camera(world, pose)
        cam_w = self.camera_position(pose)
        mid = np.array([centre[0], centre[1], height / 2])
        faces = []
        for name, (idx, n) in _FACES.items():
            normal = np.array([c * n[0] - s * n[1], s * n[0] + c * n[1], n[2]])
            fc = world[list(idx)].mean(axis=0)
            if float(normal @ (cam_w - fc)) <= 1e-9:
                continue
            face = self.face(name, pc[list(idx)])
            if face is not None:
                faces.append(face)
        return faces, float(np.linalg.norm(self.world_to_camera(mid[None], pose)[0]))

    def camera_position(self, pose: tuple[float, float, float]) -> np.ndarray:
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        m = self.mount
        return np.array([x + c * m[0] - s * m[1], y + s * m[0] + c * m[1], m[2]])

    def face(self, name: str, pc: np.ndarray) -> Face | None:
        """The Face of a camera-frame quad (4, 3) (bottom-left, bottom-right, top-right, top-left), clipped at
        Z_NEAR; None if nothing is in front of it."""
        poly = clip_near(pc, Z_NEAR)
        if len(poly) < 3:
            return None
        return Face(name, self.project(poly), pc[0], pc[1] - pc[0], pc[3] - pc[0])


def plane_homography(face: Face, k: np.ndarray, tex_w: int, tex_h: int) -> np.ndarray:
    """3x3 homography from texture pixel indices (cv2 convention, texel centres at integers; texture row 0 at
    the face's *top* edge, column 0 at its left edge seen from outside) to image pixel indices (cv2
    convention), for ``cv2.warpPerspective``; ``k`` is the 3x3 intrinsic matrix."""
    top_left = face.origin + face.e2
    m = k @ np.stack([face.e1 / tex_w, -face.e2 / tex_h, top_left], axis=1)  # continuous (a, b, 1) -> (u, v, 1)
    shift_in = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.5], [0.0, 0.0, 1.0]])
    shift_out = np.array([[1.0, 0.0, -0.5], [0.0, 1.0, -0.5], [0.0, 0.0, 1.0]])
    return shift_out @ m @ shift_in


def clip_near(poly: np.ndarray, z_near: float) -> np.ndarray:
    """Sutherland-Hodgman clip of a convex polygon (N, 3) to the half-space z >= z_near."""
    out = []
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        ina, inb = a[2] >= z_near, b[2] >= z_near
        if ina:
            out.append(a)
        if ina != inb:
            f = (z_near - a[2]) / (b[2] - a[2])
            out.append(a + f * (b - a))
    return np.array(out).reshape(-1, 3)


def box_of(points: np.ndarray) -> np.ndarray:
    """Tight (u0, v0, u1, v1) of (N, 2) points."""
    return np.array([points[:, 0].min(), points[:, 1].min(), points[:, 0].max(), points[:, 1].max()])


def clip_box(box: np.ndarray, width: int, height: int) -> np.ndarray | None:
    """(u0, v0, u1, v1) clipped to the image, or None if nothing is left."""
    u0, v0 = max(box[0], 0.0), max(box[1], 0.0)
    u1, v1 = min(box[2], float(width)), min(box[3], float(height))
    return np.array([u0, v0, u1, v1]) if u1 > u0 and v1 > v0 else None


def polygon_area(points: np.ndarray) -> float:
    """Area (px^2) of a simple polygon (N, 2) (shoelace)."""
    p = points.tolist()
    a = 0.0
    x0, y0 = p[-1]
    for x1, y1 in p:
        a += x0 * y1 - x1 * y0
        x0, y0 = x1, y1
    return 0.5 * abs(a)
