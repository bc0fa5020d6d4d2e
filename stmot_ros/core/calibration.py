"""Time and space calibration (eqs. 1-3 of the STMOT paper, IEEE Access 2024) as pure functions.

Frames: the world/odom frame and base_link follow REP 103 (x forward, y left, z up, yaw CCW from +x, rad,
wrapped to (-pi, pi]). The camera is an optical frame (x right, y down, z forward) mounted at
(mount_x, mount_y, mount_height) m in base_link, yaw aligned with base_link, pitched down by ``pitch`` rad.
Pixel coordinates are continuous (pixel edges at integers, as tlwh boxes are): a box spanning the whole
image is (0, 0, width, height) and its foot point is (x_left + w/2, y_top + h). Stamps are float seconds.

Every distance and bearing is measured from the base_link origin on the ground (the point the ego pose
describes), so eqs. 2-3 hold exactly with the odometry pose even when the camera is offset.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

from stmot_ros.core import ground_position as gp
from stmot_ros.errors import StmotError

_TWO_PI = 2.0 * math.pi


class CalibrationError(StmotError, ValueError):
    """A pose, stamp or camera parameter cannot be used for time/space calibration."""


def wrap_angle(a: float) -> float:
    """Angle ``a`` (rad) wrapped to (-pi, pi]."""
    return math.pi - ((math.pi - a) % _TWO_PI)


@dataclass(frozen=True)
class EgoPose:
    """Vehicle (base_link) pose in the odom frame at stamp ``t`` (s): position x, y (m), yaw (rad, CCW)."""

    t: float
    x: float
    y: float
    yaw: float


def _blend(p0: EgoPose, p1: EgoPose, t: float) -> EgoPose:
    """Linear blend of two poses at ``t``; s may leave [0, 1] (extrapolation). Yaw on the short arc."""
    s = (t - p0.t) / (p1.t - p0.t)
    dyaw = wrap_angle(p1.yaw - p0.yaw)
    return EgoPose(t, p0.x + s * (p1.x - p0.x), p0.y + s * (p1.y - p0.y), wrap_angle(p0.yaw + s * dyaw))


def _interp_sorted(times: Sequence[float], poses: Sequence[EgoPose], lo: int, hi: int, t: float,
                   max_extrapolation: float, extrapolate: str) -> EgoPose:
    """Interpolate within ``poses[lo:hi]`` (strictly increasing ``times``) by bisection: O(log n)."""
    if hi <= lo:
        raise CalibrationError("pose samples: empty, cannot interpolate")
    if not math.isfinite(t):
        raise CalibrationError(f"stamp t={t!r} is not finite")
    i = bisect.bisect_left(times, t, lo, hi)
    if i < hi and times[i] == t:
        return poses[i]
    if lo < i < hi:
        return _blend(poses[i - 1], poses[i], t)
    gap = times[lo] - t if i == lo else t - times[hi - 1]
    if gap > max_extrapolation:
        raise CalibrationError(f"stamp t={t:.6f} s is {gap:.6f} s outside the pose span "
                               f"[{times[lo]:.6f}, {times[hi - 1]:.6f}] s (max_extrapolation={max_extrapolation} s)")
    end = poses[lo] if i == lo else poses[hi - 1]
    if extrapolate == "hold" or hi - lo < 2:
        return EgoPose(t, end.x, end.y, wrap_angle(end.yaw))
    if extrapolate != "linear":
        raise CalibrationError(f"extrapolate={extrapolate!r}: expected 'linear' or 'hold'")
    return _blend(poses[lo], poses[lo + 1], t) if i == lo else _blend(poses[hi - 2], poses[hi - 1], t)


def interpolate_pose(samples: Sequence[EgoPose] | np.ndarray, t: float, max_extrapolation: float = 0.0,
                     extrapolate: Literal["linear", "hold"] = "linear") -> EgoPose:
    """Ego pose at stamp ``t`` (s) by linear interpolation between the two bracketing samples (the paper's eq. 1
    interpolates the target, not the ego pose: :func:`crossing_fraction`).

    ``samples``: EgoPose sequence or an (N, 4) array of rows (t, x, y, yaw), stamps strictly increasing.
    Yaw follows the shortest arc and the result is wrapped to (-pi, pi]; an exact stamp hit returns that
    sample unchanged. Outside the covered span raises CalibrationError unless the gap is at most
    ``max_extrapolation`` s (default 0): then ``"linear"`` continues the end segment at constant velocity and
    yaw rate (a lone sample is held), ``"hold"`` keeps the end sample. Checks ordering: O(n); use
    PoseBuffer for O(log n) queries.
    """
    if isinstance(samples, np.ndarray):
        arr = np.asarray(samples, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 4:
            raise CalibrationError(f"samples: expected an (N, 4) array of (t, x, y, yaw), got shape {arr.shape}")
        poses: Sequence[EgoPose] = [EgoPose(*map(float, row)) for row in arr]
    else:
        poses = samples
    times = [float(p.t) for p in poses]
    for k in range(1, len(times)):
        if not times[k] > times[k - 1]:
            raise CalibrationError(f"samples[{k}].t={times[k]!r} is not after samples[{k - 1}].t={times[k - 1]!r}")
    return _interp_sorted(times, poses, 0, len(poses), float(t), max_extrapolation, extrapolate)


class PoseBuffer:
    """Bounded, time-ordered buffer of the latest ``maxlen`` EgoPose samples, and (with ``max_age``, s) of those
    at most ``max_age`` older than the newest; ``at`` is O(log n). ``max_age`` may change at any time: it
    applies from the next sample on."""

    def __init__(self, maxlen: int = 1000, max_age: float | None = None) -> None:
        if maxlen < 1:
            raise CalibrationError(f"PoseBuffer maxlen={maxlen}: must be >= 1")
        if max_age is not None and not max_age > 0:
            raise CalibrationError(f"PoseBuffer max_age={max_age!r}: must be > 0")
        self.maxlen = maxlen
        self.max_age = max_age
        self._times: list[float] = []
        self._poses: list[EgoPose] = []
        self._start = 0  # logical content is [_start:]; compacted lazily so add() is amortised O(1)

    def __len__(self) -> int:
        return len(self._poses) - self._start

    def clear(self) -> None:
        """Drop every sample (the node calls this when time jumps backwards, e.g. a bag loop)."""
        self._times, self._poses, self._start = [], [], 0

    def add(self, pose: EgoPose) -> bool:
        """Append ``pose``; return False (and store nothing) when its stamp is before the newest one.

        A sample with the newest stamp replaces it (duplicate message). Non-finite values raise
        CalibrationError. The oldest samples are dropped beyond ``maxlen`` and beyond ``max_age``.
        """
        if not all(math.isfinite(v) for v in (pose.t, pose.x, pose.y, pose.yaw)):
            raise CalibrationError(f"pose {pose!r}: non-finite field")
        if len(self) and pose.t <= self._times[-1]:
            if pose.t < self._times[-1]:
                return False
            self._poses[-1] = pose
            return True
        self._times.append(float(pose.t))
        self._poses.append(pose)
        if len(self) > self.maxlen:
            self._start += 1
        if self.max_age is not None:
            self._start = bisect.bisect_left(self._times, pose.t - self.max_age, self._start)
        if self._start >= max(self.maxlen, len(self._times) // 2):  # compact, amortised O(1)
            del self._times[:self._start], self._poses[:self._start]
            self._start = 0
        return True

    @property
    def span(self) -> tuple[float, float] | None:
        """(oldest, newest) stamp in s, or None when empty."""
        return (self._times[self._start], self._times[-1]) if len(self) else None

    def poses(self) -> list[EgoPose]:
        """The buffered samples, oldest first (a copy)."""
        return self._poses[self._start:]

    def at(self, t: float, max_extrapolation: float = 0.0,
           extrapolate: Literal["linear", "hold"] = "linear") -> EgoPose:
        """Pose at stamp ``t`` (s); same rules and errors as :func:`interpolate_pose`."""
        return _interp_sorted(self._times, self._poses, self._start, len(self._poses), float(t),
                              max_extrapolation, extrapolate)


@dataclass(frozen=True)
class CameraModel:
    """Pinhole camera on base_link: intrinsics fx, fy, cx, cy (px), image size (px), mount height above the
    ground (m), pitch (rad, positive looking down, |pitch| < pi/2), forward/left mount offset (m)."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    mount_height: float
    pitch: float
    mount_x: float = 0.0
    mount_y: float = 0.0

    def __post_init__(self) -> None:
        if not (self.fx > 0 and self.fy > 0 and self.width > 0 and self.height > 0):
            raise CalibrationError(f"CameraModel: fx, fy, width, height must be > 0 in {self!r}")
        if not self.mount_height > 0:
            raise CalibrationError(f"CameraModel.mount_height={self.mount_height!r}: must be > 0 m")
        if not abs(self.pitch) < math.pi / 2:
            raise CalibrationError(f"CameraModel.pitch={self.pitch!r}: must be in (-pi/2, pi/2) rad")

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float, mount_height: float, pitch: float,
                 mount_x: float = 0.0, mount_y: float = 0.0) -> CameraModel:
        """Ideal camera: fx = fy = (width/2) / tan(hfov/2) (square pixels), cx = width/2, cy = height/2
        (the image centre in continuous pixel coordinates)."""
        if not 0.0 < hfov_deg < 180.0:
            raise CalibrationError(f"from_fov hfov_deg={hfov_deg!r}: must be in (0, 180)")
        f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(f, f, width / 2.0, height / 2.0, width, height, mount_height, pitch, mount_x, mount_y)

    @classmethod
    def from_k(cls, k: Sequence[float], width: int, height: int, mount_height: float, pitch: float,
               mount_x: float = 0.0, mount_y: float = 0.0) -> CameraModel:
        """From a row-major 3x3 intrinsic matrix (CameraInfo.k: fx 0 cx / 0 fy cy / 0 0 1)."""
        kk = np.asarray(k, dtype=np.float64).reshape(3, 3)
        return cls(float(kk[0, 0]), float(kk[1, 1]), float(kk[0, 2]), float(kk[1, 2]), width, height,
                   mount_height, pitch, mount_x, mount_y)

    @property
    def horizon_row(self) -> float:
        """Image row (px) of the horizon: cy - fy * tan(pitch). Rows at or above it never reach the ground."""
        return self.cy - self.fy * math.tan(self.pitch)


def azimuth(u: np.ndarray, cam: CameraModel) -> np.ndarray:
    """Paper bearing (rad) of image column ``u`` (px) from the forward axis, positive left: atan((cx-u)/fx).

    Exact for the ground foot point only with zero pitch and zero lateral offset; see :func:`ground_points`.
    """
    return np.arctan((cam.cx - np.asarray(u, dtype=np.float64)) / cam.fx)


def ground_points(v_bottom: np.ndarray, u: np.ndarray, cam: CameraModel) -> np.ndarray:
    """Foot points (..., 2) in base_link (x forward, y left, m, origin on the ground under base_link).

    The ray through pixel (u, v) is intersected with the ground plane z = 0 from the camera at
    (mount_x, mount_y, mount_height); rows at or above the horizon give NaN points.
    """
    a = (np.asarray(u, dtype=np.float64) - cam.cx) / cam.fx
    b = (np.asarray(v_bottom, dtype=np.float64) - cam.cy) / cam.fy
    a, b = np.broadcast_arrays(a, b)
    sp, cp = math.sin(cam.pitch), math.cos(cam.pitch)
    down = sp + b * cp  # downward component of the ray (optical z + a*x + b*y in base_link)
    hit = down > 1e-12
    s = np.where(hit, cam.mount_height / np.where(hit, down, 1.0), np.nan)
    return np.stack([cam.mount_x + s * (cp - b * sp), cam.mount_y - s * a], axis=-1)


def ground_distance(v_bottom: np.ndarray, u: np.ndarray, cam: CameraModel) -> np.ndarray:
    """Ground-plane distance (m) from the base_link origin to the foot point at column u, bottom row v (px).

    Rows at or above the horizon give +inf (beyond any safe distance).
    """
    p = ground_points(v_bottom, u, cam)
    d = np.hypot(p[..., 0], p[..., 1])
    return np.where(np.isnan(d), np.inf, d)


def _per_box(values: np.ndarray | float | Sequence[float], n: int, cols: int, name: str) -> np.ndarray:
    """``values`` broadcast to (n,) (cols 1) or (n, cols); NaN = unknown; CalibrationError for a bad shape or a
    finite value <= 0."""
    v = np.asarray(values, dtype=np.float64)
    shape = (n,) if cols == 1 else (n, cols)
    try:
        v = np.broadcast_to(v, shape)
    except ValueError:
        raise CalibrationError(f"{name}: shape {v.shape} does not fit {n} boxes (expected {shape} or one value"
                               f"{'' if cols == 1 else f' of {cols}'})") from None
    if (v[np.isfinite(v)] <= 0).any() or np.isinf(v).any():
        raise CalibrationError(f"{name}: every value must be > 0 m and finite, or NaN for unknown")
    return v


def world_positions_and_distances(boxes_tlwh: np.ndarray, cam: CameraModel, pose: EgoPose,
                                  bearing: Literal["exact", "paper"] = "exact",
                                  heights_m: np.ndarray | float | None = None,
                                  footprints_m: np.ndarray | Sequence[float] | None = None,
                                  ) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. 2-3: odom-frame foot points (N, 2) in m and their distances d (N,) in m from base_link.

    x = x_ego + d cos(yaw + theta), y = y_ego + d sin(yaw + theta), with d and theta measured from the
    base_link origin to the foot point (x_left + w/2, y_top + h) of each tlwh box. ``bearing="exact"``
    takes theta from the ground intersection (equals :func:`azimuth` for zero pitch and zero mount_y);
    ``"paper"`` uses :func:`azimuth` literally. Boxes whose bottom is at/above the horizon: d = inf, NaN rows.

    Optional class size priors (:mod:`stmot_ros.core.ground_position`; None, the default, is eqs. 2-3 alone):
    ``heights_m`` (one value or (N,), m; NaN = unknown) places a box by its height instead of its foot
    (:func:`~stmot_ros.core.ground_position.height_ground_points`), which needs no flat ground and no uncut
    foot; ``footprints_m`` ((2,) or (N, 2) length, width m; NaN = unknown) moves the point from the near side
    of the footprint to its centre (:func:`~stmot_ros.core.ground_position.footprint_centres`).
    """
    if bearing not in ("exact", "paper"):
        raise CalibrationError(f"bearing={bearing!r}: expected 'exact' or 'paper'")
    b = np.asarray(boxes_tlwh, dtype=np.float64).reshape(-1, 4)
    u, v = b[:, 0] + b[:, 2] / 2.0, b[:, 1] + b[:, 3]
    g = ground_points(v, u, cam)
    if heights_m is not None or footprints_m is not None:
        if heights_m is not None:
            hp = gp.height_ground_points(b, _per_box(heights_m, len(b), 1, "heights_m"), cam)
            g = np.where(np.isfinite(hp).all(axis=1, keepdims=True), hp, g)
        if footprints_m is not None:
            g = gp.footprint_centres(g, b, _per_box(footprints_m, len(b), 2, "footprints_m"), cam)
    d = np.hypot(g[:, 0], g[:, 1])
    theta = np.arctan2(g[:, 1], g[:, 0]) if bearing == "exact" else azimuth(u, cam)
    ang = pose.yaw + theta
    pos = np.stack([pose.x + d * np.cos(ang), pose.y + d * np.sin(ang)], axis=1)
    return pos, np.where(np.isnan(d), np.inf, d)


def world_positions(boxes_tlwh: np.ndarray, cam: CameraModel, pose: EgoPose,
                    bearing: Literal["exact", "paper"] = "exact") -> np.ndarray:
    """Odom-frame foot points (N, 2), m, of tlwh boxes; see :func:`world_positions_and_distances`."""
    return world_positions_and_distances(boxes_tlwh, cam, pose, bearing)[0]


def within_safe_distance(distances: np.ndarray, safe_distance: float) -> np.ndarray:
    """Boolean mask d <= safe_distance (m); inf and NaN distances are outside."""
    if not (math.isfinite(safe_distance) and safe_distance > 0):
        raise CalibrationError(f"safe_distance={safe_distance!r}: must be a finite value > 0 m")
    d = np.asarray(distances, dtype=np.float64)
    return np.isfinite(d) & (d <= safe_distance)


def interpolate_crossing(t0: float, p0: Sequence[float], t1: float, p1: Sequence[float],
                         ego0: EgoPose, ego1: EgoPose, safe_distance: float) -> float:
    """Stamp (s) in [t0, t1] at which an object's distance from base_link crosses ``safe_distance`` (m):
    ``t0 + crossing_fraction(...) * (t1 - t0)``. CalibrationError unless t1 > t0 (and as
    :func:`crossing_fraction`)."""
    if not t1 > t0:
        raise CalibrationError(f"interpolate_crossing: t1={t1!r} must be after t0={t0!r}")
    return float(t0 + crossing_fraction(p0, p1, ego0, ego1, safe_distance) * (t1 - t0))


def crossing_fraction(p0: Sequence[float], p1: Sequence[float], ego0: EgoPose, ego1: EgoPose,
                      safe_distance: float) -> float:
    """Eq. 1: the fraction s in [0, 1] of the way from (p0, ego0) to (p1, ego1) at which the object's distance
    from base_link crosses ``safe_distance`` (m).

    p0, p1: object odom positions (m) at the two stamps; ego0, ego1: vehicle poses there. The object's
    position relative to the vehicle is interpolated linearly and |r(s)| = safe_distance solved exactly (for
    purely radial motion this equals interpolating the distance); the crossing point is then p0 + s (p1 - p0),
    the paper's linear interpolation of the target's coordinates. The two distances must lie on opposite sides
    of (or on) the circle, else CalibrationError.
    """
    r0 = np.asarray(p0, dtype=np.float64)[:2] - (ego0.x, ego0.y)
    r1 = np.asarray(p1, dtype=np.float64)[:2] - (ego1.x, ego1.y)
    f0, f1 = float(r0 @ r0) - safe_distance ** 2, float(r1 @ r1) - safe_distance ** 2
    if f0 == 0.0:
        return 0.0
    if f1 == 0.0:
        return 1.0
    if (f0 < 0) == (f1 < 0):
        raise CalibrationError(f"safe-distance crossing: distances {math.sqrt(f0 + safe_distance ** 2):.3f} m and "
                               f"{math.sqrt(f1 + safe_distance ** 2):.3f} m do not bracket {safe_distance} m")
    dr = r1 - r0  # |r0 + s dr|^2 = R^2  ->  A s^2 + B s + f0 = 0, exactly one root in (0, 1)
    a_, b_ = float(dr @ dr), 2.0 * float(r0 @ dr)
    disc = math.sqrt(max(b_ * b_ - 4.0 * a_ * f0, 0.0))
    s = (-b_ + disc) / (2 * a_) if f0 < 0 else (-b_ - disc) / (2 * a_)  # leaving: larger root; entering: smaller
    return min(max(s, 0.0), 1.0)
