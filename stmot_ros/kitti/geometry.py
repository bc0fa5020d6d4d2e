"""KITTI camera axes -> REP 103 vehicle axes, and camera poses -> planar odometry of the vehicle base with velocities.

Axes. KITTI's camera 2 (and the world frame of ``poses/``, which is the camera at frame 0) has x right, y down,
z forward (an optical frame). REP 103 body axes have x forward, y left, z up. A vector v in camera axes is
``R_BASE_CAM @ v`` in base axes: base x = camera z, base y = -camera x, base z = -camera y.

Frames. ``base`` is a point on the road :data:`CAMERA_HEIGHT` = 1.65 m below camera 2 (the KITTI rig's camera
height), with REP 103 axes and the camera's heading; the camera is taken to have no pitch or roll relative to
the base (KITTI: "almost no pitch"), so ``T_base_cam`` is the axes swap with translation (0, 0, 1.65) m.
``odom`` is the base frame at frame 0. For every frame,

    T_odom_base(t) = T_base_cam @ T_world_cam2(t) @ inv(T_base_cam)

(world = camera at frame 0, so odom = base at frame 0), and the planar pose is (x, y, yaw) of it: x, y its
translation (m), yaw = atan2(R[1, 0], R[0, 0]) (rad, counter-clockwise seen from above: a left turn is a
positive yaw change, as REP 103 has it). z (m) is kept for reference: the drift of the visual odometry and
hills show there.

Velocities by finite differences at the frame rate (10 Hz): central differences inside, one-sided at the ends
(``numpy.gradient``), with yaw unwrapped first. ``vx``, ``vy`` are in the base frame (the twist of a
``nav_msgs/Odometry`` whose ``child_frame_id`` is the base), ``vx_odom``, ``vy_odom`` in the odom frame, ``wz``
the yaw rate (rad/s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stmot_ros.kitti.dataset import FRAME_RATE
from stmot_ros.kitti.errors import KittiError

CAMERA_HEIGHT = 1.65  # m, camera 2 above the road (KITTI's recording rig)
R_BASE_CAM = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
"""Rotation taking KITTI camera axes (x right, y down, z forward) to REP 103 axes (x forward, y left, z up)."""


def camera_to_base_axes(v: np.ndarray) -> np.ndarray:
    """Vectors (..., 3) in KITTI camera axes -> the same vectors in REP 103 axes (no translation)."""
    return np.asarray(v, dtype=np.float64) @ R_BASE_CAM.T


def base_from_camera(camera_height: float = CAMERA_HEIGHT) -> np.ndarray:
    """The 4x4 ``T_base_cam``: a point in camera coordinates -> base coordinates (camera ``camera_height`` m
    above the base, no pitch, roll or lateral offset)."""
    if not camera_height > 0:
        raise KittiError(f"camera_height={camera_height!r}: must be > 0 m")
    t = np.eye(4)
    t[:3, :3] = R_BASE_CAM
    t[2, 3] = camera_height
    return t


def rotation_to_quaternion(r: np.ndarray) -> np.ndarray:
    """The unit quaternion (x, y, z, w), w >= 0, of a 3x3 rotation matrix."""
    r = np.asarray(r, dtype=np.float64)
    tr = float(np.trace(r))
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = np.array([(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s])
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + r[i, i] - r[j, j] - r[k, k], 0.0))
        q = np.zeros(4)
        q[i] = 0.25 * s
        q[j] = (r[j, i] + r[i, j]) / s
        q[k] = (r[k, i] + r[i, k]) / s
        q[3] = (r[k, j] - r[j, k]) / s
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def static_base_to_camera(camera_height: float = CAMERA_HEIGHT) -> tuple[np.ndarray, np.ndarray]:
    """``/tf_static`` base -> camera: (translation (3,) m, rotation quaternion (x, y, z, w)) of the camera
    (optical axes) in the base frame: (0, 0, 1.65) and (-0.5, 0.5, -0.5, 0.5)."""
    t = base_from_camera(camera_height)
    return t[:3, 3].copy(), rotation_to_quaternion(t[:3, :3])


def base_poses(poses_world_cam: np.ndarray, camera_height: float = CAMERA_HEIGHT) -> np.ndarray:
    """(N, 4, 4) ``T_odom_base`` from (N, 3, 4) or (N, 4, 4) ``T_world_cam2`` (see the module docstring)."""
    p = np.asarray(poses_world_cam, dtype=np.float64)
    if p.ndim != 3 or p.shape[1:] not in ((3, 4), (4, 4)):
        raise KittiError(f"poses must be (N, 3, 4) or (N, 4, 4) matrices, got shape {p.shape}")
    full = np.tile(np.eye(4), (len(p), 1, 1))
    full[:, :3, :] = p[:, :3, :]
    t_bc = base_from_camera(camera_height)
    return t_bc @ full @ np.linalg.inv(t_bc)


def finite_difference(values: np.ndarray, dt: float) -> np.ndarray:
    """d(values)/dt along axis 0 of samples ``dt`` s apart: central differences inside, one-sided (first
    order) at both ends; zeros for a single sample."""
    v = np.asarray(values, dtype=np.float64)
    if len(v) < 2:
        return np.zeros_like(v)
    return np.gradient(v, dt, axis=0, edge_order=1)


@dataclass(frozen=True, eq=False)
class KittiOdometry:
    """Planar odometry of the base, one sample per frame (N,) each: ``t`` s since frame 0, ``x``, ``y``, ``z`` m
    and ``yaw`` rad (unwrapped: continuous, may leave (-pi, pi]) in the odom frame; velocities ``vx``, ``vy``
    m/s in the base frame, ``vx_odom``, ``vy_odom`` m/s in the odom frame, ``wz`` rad/s."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    yaw: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    vx_odom: np.ndarray
    vy_odom: np.ndarray
    wz: np.ndarray

    def __len__(self) -> int:
        return len(self.t)

    @property
    def yaw_wrapped(self) -> np.ndarray:
        """Yaw wrapped to (-pi, pi]."""
        return np.pi - np.mod(np.pi - self.yaw, 2.0 * np.pi)

    def odom_rows(self) -> np.ndarray:
        """(N, 4) rows ``t, x, y, yaw`` (yaw wrapped): the ``odom.csv`` / ``stmot convert --odom`` layout."""
        return np.column_stack([self.t, self.x, self.y, self.yaw_wrapped])

    def distance(self) -> float:
        """Distance driven (m): the length of the planar path through the frames' positions."""
        return float(np.hypot(np.diff(self.x), np.diff(self.y)).sum())

    def total_abs_yaw_change(self) -> float:
        """Sum over frames of |yaw change| (rad): how much the vehicle turned, either way."""
        return float(np.abs(np.diff(self.yaw)).sum())


def odometry_from_poses(poses_world_cam: np.ndarray, frame_rate: float = FRAME_RATE,
                        camera_height: float = CAMERA_HEIGHT) -> KittiOdometry:
    """The base's planar odometry from per-frame ``T_world_cam2`` (N, 3, 4), frames ``1 / frame_rate`` s apart."""
    if not frame_rate > 0:
        raise KittiError(f"frame_rate={frame_rate!r}: must be > 0 Hz")
    t_ob = base_poses(poses_world_cam, camera_height)
    dt = 1.0 / frame_rate
    x, y, z = t_ob[:, 0, 3], t_ob[:, 1, 3], t_ob[:, 2, 3]
    yaw = np.unwrap(np.arctan2(t_ob[:, 1, 0], t_ob[:, 0, 0]))
    vxo, vyo, wz = finite_difference(x, dt), finite_difference(y, dt), finite_difference(yaw, dt)
    c, s = np.cos(yaw), np.sin(yaw)
    return KittiOdometry(t=np.arange(len(t_ob)) * dt, x=x.copy(), y=y.copy(), z=z.copy(), yaw=yaw,
                         vx=c * vxo + s * vyo, vy=-s * vxo + c * vyo, vx_odom=vxo, vy_odom=vyo, wz=wz)
