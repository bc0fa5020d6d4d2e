"""Camera motion from the image, for a moving camera without odometry (beyond the paper).

Where there is no odometry (a hand-held or vehicle camera recorded without poses), the camera's own motion
between two frames is estimated from the images, as BoT-SORT's global motion compensation does: corners of the
previous frame (outside its detection boxes, which move on their own) are followed into the current frame by
pyramidal Lucas-Kanade optical flow (three levels), and a similarity transform (rotation, uniform scale,
translation) is fitted to the pairs with RANSAC. Both run on a grey copy of the frame scaled down to ``width``
pixels. The transform maps the previous frame's pixels to the current frame's; the tracker applies it to the
Kalman-predicted boxes (centres, sizes and velocities), so what remains for the filter is the objects' own
motion. With too few corners followed (a blank or changed scene) no transform is given, and the prediction is
left as it is.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

MAX_CORNERS = 150
MIN_PAIRS = 12  # fewer followed corners than this: no estimate
EDGE_TOLERANCE = 1e-6  # px: a box edge this close to a pixel boundary is on it


@dataclass(frozen=True, eq=False)
class CameraMotion:
    """The camera's motion since the last frame, as estimated from the images: ``transform`` (2, 3) from the
    previous frame's pixels to this frame's, or None when no estimate could be made."""

    transform: np.ndarray | None


class ImageMotion:
    """Frame-to-frame camera motion from consecutive images (one instance per stream)."""

    def __init__(self, width: int) -> None:
        self.width = width
        self.reset()

    def reset(self) -> None:
        """Forget the previous image: the next estimate has nothing to compare with (the caller skipped a
        frame, so the image kept would not be the one before the next)."""
        self._prev: np.ndarray | None = None
        self._prev_mask: np.ndarray | None = None

    def estimate(self, image: np.ndarray, boxes: np.ndarray) -> np.ndarray | None:
        """The 2x3 transform from the previous image's pixels to ``image``'s (BGR, full resolution), or None
        for the first image, a size change, an empty image or too few corners; ``boxes`` (N, 4) tlwh px are
        this image's detections, kept out of the next estimate's corners. An image narrower than ``width`` is
        used at its own size (never scaled up)."""
        if image.ndim < 2 or image.shape[0] < 2 or image.shape[1] < 2:
            self.reset()
            return None
        scale = min(1.0, self.width / image.shape[1])
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
        size = (max(1, round(image.shape[1] * scale)), max(1, round(image.shape[0] * scale)))
        small = grey if scale == 1.0 else cv2.resize(grey, size, interpolation=cv2.INTER_AREA)
        prev, prev_mask = self._prev, self._prev_mask
        self._prev, self._prev_mask = small, _outside(small.shape, boxes * scale)
        if prev is None or prev.shape != small.shape:
            return None
        corners = cv2.goodFeaturesToTrack(prev, MAX_CORNERS, 0.01, max(3.0, small.shape[1] / 64), mask=prev_mask,
                                          blockSize=3)
        if corners is None or len(corners) < MIN_PAIRS:
            return None
        moved, status, _ = cv2.calcOpticalFlowPyrLK(prev, small, corners, None, winSize=(11, 11), maxLevel=2)
        ok = status.ravel() == 1
        if ok.sum() < MIN_PAIRS:
            return None
        transform, inliers = cv2.estimateAffinePartial2D(corners[ok], moved[ok], method=cv2.RANSAC,
                                                         ransacReprojThreshold=1.0)
        if transform is None or inliers is None or int(inliers.sum()) < MIN_PAIRS:
            return None
        transform[:, 2] /= scale  # the translation back in full-resolution pixels
        return transform


def corner_motion(transform: np.ndarray, width: int, height: int) -> float:
    """The largest displacement (px) of a corner of a ``width`` x ``height`` image by ``transform`` (2, 3)."""
    corners = np.array([[0.0, 0.0, 1.0], [width, 0.0, 1.0], [0.0, height, 1.0], [width, height, 1.0]])
    moved = corners @ np.asarray(transform, dtype=np.float64).T - corners[:, :2]
    return float(np.hypot(moved[:, 0], moved[:, 1]).max())


def is_still(transform: np.ndarray, width: int, height: int, fraction: float) -> bool:
    """Whether ``transform`` (2, 3) moves no corner of a ``width`` x ``height`` image by more than ``fraction``
    of the height: a camera that stands still (a fixed or a parked one) shifts its image by a few hundredths of
    a percent per frame in the estimate, a camera on a moving car by one to five percent (docs/results.md).
    A ``fraction`` of 0 (or less) is never still."""
    return fraction > 0 and corner_motion(transform, width, height) <= fraction * height


def apply(mean: np.ndarray, transform: np.ndarray) -> np.ndarray:
    """Kalman means (N, 8) (centre x, y, width, height and their velocities, px) under the 2x3 similarity
    ``transform``: centres mapped, velocities rotated and scaled, sizes scaled. Returns a new array; the
    covariances are left as they are, as the odometry's compensation leaves them
    (:mod:`~stmot_ros.core.ego_motion`)."""
    out = np.array(mean, dtype=np.float64, copy=True)
    if not len(out):
        return out
    m, t = transform[:, :2], transform[:, 2]
    s = float(np.sqrt(abs(np.linalg.det(m))))
    out[:, 0:2] = out[:, 0:2] @ m.T + t
    out[:, 4:6] = out[:, 4:6] @ m.T
    out[:, 2:4] *= s
    out[:, 6:8] *= s
    return out


def _outside(shape: tuple[int, ...], boxes: np.ndarray) -> np.ndarray:
    """uint8 mask of ``shape`` (H, W): 255 outside every box (tlwh px at that scale), 0 on every pixel a box
    covers. Edges within :data:`EDGE_TOLERANCE` of a pixel boundary count as on it, so that a box that went
    through a message (centre and size as floats) masks the same pixels as the box it came from."""
    mask = np.full(shape[:2], 255, dtype=np.uint8)
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    b = b[np.isfinite(b).all(axis=1)]  # a box that is not one masks nothing
    lo = np.floor(b[:, :2] + EDGE_TOLERANCE).astype(np.int64)
    hi = np.ceil(b[:, :2] + b[:, 2:] - EDGE_TOLERANCE).astype(np.int64)
    for (x0, y0), (x1, y1) in zip(np.maximum(lo, 0), hi):
        mask[y0:max(y0, y1), x0:max(x0, x1)] = 0
    return mask
