"""Ego motion for ``/odom``: stationary, or interpolated from a CSV of poses.

CSV: columns ``t,x,y,yaw`` (a header line naming them is optional), ``t`` in seconds since the first frame
(frame k is at ``(k - 1) / fps``), ``x``, ``y`` in metres in ``odom``, ``yaw`` in rad; ``t`` strictly
increasing and covering every frame (no extrapolation). Poses between samples are interpolated linearly, yaw on
the short arc (``stmot_ros.core.calibration.PoseBuffer``). The twist is the finite
difference between consecutive frames (forward, backward at the last frame), in ``base_link``.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from stmot_ros.bags.errors import BagError
from stmot_ros.core.calibration import CalibrationError, EgoPose, PoseBuffer, wrap_angle

_COLUMNS = ("t", "x", "y", "yaw")


def read_odom_csv(path: Path | str) -> np.ndarray:
    """(N, 4) float64 rows (t, x, y, yaw); BagError naming ``file:line`` for a bad row."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8-sig").split("\n")
    except (OSError, UnicodeDecodeError) as e:
        raise BagError(f"{path}: cannot read odometry CSV: {e}") from e
    rows: list[list[float]] = []
    for lineno, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [s.strip() for s in line.split(",")]
        if not rows and [s.lower() for s in fields] == list(_COLUMNS):
            continue
        if len(fields) != 4:
            raise BagError(f"{path}:{lineno}: expected 4 columns t,x,y,yaw, got {len(fields)}")
        try:
            vals = [float(s) for s in fields]
        except ValueError:
            raise BagError(f"{path}:{lineno}: values must be numbers, got {line!r}") from None
        if not all(math.isfinite(v) for v in vals):
            raise BagError(f"{path}:{lineno}: non-finite value in {line!r}")
        if rows and vals[0] <= rows[-1][0]:
            raise BagError(f"{path}:{lineno}: t={vals[0]:g} s is not after the previous row's t={rows[-1][0]:g} s")
        rows.append(vals)
    if not rows:
        raise BagError(f"{path}: no odometry rows (expected columns t,x,y,yaw)")
    return np.array(rows, dtype=np.float64)


def frame_poses(samples: np.ndarray | None, times_s: np.ndarray, source: str = "odometry") -> np.ndarray:
    """(K, 6) rows (x, y, yaw, vx, vy, wz) at ``times_s`` (s since the first frame, increasing). ``samples``
    None means stationary at the origin (all zeros). BagError if a time is outside the samples' span."""
    times_s = np.asarray(times_s, dtype=np.float64)
    out = np.zeros((len(times_s), 6))
    if samples is None:
        return out
    buf = PoseBuffer(maxlen=max(1, len(samples)))
    try:
        for row in np.asarray(samples, dtype=np.float64).tolist():
            buf.add(EgoPose(*row))
        for i, t in enumerate(times_s.tolist()):
            p = buf.at(t, max_extrapolation=1e-9)
            out[i, :3] = (p.x, p.y, p.yaw)
    except CalibrationError as e:
        raise BagError(f"{source}: {e}") from e
    for i in range(len(times_s)):
        j0, j1 = (i, i + 1) if i + 1 < len(times_s) else (i - 1, i)
        if j0 < 0:
            break
        dt = times_s[j1] - times_s[j0]
        dx, dy = out[j1, 0] - out[j0, 0], out[j1, 1] - out[j0, 1]
        c, s = math.cos(out[i, 2]), math.sin(out[i, 2])
        out[i, 3] = (c * dx + s * dy) / dt
        out[i, 4] = (-s * dx + c * dy) / dt
        out[i, 5] = wrap_angle(out[j1, 2] - out[j0, 2]) / dt
    return out
