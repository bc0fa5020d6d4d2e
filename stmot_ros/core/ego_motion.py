"""Ego-motion compensation of the Kalman state: where the vehicle's own motion moves a track's box in the image.

Beyond the paper. Between two frames the vehicle turns and drives; a constant-velocity filter in image
coordinates cannot follow what that does to a box (a parked car ahead grows and slides outwards faster the
closer it comes). Given the camera model and the ego poses of both frames, every track whose box foot on the
ground is known (its last calibrated one, :attr:`Track.foot_xy`: eqs. 2-3, even where ``size_priors`` puts the
published position elsewhere, as the foot is what the box's bottom row shows) has its foot point placed where
it is at the previous pose and at the current one (standing, or moved by its trusted ground velocity, below)
and projected from each: the track's box is moved by the difference and scaled, about its foot, by the ratio
of the two depths (apparent size goes as 1 / depth); velocities scale with it. Tracks without a world position
(or whose foot does not project in front of the camera) get the heading term alone: turning by dpsi moves every
column by about fx * dpsi.

A track that is not standing (a car ahead driving at the vehicle's speed) would, taken as standing, be
predicted to grow and come closer with every step, by a factor of up to 1.4 a frame for a car a few metres
ahead; a missed detection then loses it. So each track also carries its foot's own ground velocity, smoothed
over its associations (:func:`ground_velocity`), and the foot is moved by it over the step
(:func:`moving_feet`). A ground position from one camera is good near the vehicle and poor far away (its
error grows as the square of the distance), so the velocity is trusted fully at the vehicle and linearly less
up to a distance, not at all beyond (:func:`velocity_trust`, at the distance where the foot was measured):
there the object counts as standing for the step and its Kalman velocity follows the rest of its image
motion, as it does for every track without a ground velocity. Near the vehicle the Kalman velocity can also
hold part of the motion that the ground velocity now explains, counting it twice until the filter's updates
take it out (docs/kitti.md measures this and a correction that was tried).
"""
from __future__ import annotations

import math

import numpy as np

from stmot_ros.core.calibration import CameraModel, EgoPose, wrap_angle

__all__ = ["project_ground", "compensate", "ground_velocity", "velocity_trust", "moving_feet", "MAX_GROUND_SPEED"]

MAX_GROUND_SPEED = 50.0
"""m/s: a foot step between two associations faster than this (180 km/h) is a jump of the box foot (a
truncated or mismatched box), not a motion: it leaves the velocity as it was."""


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


def ground_velocity(velocity: np.ndarray | None, foot: np.ndarray | None, stamp: float | None,
                    new_foot: np.ndarray | None, new_stamp: float | None, gain: float) -> np.ndarray | None:
    """A track's foot ground velocity (2,) m/s in the odom frame after an association that measured its foot at
    ``new_foot`` at time ``new_stamp`` (s), the last one being ``foot`` at ``stamp``: the step's velocity
    blended into ``velocity`` with ``gain`` (the first step is taken whole). Unchanged when either foot or stamp
    is unknown, time did not advance, ``gain`` is 0, or the step is faster than :data:`MAX_GROUND_SPEED` (a jump
    of the box foot, not a motion)."""
    if gain <= 0.0 or foot is None or new_foot is None or stamp is None or new_stamp is None \
            or new_stamp <= stamp or not (np.isfinite(foot).all() and np.isfinite(new_foot).all()):
        return velocity
    step = (np.asarray(new_foot, dtype=np.float64) - foot) / (new_stamp - stamp)
    if math.hypot(step[0], step[1]) > MAX_GROUND_SPEED:
        return velocity
    return step if velocity is None else velocity + gain * (step - velocity)


def velocity_trust(distances: np.ndarray, limit: float) -> np.ndarray:
    """How far a ground velocity is trusted at these distances (m) from the vehicle: 1 - d / ``limit``, 0 from
    ``limit`` on and for unknown distances; 0 everywhere when ``limit`` is 0."""
    d = np.asarray(distances, dtype=np.float64)
    if limit <= 0.0:
        return np.zeros_like(d)
    return np.nan_to_num(np.clip(1.0 - d / limit, 0.0, 1.0))


def moving_feet(feet: np.ndarray, velocities: np.ndarray, stamps: np.ndarray, trust: np.ndarray,
                before: EgoPose, now: EgoPose) -> tuple[np.ndarray, np.ndarray]:
    """Where the feet (N, 2) measured at ``stamps`` (N,) s are at the stamps of ``before`` and ``now``, each
    moving at ``trust`` (N,) times its ground velocity (N, 2) m/s (NaN: standing)."""
    feet = np.asarray(feet, dtype=np.float64).reshape(-1, 2)
    vel = np.nan_to_num(np.asarray(velocities, dtype=np.float64).reshape(-1, 2)) * \
        np.asarray(trust, dtype=np.float64).reshape(-1, 1)
    stamps = np.asarray(stamps, dtype=np.float64).reshape(-1)
    return (feet + (before.t - stamps)[:, None] * vel, feet + (now.t - stamps)[:, None] * vel)


def compensate(mean: np.ndarray, world_xy: np.ndarray, cam: CameraModel, before: EgoPose,
               now: EgoPose, world_now: np.ndarray | None = None) -> np.ndarray:
    """The Kalman means (N, 8) (centre x, y, width, height and their velocities, px) moved by the ego motion
    from pose ``before`` to pose ``now``; ``world_xy`` (N, 2) each track's world foot point at ``before`` (NaN:
    unknown, the heading term only) and ``world_now`` where it is at ``now`` (default: standing, the same
    point). Returns a new array."""
    out = np.array(mean, dtype=np.float64, copy=True)
    if not len(out):
        return out
    shift = cam.fx * wrap_angle(now.yaw - before.yaw)
    u0, v0, z0 = project_ground(_in_base(world_xy, before), cam)
    u1, v1, z1 = project_ground(_in_base(world_xy if world_now is None else world_now, now), cam)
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
