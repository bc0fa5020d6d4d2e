"""An object's ground position from its box height and its class's known size, where the box foot fails.

Eqs. 2-3 (:mod:`stmot_ros.core.calibration`) place an object where the ray through its box's bottom row meets
a flat ground. Three things break that on a real road, measured against KITTI's 3D labels in
docs/calibration.md: the ground is not flat (a sidewalk or a kerb, a slope, the car pitching: the foot row of
a far object moves by pixels, its distance by metres); a box cut by the image bottom has no foot; and the foot
of a car is its *nearest* footprint corner, up to half a car length before the footprint centre that a 3D
label (and a planner) means. The functions here give the two remedies:

* :func:`height_depth`: the optical depth (m) of an object of known height H from its box height h (px),
  ``fy * H / h``. It needs neither the ground nor the foot, only an uncut box top and bottom.
* :func:`footprint_depth_extent` and :func:`centre_from_near`: from the class's footprint (length, width) and
  the box width in metres, the footprint's extent along the viewing direction, and the point half of it
  further along the ray: the footprint centre (:func:`footprint_centres`, not for boxes cut by the image
  bottom, which neither remedy mends: their visible part is shorter than the object and has no foot).

Frames and units as in :mod:`stmot_ros.core.calibration`: base_link x forward, y left (m, origin on the ground
under base_link), the camera at (mount_x, mount_y, mount_height) pitched down by ``pitch``; pixels continuous,
boxes tlwh. The box height is taken as a vertical extent seen at depth z (``h = fy * H / z``), which ignores
the pitch's foreshortening (cos(pitch) - 1 is below 0.2 % for the 3 deg of the synthetic scene).

:data:`KITTI_SIZE_PRIORS` are the medians of the KITTI tracking training labels shared with this project
(``h, w, l`` of every labelled Car, Pedestrian and Cyclist of the ten sequences).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from stmot_ros.core.calibration import CameraModel


@dataclass(frozen=True)
class SizePrior:
    """A class's typical 3D size, m: ``height`` (ground to top), footprint ``length`` (along its heading) and
    ``width``."""

    height: float
    length: float
    width: float


BORDER_MARGIN_PX = 1.0
"""A box edge this close (px) to the image edge is taken as cut by it (KITTI's boxes end at the last pixel
row, ``height - 1``, in this project's continuous coordinates)."""

KITTI_SIZE_PRIORS: dict[str, SizePrior] = {
    # medians of h, l, w over the labels of sequences 0000-0020 shared in ../shared/kitti (17750 cars,
    # 1346 pedestrians, 529 cyclists); see docs/calibration.md
    "car": SizePrior(1.50, 3.88, 1.63),
    "pedestrian": SizePrior(1.71, 0.67, 0.60),
    "cyclist": SizePrior(1.74, 1.65, 0.57),
}


def height_depth(box_height_px: np.ndarray, object_height_m: np.ndarray | float, cam: CameraModel) -> np.ndarray:
    """Optical depth (m) of an object ``object_height_m`` tall whose box is ``box_height_px`` tall: fy * H / h.

    Boxes of height <= 0 and non-finite or non-positive heights give NaN (no estimate).
    """
    h = np.asarray(box_height_px, dtype=np.float64)
    big_h = np.asarray(object_height_m, dtype=np.float64)
    h, big_h = np.broadcast_arrays(h, big_h)
    ok = (h > 0) & np.isfinite(h) & (big_h > 0) & np.isfinite(big_h)
    return np.where(ok, cam.fy * big_h / np.where(ok, h, 1.0), np.nan)


def ray_points_at_depth(u: np.ndarray, v: np.ndarray, depth: np.ndarray, cam: CameraModel) -> np.ndarray:
    """Base_link (x, y) (..., 2) of the point on the ray through pixel (u, v) at optical depth ``depth`` (m).

    The same ray geometry as :func:`stmot_ros.core.calibration.ground_points`, but the ray is cut at a known
    depth instead of at the ground plane; NaN depths give NaN points.
    """
    a = (np.asarray(u, dtype=np.float64) - cam.cx) / cam.fx
    b = (np.asarray(v, dtype=np.float64) - cam.cy) / cam.fy
    a, b, s = np.broadcast_arrays(a, b, np.asarray(depth, dtype=np.float64))
    sp, cp = math.sin(cam.pitch), math.cos(cam.pitch)
    return np.stack([cam.mount_x + s * (cp - b * sp), cam.mount_y - s * a], axis=-1)


def height_ground_points(boxes_tlwh: np.ndarray, heights_m: np.ndarray | float, cam: CameraModel) -> np.ndarray:
    """Base_link (N, 2) points of tlwh boxes from their height: the ray through the box centre, cut at
    :func:`height_depth`. NaN rows where the height is unknown (NaN) or the box is flat."""
    b = np.asarray(boxes_tlwh, dtype=np.float64).reshape(-1, 4)
    depth = height_depth(b[:, 3], heights_m, cam)
    return ray_points_at_depth(b[:, 0] + b[:, 2] / 2.0, b[:, 1] + b[:, 3] / 2.0, depth, cam)


def footprint_depth_extent(box_width_m: np.ndarray, length_m: np.ndarray | float,
                           width_m: np.ndarray | float) -> np.ndarray:
    """Extent (m) along the viewing direction of a length x width footprint whose image width spans
    ``box_width_m`` metres across it.

    A footprint turned by a from the viewing direction spans W = width cos a + length sin a across the view and
    D = length cos a + width sin a along it. W is solved for a on the branch a in [0, pi/2 - phi],
    phi = atan2(width, length), where W grows from ``width`` (seen end-on) to its maximum; W outside that range
    is clipped to it. Seen end-on D = length; side-on views read as diagonal ones (the other branch), so a car
    seen side-on gets about 2 length width / hypot(length, width) instead of its width.
    """
    w_m = np.asarray(box_width_m, dtype=np.float64)
    ln, wd = np.broadcast_arrays(np.asarray(length_m, dtype=np.float64), np.asarray(width_m, dtype=np.float64))
    r = np.hypot(ln, wd)
    phi = np.arctan2(wd, ln)
    a = np.clip(np.arcsin(np.clip(w_m / np.where(r > 0, r, 1.0), 0.0, 1.0)) - phi, 0.0, np.pi / 2 - phi)
    return ln * np.cos(a) + wd * np.sin(a)


def centre_from_near(points: np.ndarray, extra_depth: np.ndarray, cam: CameraModel) -> np.ndarray:
    """Base_link points (N, 2) moved ``extra_depth`` m (N,) further forward from the camera along their rays.

    A point at forward distance q from the camera (q = x - mount_x) becomes the point of the same ray at
    q + extra_depth. Points not ahead of the camera (q <= 0) and NaN extras are left unchanged.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    extra = np.broadcast_to(np.asarray(extra_depth, dtype=np.float64), p[:, 0].shape)
    origin = np.array([cam.mount_x, cam.mount_y])
    q = p[:, 0] - cam.mount_x
    ok = (q > 0) & np.isfinite(extra)
    scale = np.where(ok, (q + np.where(ok, extra, 0.0)) / np.where(ok, q, 1.0), 1.0)
    return origin + (p - origin) * scale[:, None]


def cut_at_bottom(boxes_tlwh: np.ndarray, cam: CameraModel, margin_px: float = BORDER_MARGIN_PX) -> np.ndarray:
    """Boolean (N,): the box's bottom is within ``margin_px`` of the image's bottom edge (the object is cut)."""
    b = np.asarray(boxes_tlwh, dtype=np.float64).reshape(-1, 4)
    return b[:, 1] + b[:, 3] >= cam.height - margin_px


def footprint_centres(points: np.ndarray, boxes_tlwh: np.ndarray, footprints_m: np.ndarray,
                      cam: CameraModel) -> np.ndarray:
    """Footprint centres (N, 2) from near points (N, 2) of tlwh boxes and footprints (N, 2) (length, width) m.

    The box width in metres is taken at the near point's depth (w_px * q / fx); the point then moves half of
    :func:`footprint_depth_extent` along its ray (:func:`centre_from_near`). NaN footprints, and boxes cut by
    the image bottom (:func:`cut_at_bottom`), are left unchanged: such a box shows only the object's top, so
    its foot or height already places it too far (on KITTI the shift then doubles the error, see
    docs/calibration.md).
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(boxes_tlwh, dtype=np.float64).reshape(-1, 4)
    fp = np.broadcast_to(np.asarray(footprints_m, dtype=np.float64), (len(p), 2))
    q = p[:, 0] - cam.mount_x
    extent = footprint_depth_extent(b[:, 2] * q / cam.fx, fp[:, 0], fp[:, 1])
    return centre_from_near(p, np.where(cut_at_bottom(b, cam), np.nan, extent / 2.0), cam)


def size_prior_arrays(labels: np.ndarray,
                      priors: dict[str, SizePrior] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per detection of class ids ``labels`` (N,): the prior height (N,) m and footprint (N, 2) (length,
    width) m of its class from ``priors`` (default :data:`KITTI_SIZE_PRIORS`), NaN where the class has none
    (that detection is placed by its foot)."""
    table = KITTI_SIZE_PRIORS if priors is None else priors
    rows = [table.get(str(label)) for label in np.asarray(labels, dtype=object).reshape(-1).tolist()]
    heights = np.array([p.height if p else np.nan for p in rows], dtype=np.float64)
    footprints = np.array([(p.length, p.width) if p else (np.nan, np.nan) for p in rows],
                          dtype=np.float64).reshape(-1, 2)
    return heights, footprints
