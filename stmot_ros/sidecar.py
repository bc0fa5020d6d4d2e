"""Calibration sidecars of a MOTChallenge sequence folder: a camera model and ego odometry, when present.

MOT15 has neither, so tracking it skips the time-and-space calibration. A folder written by ``stmot synth``
(or by hand) may add:

* ``scene.json`` with a ``camera`` entry ``{fx, fy, cx, cy, width, height, mount_height, pitch, mount_x,
  mount_y}`` (pixels, metres, radians; the conventions of :class:`stmot_ros.core.calibration.CameraModel`);
* ``odom.csv`` with columns ``t,x,y,yaw`` (seconds since frame 1, metres and radians in the odom frame), the
  format ``stmot convert --odom`` reads.

With both, frame k gets the camera model and the ego pose interpolated at ``(k - 1) / fps``.
"""
from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stmot_ros.core.calibration import CameraModel, EgoPose, interpolate_pose
from stmot_ros.errors import DatasetError


@dataclass(frozen=True, eq=False)
class Sidecar:
    """The camera model and odometry samples ``(N, 4)`` rows ``t, x, y, yaw`` of one sequence."""

    camera: CameraModel
    odom: np.ndarray
    fps: float

    def pose(self, frame: int) -> EgoPose | None:
        """The interpolated ego pose at 1-based ``frame``, or None outside the odometry."""
        t = (frame - 1) / self.fps
        if not self.odom[0, 0] <= t <= self.odom[-1, 0]:
            return None
        return interpolate_pose(self.odom, t)


def load_sidecar(folder: Path, fps: float) -> Sidecar | None:
    """The sidecar of ``folder``, or None when ``scene.json`` (with a camera) or ``odom.csv`` is missing."""
    scene, odom = folder / "scene.json", folder / "odom.csv"
    if not (scene.is_file() and odom.is_file()):
        return None
    try:
        cam = json.loads(scene.read_text(encoding="utf-8")).get("camera")
    except (OSError, json.JSONDecodeError) as e:
        raise DatasetError(f"{scene}: cannot read: {e}") from None
    if not isinstance(cam, dict):
        return None
    try:
        camera = CameraModel(float(cam["fx"]), float(cam["fy"]), float(cam["cx"]), float(cam["cy"]),
                             int(cam["width"]), int(cam["height"]), float(cam["mount_height"]),
                             float(cam["pitch"]), float(cam.get("mount_x", 0.0)), float(cam.get("mount_y", 0.0)))
    except (KeyError, TypeError, ValueError) as e:
        raise DatasetError(f"{scene}: camera entry invalid: {e}") from None
    rows = []
    with open(odom, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header != ["t", "x", "y", "yaw"]:
            raise DatasetError(f"{odom}:1: expected the header t,x,y,yaw, got {header}")
        for line, row in enumerate(reader, start=2):
            try:
                rows.append([float(v) for v in row])
            except ValueError:
                raise DatasetError(f"{odom}:{line}: expected four numbers, got {row}") from None
            if len(rows[-1]) != 4 or not np.isfinite(rows[-1]).all():
                raise DatasetError(f"{odom}:{line}: expected four finite numbers, got {row}")
    arr = np.array(rows).reshape(-1, 4)
    if len(arr) < 2 or not (np.diff(arr[:, 0]) > 0).all():
        raise DatasetError(f"{odom}: needs at least two rows with increasing t")
    return Sidecar(camera, arr, fps)
