"""Spatial (appearance) features: colour histograms of box regions and (weighted) cosine similarity.

The spatial feature of the paper (IEEE Access 2024, "Multi-Object Tracking ... Based on Online
Spatiotemporal Feature Correlation") is the colour histogram of each box region; its similarity is the
cosine of two histograms (eq. 5), each first multiplied element-wise by the per-bin discriminative
weights that :class:`stmot_ros.core.ilda.IncrementalLDA` maintains over the tracked objects.

Design (each default chosen on the three shared MOT15 sequences by how well the cosine separates same-id from
different-id pairs of boxes; the figures are in docs/performance.md):

* each box is shrunk to its central ``inner`` fraction (default 80 % of the width, full height) to cut
  background, clipped to the image, and resized with ``cv2.INTER_AREA`` to a fixed ``patch_size`` patch
  (default 16 x 32 pixels), so the cost does not depend on image resolution or box size;
* the patch is converted to HSV (OpenCV 8-bit: H in [0, 180), S and V in [0, 256)), which separates people
  better than BGR marginals;
* ``mode="hs_v"`` (default): a joint hue x saturation histogram (``bins[0] * bins[1]`` cells) followed by
  a value histogram (``bins[2]`` cells). Hue bins are centred on red (bin 0 spans hue 0 degrees +- half a
  bin, so red does not split across the 0/360 wrap); low-saturation (grey) pixels fall into the low-S cells
  where their unstable hue hardly matters. ``mode="hsv"`` concatenates H, S and V marginals and
  ``mode="bgr"`` concatenates B, G, R marginals (both kept for comparison and tuning);
* ``stripes=2`` (default) splits the patch into an upper and a lower half (torso / legs of pedestrians)
  and stacks the two histograms, doubling D;
* the whole vector is L1-normalised (sums to 1; each stripe sums to ``1 / stripes``); a box that is
  degenerate (w or h <= 0, non-finite) or entirely outside the image gives an all-zero row.

The cost is dominated by the one ``cv2.resize`` per box.
"""
from __future__ import annotations

import cv2
import numpy as np

from stmot_ros.errors import StmotError

MODES = ("hs_v", "hsv", "bgr")


class AppearanceError(StmotError, ValueError):
    """An argument of an appearance function has the wrong shape, type or range."""


def histogram_dim(bins: tuple[int, int, int] = (8, 4, 4), mode: str = "hs_v", stripes: int = 2) -> int:
    """Length D of the vectors :func:`color_histograms` returns for these settings."""
    b0, b1, b2 = bins
    per_stripe = b0 * b1 + b2 if mode == "hs_v" else b0 + b1 + b2
    return per_stripe * stripes


def _check_args(image_bgr: np.ndarray, boxes: np.ndarray, bins: tuple[int, int, int], patch_size: tuple[int, int],
                inner: tuple[float, float], mode: str, stripes: int) -> None:
    if image_bgr.ndim != 3 or image_bgr.shape[2] != 3 or image_bgr.dtype != np.uint8:
        raise AppearanceError(f"color_histograms: image_bgr must be uint8 (H, W, 3), got {image_bgr.dtype} "
                              f"{image_bgr.shape}")
    if boxes.ndim != 2 or boxes.shape[1] != 4:
        raise AppearanceError(f"color_histograms: boxes_tlwh must be (N, 4) tlwh, got shape {boxes.shape}")
    if mode not in MODES:
        raise AppearanceError(f"color_histograms: mode must be one of {MODES}, got {mode!r}")
    if len(bins) != 3 or any(int(b) < 1 or int(b) > 256 for b in bins) or (mode != "bgr" and bins[0] > 180):
        raise AppearanceError(f"color_histograms: bins must be 3 ints in [1, 256] (hue <= 180), got {bins}")
    pw, ph = patch_size
    if pw < 1 or ph < 1 or stripes < 1 or ph % stripes:
        raise AppearanceError(f"color_histograms: patch_size (w, h)={patch_size} must be positive with h "
                              f"divisible by stripes={stripes}")
    if not all(0.0 < f <= 1.0 for f in inner):
        raise AppearanceError(f"color_histograms: inner fractions must be in (0, 1], got {inner}")


def _snap_axis(lo: np.ndarray, hi: np.ndarray, p: int, limit: int) -> tuple[np.ndarray, np.ndarray]:
    """Resize [lo, hi) about its centre to the nearest multiple of p that fits in [0, limit)."""
    length = hi - lo
    new = np.maximum(np.rint(length / p).astype(np.int64), 1) * p
    new = np.where(new > limit, new - p, new)
    lo2 = np.clip(lo + (length - new) // 2, 0, limit - new)
    return lo2, lo2 + new


def _crop_windows(boxes: np.ndarray, inner: tuple[float, float], patch_size: tuple[int, int], width: int,
                  height: int) -> np.ndarray:
    """Integer pixel windows (x0, y0, x1, y1), half-open, of the central ``inner`` part clipped to the image.

    Windows at least 3 patches wide and high are snapped (about their centre, by at most half a patch per
    axis) to integer multiples of ``patch_size``: cv2.INTER_AREA then takes its exact integer-ratio path
    (cheaper for large boxes, and every patch pixel averages the same number of image pixels).
    Rows with x1 <= x0 or y1 <= y0 (degenerate or outside boxes) are the invalid ones."""
    x, y, w, h = (boxes[:, i] for i in range(4))
    cx, cy = x + 0.5 * w, y + 0.5 * h
    hw, hh = 0.5 * w * inner[0], 0.5 * h * inner[1]
    with np.errstate(invalid="ignore"):
        win = np.stack([cx - hw, cy - hh, cx + hw, cy + hh], axis=1)
        bad = ~np.isfinite(win).all(axis=1) | ~(w > 0) | ~(h > 0)
    win[bad] = 0.0
    win = np.rint(win)
    win[:, [0, 2]] = np.clip(win[:, [0, 2]], 0, width)
    win[:, [1, 3]] = np.clip(win[:, [1, 3]], 0, height)
    win = win.astype(np.int64)
    pw, ph = patch_size
    big = (win[:, 2] - win[:, 0] >= 3 * pw) & (win[:, 3] - win[:, 1] >= 3 * ph)
    if big.any():
        win[big, 0], win[big, 2] = _snap_axis(win[big, 0], win[big, 2], pw, width)
        win[big, 1], win[big, 3] = _snap_axis(win[big, 1], win[big, 3], ph, height)
    return win


def color_histograms(image_bgr: np.ndarray, boxes_tlwh: np.ndarray, bins: tuple[int, int, int] = (8, 4, 4),
                     patch_size: tuple[int, int] = (16, 32), inner: tuple[float, float] = (0.8, 1.0),
                     mode: str = "hs_v", stripes: int = 2) -> np.ndarray:
    """L1-normalised colour histograms of box regions.

    Args:
        image_bgr: uint8 BGR image (H, W, 3) as OpenCV decodes it.
        boxes_tlwh: (N, 4) boxes (x_left, y_top, width, height) in pixels; any float dtype.
        bins: bin counts of the three channels: (hue, saturation, value) for the HSV modes, (B, G, R) for
            ``"bgr"``. Hue bins are centred on red.
        patch_size: (width, height) in pixels of the patch every crop is resized to (cv2.INTER_AREA).
        inner: (width, height) fractions of the box kept around its centre before cropping.
        mode: ``"hs_v"`` joint H x S + V marginal (D = b0*b1 + b2), ``"hsv"`` H, S, V marginals
            (D = b0 + b1 + b2) or ``"bgr"`` B, G, R marginals.
        stripes: number of horizontal bands (1 = whole box, 2 = upper / lower body, the default) whose
            histograms are stacked top to bottom; D is multiplied by ``stripes`` (default D = 2 * 36 = 72).

    Returns:
        (N, D) float32, each row summing to 1, or all zeros for a degenerate / fully outside box
        (D = :func:`histogram_dim`).
    """
    boxes = np.asarray(boxes_tlwh, dtype=np.float64)
    if boxes.size == 0:
        boxes = boxes.reshape(0, 4)
    bins = tuple(int(b) for b in bins)
    patch_size = (int(patch_size[0]), int(patch_size[1]))
    inner = (float(inner[0]), float(inner[1]))
    _check_args(image_bgr, boxes, bins, patch_size, inner, mode, stripes)
    n, dim = len(boxes), histogram_dim(bins, mode, stripes)
    if n == 0:
        return np.zeros((0, dim), np.float32)
    pw, ph = patch_size
    win = _crop_windows(boxes, inner, patch_size, image_bgr.shape[1], image_bgr.shape[0])
    valid = (win[:, 2] > win[:, 0]) & (win[:, 3] > win[:, 1])
    patches = np.zeros((n, ph, pw, 3), np.uint8)
    for i in np.flatnonzero(valid):
        x0, y0, x1, y1 = win[i]
        patches[i] = cv2.resize(image_bgr[y0:y1, x0:x1], (pw, ph), interpolation=cv2.INTER_AREA)
    if mode != "bgr":  # one cvtColor call for all patches stacked vertically
        patches = cv2.cvtColor(patches.reshape(n * ph, pw, 3), cv2.COLOR_BGR2HSV).reshape(n, ph, pw, 3)
    chans = patches.astype(np.int32)
    b0, b1, b2 = bins
    c0, c1, c2 = chans[..., 0], chans[..., 1], chans[..., 2]
    if mode == "bgr":
        i0 = (c0 * b0) >> 8
    else:  # hue in [0, 180); bin k is centred on k * 180 / b0, so red (0 / 180) sits in bin 0
        i0 = ((2 * c0 * b0 + 180) // 360) % b0
    i1, i2 = (c1 * b1) >> 8, (c2 * b2) >> 8
    if mode == "hs_v":
        parts = [i0 * b1 + i1, b0 * b1 + i2]
    else:
        parts = [i0, b0 + i1, b0 + b1 + i2]
    per_stripe = dim // stripes
    stripe = (np.arange(ph) * stripes // ph)[None, :, None]          # (1, ph, 1): band of each patch row
    offset = np.arange(n)[:, None, None] * dim + stripe * per_stripe  # (n, ph, 1)
    idx = np.concatenate([(p + offset).ravel() for p in parts])
    hist = np.bincount(idx, minlength=n * dim).reshape(n, dim).astype(np.float32)
    hist /= np.float32(len(parts) * ph * pw)
    hist[~valid] = 0.0
    return hist


def cosine_similarity(a: np.ndarray, b: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Pairwise cosine similarity (paper eq. 5) of feature rows, optionally after per-dimension weighting.

    Args:
        a: (N, D) features (e.g. colour histograms of tracks).
        b: (M, D) features (e.g. colour histograms of detections).
        weights: optional (D,) per-dimension weights w; the similarity is then cos(a * w, b * w), e.g. with
            :meth:`stmot_ros.core.ilda.IncrementalLDA.feature_weights`.

    Returns:
        (N, M) float64 in [-1, 1] ([0, 1] for non-negative features and weights); a pair involving a zero
        vector (after weighting) has similarity 0.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise AppearanceError(f"cosine_similarity: a (N, D) and b (M, D) must share D, got {a.shape}, {b.shape}")
    if weights is not None:
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (a.shape[1],):
            raise AppearanceError(f"cosine_similarity: weights must be ({a.shape[1]},), got {w.shape}")
        a, b = a * w, b * w
    na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    inv_a = np.divide(1.0, na, out=np.zeros_like(na), where=na > 0)
    inv_b = np.divide(1.0, nb, out=np.zeros_like(nb), where=nb > 0)
    sim = (a * inv_a[:, None]) @ (b * inv_b[:, None]).T
    return np.clip(sim, -1.0, 1.0)
