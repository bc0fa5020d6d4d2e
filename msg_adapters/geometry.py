"""``nav_msgs/msg/Odometry``, ``geometry_msgs/msg/TransformStamped`` and ``tf2_msgs/msg/TFMessage`` for either
flavour, and the quaternion maths they need.

Frames follow REP 103 / REP 105: ``odom`` (world-fixed), ``base_link`` (x forward, y left, z up) and a
camera *optical* frame (x right, y down, z forward). Yaw is counter-clockwise about +z in rad; quaternions are
``(x, y, z, w)`` tuples. Distances are metres.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from msg_adapters.common import header
from msg_adapters.errors import AdapterError
from msg_adapters.factory import MessageFactory

Quaternion = tuple[float, float, float, float]


def quaternion_from_yaw(yaw: float) -> Quaternion:
    """Rotation about +z by ``yaw`` rad."""
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def yaw_from_quaternion(q: Sequence[float]) -> float:
    """Yaw (rad, in (-pi, pi]) of a quaternion ``(x, y, z, w)`` (the heading of its x axis in the xy plane)."""
    x, y, z, w = (float(v) for v in q)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_matrix(m: np.ndarray) -> Quaternion:
    """Unit quaternion ``(x, y, z, w)`` of a 3x3 rotation matrix (w >= 0)."""
    m = np.asarray(m, dtype=np.float64)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2.0
        q = (0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s)
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2.0
        q = ((m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s)
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2.0
        q = ((m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s)
    n = math.sqrt(sum(v * v for v in q))
    sign = -1.0 if q[3] < 0 else 1.0
    return tuple(float(sign * v / n) for v in q)  # type: ignore[return-value]


def optical_mount_rotation(pitch: float) -> np.ndarray:
    """3x3 rotation of a camera optical frame in base_link, the camera looking forward and pitched *down* by
    ``pitch`` rad (columns: the optical x, y, z axes in base_link coordinates)."""
    optical = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # x right, y down, z forward
    c, s = math.cos(pitch), math.sin(pitch)
    ry = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # +pitch about y tilts +x downwards
    return ry @ optical


def odometry(f: MessageFactory, stamp_ns: int, frame_id: str, child_frame_id: str, x: float, y: float,
             yaw: float, vx: float = 0.0, vy: float = 0.0, wz: float = 0.0) -> Any:
    """Planar Odometry: pose (x, y, 0) m and ``yaw`` rad in ``frame_id``; twist (vx, vy) m/s and yaw rate
    ``wz`` rad/s in ``child_frame_id``; covariances zero (not estimated)."""
    vals = (x, y, yaw, vx, vy, wz)
    if not all(math.isfinite(float(v)) for v in vals):
        raise AdapterError(f"odometry x, y, yaw, vx, vy, wz = {vals}: values must be finite")
    qx, qy, qz, qw = quaternion_from_yaw(float(yaw))
    zeros36 = np.zeros(36)
    pose = f.new("geometry_msgs/msg/PoseWithCovariance",
                 pose=f.new("geometry_msgs/msg/Pose",
                            position=f.new("geometry_msgs/msg/Point", x=float(x), y=float(y), z=0.0),
                            orientation=f.new("geometry_msgs/msg/Quaternion", x=qx, y=qy, z=qz, w=qw)),
                 covariance=f.float64_array(zeros36))
    twist = f.new("geometry_msgs/msg/TwistWithCovariance",
                  twist=f.new("geometry_msgs/msg/Twist",
                              linear=f.new("geometry_msgs/msg/Vector3", x=float(vx), y=float(vy), z=0.0),
                              angular=f.new("geometry_msgs/msg/Vector3", x=0.0, y=0.0, z=float(wz))),
                  covariance=f.float64_array(zeros36))
    return f.new("nav_msgs/msg/Odometry", header=header(f, stamp_ns, frame_id), child_frame_id=str(child_frame_id),
                 pose=pose, twist=twist)


def odometry_pose(msg: Any) -> tuple[float, float, float]:
    """``(x, y, yaw)`` of an Odometry (either flavour; not modified)."""
    p = msg.pose.pose
    o = p.orientation
    return float(p.position.x), float(p.position.y), yaw_from_quaternion((o.x, o.y, o.z, o.w))


def transform_stamped(f: MessageFactory, stamp_ns: int, parent: str, child: str,
                      translation: Sequence[float], rotation: Sequence[float]) -> Any:
    """``child`` in ``parent``: translation (m) and rotation quaternion ``(x, y, z, w)`` (normalised here)."""
    t = [float(v) for v in translation]
    q = np.asarray(rotation, dtype=np.float64).reshape(-1)
    if len(t) != 3 or len(q) != 4 or not (np.isfinite(t).all() and np.isfinite(q).all()) or np.linalg.norm(q) == 0:
        raise AdapterError(f"transform {parent} -> {child}: translation {t} / rotation {q.tolist()} invalid")
    q = q / np.linalg.norm(q)
    return f.new("geometry_msgs/msg/TransformStamped", header=header(f, stamp_ns, parent), child_frame_id=str(child),
                 transform=f.new("geometry_msgs/msg/Transform",
                                 translation=f.new("geometry_msgs/msg/Vector3", x=t[0], y=t[1], z=t[2]),
                                 rotation=f.new("geometry_msgs/msg/Quaternion", x=float(q[0]), y=float(q[1]),
                                                z=float(q[2]), w=float(q[3]))))


def tf_message(f: MessageFactory, transforms: Sequence[Any]) -> Any:
    """A TFMessage (what ``/tf`` and ``/tf_static`` carry) of the given TransformStamped messages."""
    return f.new("tf2_msgs/msg/TFMessage", transforms=list(transforms))


def camera_mount(msg: Any, camera_frame: str) -> tuple[str, float, float, float, float] | None:
    """The mount of optical frame ``camera_frame`` in a TFMessage (either flavour; not modified):
    ``(parent, x, y, z, pitch)`` — translation (m) and downward pitch (rad) of the camera in its parent frame
    (the inverse of :func:`optical_mount_rotation`), or None when the message has no such transform."""
    for t in msg.transforms:
        if str(t.child_frame_id) != camera_frame:
            continue
        q = t.transform.rotation
        x, y, z, w = float(q.x), float(q.y), float(q.z), float(q.w)
        # third column of the rotation matrix: the optical z (viewing) axis in the parent frame
        fwd = (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))
        pitch = math.atan2(-fwd[2], math.hypot(fwd[0], fwd[1]))
        tr = t.transform.translation
        return str(t.header.frame_id), float(tr.x), float(tr.y), float(tr.z), pitch
    return None
