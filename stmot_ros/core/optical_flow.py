"""Temporal feature model: Horn-Schunck optical flow summarised per box as a Histogram of Optical Flow (HOF).

Pipeline, once per frame::

    grey = to_flow_grey(image_bgr, width=160)                  # float32 (h, w), 0..1, fixed working width
    flow = horn_schunck(prev_grey, grey, alpha=0.1, iterations=20, init=prev_flow)
    field = FlowField.from_flow(flow, grid_scale(image_bgr.shape, grey.shape), bins=8)
    hofs = field.hof(boxes_tlwh)                              # (N, bins) float32, rows sum to 1
    sims = bhattacharyya_similarity(hofs_a, hofs_b, sigma=0.3)  # (N, M) float64 in [0, 1]

Units and conventions:

* The *grid* is the downscaled grey image. ``flow[..., 0] = u`` (right) and ``flow[..., 1] = v`` (down) are in
  grid pixels per frame; ``FlowField.mean_flow`` converts to full-resolution pixels per frame with ``scale``.
* Direction: ``angle = atan2(v, u)`` mapped into [0, 2*pi) with image axes (u right, v down), so 0 = right,
  pi/2 = down, pi = left, 3*pi/2 = up.
* HOF bins: ``bins`` equal bins over [0, 2*pi); bin k is *centred* on direction 2*pi*k/bins. Each pixel's flow
  magnitude is split by linear interpolation between the two nearest bin centres (circularly), which avoids
  the quantisation jumps of hard assignment: right -> bin 0, down -> bin bins/4 (bins divisible by 4).
* Boxes are float64 (N, 4) tlwh in full-resolution pixels; they are mapped to the grid and clipped to it.

Readings of the paper (docs/fidelity.md): Horn-Schunck runs ``iterations`` per frame warm-started from the
previous frame's flow; eq. 6's Bhattacharyya distance is the Hellinger form sqrt(1 - sum sqrt(p q)), and its
Gaussian has no 1 / (sqrt(2 pi) sigma) prefactor.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from stmot_ros.errors import StmotError

__all__ = [
    "FlowError",
    "FlowField",
    "bhattacharyya_similarity",
    "grid_scale",
    "horn_schunck",
    "to_flow_grey",
]

# Horn-Schunck neighbourhood average: u_bar = filter2D(u, _HS_AVERAGE) (weights sum to 1).
_HS_AVERAGE = np.array([[1 / 12, 1 / 6, 1 / 12], [1 / 6, 0.0, 1 / 6], [1 / 12, 1 / 6, 1 / 12]], np.float32)
# Horn-Schunck 2x2x2 cube differences, applied (correlation, anchor top-left) to prev+curr or curr-prev.
_HS_DX = np.array([[-0.25, 0.25], [-0.25, 0.25]], np.float32)
_HS_DY = np.array([[-0.25, -0.25], [0.25, 0.25]], np.float32)
_HS_DT = np.full((2, 2), 0.25, np.float32)
_BORDER = cv2.BORDER_REPLICATE


class FlowError(StmotError, ValueError):
    """An image, flow field, box array or parameter passed to the optical-flow model is invalid."""


def to_flow_grey(image_bgr: np.ndarray, width: int) -> np.ndarray:
    """Grey working image for the flow: float32 (h, width) with values 0..1, aspect ratio kept.

    ``image_bgr`` is uint8 BGR (H, W, 3) as OpenCV decodes it (a uint8 grey (H, W) image is accepted too).
    ``h = max(1, round(H * width / W))``. Uses ``cv2.cvtColor`` then ``cv2.resize`` with ``INTER_AREA``.
    """
    if image_bgr.ndim not in (2, 3) or image_bgr.size == 0:
        raise FlowError(f"to_flow_grey: expected an (H, W, 3) BGR or (H, W) grey image, got {image_bgr.shape}")
    if width < 1:
        raise FlowError(f"to_flow_grey: width must be >= 1, got {width}")
    grey = image_bgr if image_bgr.ndim == 2 else cv2.cvtColor(image_bgr, cv2.COLOR_BGR2GRAY)
    full_h, full_w = grey.shape
    height = max(1, int(round(full_h * width / full_w)))
    small = cv2.resize(grey, (int(width), height), interpolation=cv2.INTER_AREA)
    scale = 1.0 / 255.0 if small.dtype == np.uint8 else 1.0
    return small.astype(np.float32) * np.float32(scale)


def grid_scale(full_shape: tuple[int, ...], grid_shape: tuple[int, ...]) -> tuple[float, float]:
    """(sx, sy): full-resolution pixels per grid pixel along x and y, from image shapes (H, W[, C])."""
    return float(full_shape[1]) / float(grid_shape[1]), float(full_shape[0]) / float(grid_shape[0])


def horn_schunck(
    prev: np.ndarray,
    curr: np.ndarray,
    alpha: float,
    iterations: int,
    init: np.ndarray | None = None,
) -> np.ndarray:
    """Horn-Schunck optical flow from ``prev`` to ``curr``: float32 (H, W, 2) = (u, v) in pixels per frame.

    ``prev`` and ``curr`` are grey (H, W) images, ideally float32 0..1 from :func:`to_flow_grey`. Gradients are
    the classic Horn-Schunck 2x2x2 cube averages of first differences (estimated at the cube centre, i.e. half a
    pixel right/down of each pixel; replicated border). ``alpha`` is the smoothness weight in intensity units
    of the input (for 0..1 images at 160 px width, 0.1 is a good default; smaller follows fine texture,
    larger smooths more); the update is the classic Jacobi scheme
    ``u = u_bar - Ix (Ix u_bar + Iy v_bar + It) / (alpha^2 + Ix^2 + Iy^2)`` (and likewise v) repeated
    ``iterations`` times, with u_bar the 3x3 Horn-Schunck neighbour average. ``init`` (H, W, 2), e.g. the
    previous frame's flow, warm-starts the iteration; otherwise it starts from zero flow.
    """
    if prev.ndim != 2 or prev.shape != curr.shape or prev.shape[0] < 2 or prev.shape[1] < 2:
        raise FlowError(f"horn_schunck: prev {prev.shape} and curr {curr.shape} must be equal 2-D (>= 2x2)")
    if not alpha > 0.0:
        raise FlowError(f"horn_schunck: alpha must be > 0, got {alpha}")
    if iterations < 0:
        raise FlowError(f"horn_schunck: iterations must be >= 0, got {iterations}")
    p = np.asarray(prev, np.float32)
    c = np.asarray(curr, np.float32)
    both = p + c
    ix = cv2.filter2D(both, -1, _HS_DX, anchor=(0, 0), borderType=_BORDER)
    iy = cv2.filter2D(both, -1, _HS_DY, anchor=(0, 0), borderType=_BORDER)
    it = cv2.filter2D(c - p, -1, _HS_DT, anchor=(0, 0), borderType=_BORDER)
    inv = 1.0 / (np.float32(alpha) ** 2 + ix * ix + iy * iy)
    gx = ix * inv  # Ix / (alpha^2 + |grad|^2)
    gy = iy * inv
    if init is None:
        u = np.zeros(p.shape, np.float32)
        v = np.zeros(p.shape, np.float32)
    else:
        if init.shape != (*p.shape, 2):
            raise FlowError(f"horn_schunck: init has shape {init.shape}, expected {(*p.shape, 2)}")
        u = np.array(init[..., 0], np.float32, order="C")
        v = np.array(init[..., 1], np.float32, order="C")
    # single-channel float32 planes; the update runs in place in two scratch buffers
    resid = np.empty(p.shape, np.float32)
    tmp = np.empty(p.shape, np.float32)
    for _ in range(iterations):
        u_bar = cv2.filter2D(u, -1, _HS_AVERAGE, borderType=_BORDER)
        v_bar = cv2.filter2D(v, -1, _HS_AVERAGE, borderType=_BORDER)
        np.multiply(ix, u_bar, out=resid)
        np.multiply(iy, v_bar, out=tmp)
        resid += tmp
        resid += it
        np.multiply(gx, resid, out=u)
        np.subtract(u_bar, u, out=u)
        np.multiply(gy, resid, out=v)
        np.subtract(v_bar, v, out=v)
    return np.stack([u, v], axis=-1)


def _box_cells(boxes_tlwh: np.ndarray, scale: tuple[float, float], grid_hw: tuple[int, int]) -> tuple[np.ndarray, ...]:
    """Integer grid cell ranges [c0, c1) x [r0, r1) of full-res tlwh boxes, clipped; last item: overlaps the grid.

    Edges are divided by the scale and rounded to the nearest grid line; a box that overlaps the grid but is
    smaller than one cell gets the single cell containing its clipped centre.
    """
    boxes = np.asarray(boxes_tlwh, np.float64).reshape(-1, 4)
    h, w = grid_hw
    sx, sy = scale
    x0, x1 = boxes[:, 0] / sx, (boxes[:, 0] + boxes[:, 2]) / sx
    y0, y1 = boxes[:, 1] / sy, (boxes[:, 1] + boxes[:, 3]) / sy
    with np.errstate(invalid="ignore"):
        overlap = (x1 > 0) & (x0 < w) & (y1 > 0) & (y0 < h) & (boxes[:, 2] > 0) & (boxes[:, 3] > 0)
    x0, x1, y0, y1 = (np.nan_to_num(a) for a in (x0, x1, y0, y1))

    def span(a0: np.ndarray, a1: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
        lo = np.clip(np.rint(a0), 0, n).astype(np.intp)
        hi = np.clip(np.rint(a1), 0, n).astype(np.intp)
        thin = hi <= lo
        centre = np.clip(np.floor((np.clip(a0, 0, n) + np.clip(a1, 0, n)) / 2), 0, n - 1).astype(np.intp)
        return np.where(thin, centre, lo), np.where(thin, centre + 1, hi)

    c0, c1 = span(x0, x1, w)
    r0, r1 = span(y0, y1, h)
    return c0, c1, r0, r1, overlap


@dataclass(frozen=True, eq=False)
class FlowField:
    """One frame's flow on the working grid plus integral tables for O(1)-per-box HOF and mean flow.

    ``flow``: float32 (h, w, 2), grid pixels per frame. ``scale``: (sx, sy) full-res pixels per grid pixel.
    ``hof_integral``: float64 (h+1, w+1, bins), integral images of the per-bin interpolated magnitudes.
    ``flow_integral``: float64 (h+1, w+1, 2), integral images of u and v (grid pixels per frame).
    ``eq=False``: fields are arrays, so instances compare by identity. Treat the arrays as read-only.
    """

    flow: np.ndarray
    scale: tuple[float, float]
    bins: int
    hof_integral: np.ndarray
    flow_integral: np.ndarray

    @classmethod
    def from_flow(cls, flow: np.ndarray, scale: float | tuple[float, float], bins: int) -> FlowField:
        """Build the tables from a (h, w, 2) flow; ``scale`` is a float or (sx, sy); ``bins`` >= 1."""
        if flow.ndim != 3 or flow.shape[2] != 2 or flow.shape[0] < 1 or flow.shape[1] < 1:
            raise FlowError(f"FlowField.from_flow: flow must be (h, w, 2), got {flow.shape}")
        if bins < 1:
            raise FlowError(f"FlowField.from_flow: bins must be >= 1, got {bins}")
        sx, sy = (float(scale), float(scale)) if np.ndim(scale) == 0 else (float(scale[0]), float(scale[1]))
        if not (sx > 0 and sy > 0):
            raise FlowError(f"FlowField.from_flow: scale must be > 0, got {scale}")
        f = np.ascontiguousarray(flow, np.float32)
        h, w = f.shape[:2]
        mag, ang = cv2.cartToPolar(f[..., 0], f[..., 1])  # ang in [0, 2*pi), atan2(v, u) with v down
        pos = ang.ravel() * np.float32(bins / (2.0 * np.pi))
        k0f = np.floor(pos)
        frac = pos - k0f
        k0 = k0f.astype(np.intp)
        k0[k0 >= bins] -= bins  # angle rounded up to 2*pi
        k1 = k0 + 1
        k1[k1 >= bins] = 0
        m = mag.ravel()
        # Channels: bins interpolated magnitudes, then u and v -> one cv2.integral call for everything.
        nch = bins + 2
        planes = np.zeros((h * w, nch), np.float32)
        flat = planes.reshape(-1)
        base = np.arange(0, h * w * nch, nch)
        flat[base + k0] = m * (1.0 - frac)
        flat[base + k1] += m * frac
        planes[:, bins:] = f.reshape(-1, 2)
        table = cv2.integral(planes.reshape(h, w, nch), sdepth=cv2.CV_64F).reshape(h + 1, w + 1, nch)
        return cls(f, (sx, sy), int(bins), table[..., :bins], table[..., bins:])

    def _box_sums(self, table: np.ndarray, boxes_tlwh: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-box channel sums of ``table`` (4 lookups per channel), cell counts and validity mask."""
        c0, c1, r0, r1, valid = _box_cells(boxes_tlwh, self.scale, self.flow.shape[:2])
        sums = table[r1, c1] - table[r0, c1] - table[r1, c0] + table[r0, c0]
        return sums, ((c1 - c0) * (r1 - r0)).astype(np.float64), valid

    def hof(self, boxes_tlwh: np.ndarray) -> np.ndarray:
        """HOF of each full-res tlwh box: float32 (N, bins), rows sum to 1.

        Uniform (1/bins) for a box with no overlap with the image or with zero flow inside.
        """
        sums, _, valid = self._box_sums(self.hof_integral, boxes_tlwh)
        total = sums.sum(axis=1)
        ok = valid & (total > 1e-12)
        out = np.full(sums.shape, 1.0 / self.bins, np.float64)
        out[ok] = sums[ok] / total[ok, None]
        return out.astype(np.float32)

    def mean_flow(self, boxes_tlwh: np.ndarray) -> np.ndarray:
        """Mean (u, v) of each full-res tlwh box in full-res pixels per frame: float64 (N, 2).

        (0, 0) for a box with no overlap with the image.
        """
        sums, count, valid = self._box_sums(self.flow_integral, boxes_tlwh)
        out = np.zeros(sums.shape, np.float64)
        out[valid] = sums[valid] / count[valid, None] * np.array(self.scale)
        return out


def bhattacharyya_similarity(a: np.ndarray, b: np.ndarray, sigma: float) -> np.ndarray:
    """Pairwise HOF similarity (paper eq. 6): float64 (N, M) in [0, 1] for a (N, B) and b (M, B).

    ``d = sqrt(max(0, 1 - sum_k sqrt(a_k b_k)))`` (Bhattacharyya distance of normalised histograms) and
    ``sim = exp(-d^2 / (2 sigma^2))``. The Gaussian's 1/(sqrt(2 pi) sigma) prefactor is dropped on purpose so
    that identical histograms score exactly 1 and the value can be fused with other [0, 1] similarities;
    fully disjoint histograms score exp(-1 / (2 sigma^2)). Rows are expected to sum to 1 (as ``hof`` returns).
    """
    a2 = np.asarray(a, np.float64)
    b2 = np.asarray(b, np.float64)
    if a2.ndim != 2 or b2.ndim != 2 or a2.shape[1] != b2.shape[1]:
        raise FlowError(f"bhattacharyya_similarity: need (N, B) and (M, B), got {a2.shape} and {b2.shape}")
    if not sigma > 0.0:
        raise FlowError(f"bhattacharyya_similarity: sigma must be > 0, got {sigma}")
    coeff = np.sqrt(np.clip(a2, 0.0, None)) @ np.sqrt(np.clip(b2, 0.0, None)).T
    d2 = np.clip(1.0 - coeff, 0.0, None)
    return np.exp(-d2 / (2.0 * sigma * sigma))
