"""Ego-motion compensation of the Kalman state: where the vehicle's own motion moves a track's box in the image.

Beyond the paper. Between two frames the vehicle turns and drives; a constant-velocity filter in image
coordinates cannot follow what that does to a box (a parked car ahead grows and slides outwards faster the
closer it comes). Given the camera model and the ego poses of both frames, every track whose box foot on the
ground is known (its last calibrated one, :attr:`Track.foot_xy`: eqs. 2-3, even where ``size_priors`` puts the
published position elsewhere, as the foot is what the box's bottom row shows) is taken as standing still for
this one step: its foot point is projected from the previous pose and from the current one, and the track's
box is moved by the difference and scaled, about its foot, by the ratio of the two depths (apparent size goes
as 1 / depth); velocities scale with it. What remains for the filter is the object's own motion. Tracks
without a world position (or whose foot does not project in front of the camera) get the heading term alone:
turning by dpsi moves every column by about fx * dpsi.
"""
from __future__ import annotations

import math

import numpy as np

from stmot_ros.core.calibration import CameraModel, EgoPose, wrap_angle

__all__ = ["project_ground", "compensate"]


def project_ground(points_base: np.ndarray, cam: CameraModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ground points (N, 2) in base_link (x forward, y left, m, on z = 0) -> image column u, row v (px) and
    depth along the optical axis (m); the inverse of :func:`~stmot_ros.core.calibration.ground_points`.
    Points behind the camera get depth <= 0 (their u, v are meaningless)."""
    p = np.asarray(points_base, dtype=np.float64).reshape(-1, 2)
    sp, cp = math.sin(cam.pitch), math.cos(cam.pitch)
    fwd, left = p[:, 0] - cam.mount_x, p[:, 1] - cam.mount_y
    depth = fwd * cp + cam.mount_height * sp            # optical z: forward tilted down by the pitch
    down = -fwd * sp + cam.mount_height * cp            # optical y: image down
    safe = np.where(depth > 1e-9, depth, 1.0)
    return cam.cx - cam.fx * left / safe, cam.cy + cam.fy * down / safe, depth


def _in_base(world_xy: np.ndarray, pose: EgoPose) -> np.ndarray:
    """Odom-frame points (N, 2) in base_link of ``pose``."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    d = world_xy - np.array([pose.x, pose.y])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


def compensate(mean: np.ndarray, world_xy: np.ndarray, cam: CameraModel, before: EgoPose,
               now: EgoPose) -> np.ndarray:
    """The Kalman means (N, 8) (centre x, y, width, height and their velocities, px) moved by the ego motion
    from pose ``before`` to pose ``now``; ``world_xy`` (N, 2) each track's world foot point (NaN: unknown,
    the heading term only). Returns a new array."""
    out = np.array(mean, dtype=np.float64, copy=True)
    if not len(out):
        return out
    shift = cam.fx * wrap_angle(now.yaw - before.yaw)
    u0, v0, z0 = project_ground(_in_base(world_xy, before), cam)
    u1, v1, z1 = project_ground(_in_base(world_xy, now), cam)
    ok = np.isfinite(world_xy).all(axis=1) & (z0 > 1e-3) & (z1 > 1e-3)
    out[~ok, 0] += shift
    if ok.any():
        scale = z0[ok] / z1[ok]
        x, y, w, h = (out[ok, i] for i in range(4))
        foot = y + h / 2.0 + (v1[ok] - v0[ok])
        out[ok, 0] = x + (u1[ok] - u0[ok])
        out[ok, 2], out[ok, 3] = w * scale, h * scale
        out[ok, 1] = foot - out[ok, 3] / 2.0
        out[np.ix_(ok, np.arange(4, 8))] *= scale[:, None]
    return out
