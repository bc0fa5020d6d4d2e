"""Tests of stmot_ros.core.optical_flow: Horn-Schunck flow, integral-image HOF / mean flow, HOF similarity."""
from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from stmot_ros.core.optical_flow import (
    FlowError,
    FlowField,
    bhattacharyya_similarity,
    grid_scale,
    horn_schunck,
    to_flow_grey,
)


def _texture(size: int = 128, blur: float = 3.0, seed: int = 0) -> np.ndarray:
    """Smooth random texture: Gaussian-blurred uniform noise rescaled to 0..1, float32 (size, size)."""
    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(rng.random((size, size)).astype(np.float32), (0, 0), blur)
    return ((img - img.min()) / (img.max() - img.min())).astype(np.float32)


def _shift(img: np.ndarray, dx: float, dy: float) -> np.ndarray:
    """Content of ``img`` moved by (dx, dy) pixels (right, down), bicubic, reflected border."""
    m = np.float32([[1, 0, dx], [0, 1, dy]])
    return cv2.warpAffine(img, m, img.shape[::-1], flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)


def _interior_error(flow: np.ndarray, dx: float, dy: float, margin: int = 24) -> float:
    inner = flow[margin:-margin, margin:-margin]
    return float(np.median(np.hypot(inner[..., 0] - dx, inner[..., 1] - dy)))


def _const_field(u: float, v: float, shape: tuple[int, int] = (12, 16), bins: int = 8) -> FlowField:
    flow = np.empty((*shape, 2), np.float32)
    flow[..., 0], flow[..., 1] = u, v
    return FlowField.from_flow(flow, 4.0, bins)


WHOLE = np.array([[0.0, 0.0, 64.0, 48.0]])  # the whole 16x12 grid at scale 4


# ---------------------------------------------------------------- to_flow_grey / grid_scale


def test_to_flow_grey_shape_range_and_grey_input() -> None:
    img = np.full((480, 640, 3), 255, np.uint8)
    grey = to_flow_grey(img, 160)
    assert grey.shape == (120, 160) and grey.dtype == np.float32
    assert np.allclose(grey, 1.0)
    assert to_flow_grey(np.zeros((1080, 1920), np.uint8), 160).shape == (90, 160)
    assert grid_scale((1080, 1920, 3), (90, 160)) == (12.0, 12.0)
    with pytest.raises(FlowError):
        to_flow_grey(img, 0)


# ---------------------------------------------------------------- Horn-Schunck


def test_identical_images_give_zero_flow() -> None:
    img = _texture()
    flow = horn_schunck(img, img.copy(), 0.05, 30)
    assert flow.shape == (128, 128, 2) and flow.dtype == np.float32
    assert np.all(flow == 0.0)


@pytest.mark.parametrize(
    ("dx", "dy", "tol"),
    [(1.0, 0.0, 0.2), (0.0, 1.0, 0.2), (0.5, -0.5, 0.2), (-0.4, 0.3, 0.2), (2.0, 0.0, 0.3)],
)
def test_horn_schunck_recovers_translation(dx: float, dy: float, tol: float) -> None:
    img = _texture()
    flow = horn_schunck(img, _shift(img, dx, dy), 0.02, 100)
    assert _interior_error(flow, dx, dy) < tol


def test_warm_start_converges_faster_and_zero_iterations_return_init() -> None:
    img = _texture(seed=1)
    curr = _shift(img, 1.0, 0.0)
    cold = horn_schunck(img, curr, 0.02, 5)
    guess = np.zeros((128, 128, 2), np.float32)
    guess[..., 0] = 0.9
    warm = horn_schunck(img, curr, 0.02, 5, init=guess)
    assert _interior_error(warm, 1.0, 0.0) < 0.5 * _interior_error(cold, 1.0, 0.0)
    assert np.array_equal(horn_schunck(img, curr, 0.02, 0, init=guess), guess)


def test_horn_schunck_rejects_bad_input() -> None:
    img = _texture(32)
    with pytest.raises(FlowError):
        horn_schunck(img, img[:-1], 0.05, 5)
    with pytest.raises(FlowError):
        horn_schunck(img, img, 0.0, 5)
    with pytest.raises(FlowError):
        horn_schunck(img, img, 0.05, 5, init=np.zeros((32, 32), np.float32))


# ---------------------------------------------------------------- HOF


@pytest.mark.parametrize(
    ("u", "v", "expected_bin"),
    [(1.0, 0.0, 0), (0.0, 1.0, 2), (-1.0, 0.0, 4), (0.0, -1.0, 6), (1.0, 1.0, 1), (1.0, -1.0, 7)],
)
def test_hof_direction_lands_in_its_bin(u: float, v: float, expected_bin: int) -> None:
    hof = _const_field(u, v).hof(WHOLE)
    assert hof.shape == (1, 8) and hof.dtype == np.float32
    assert hof[0, expected_bin] == pytest.approx(1.0, abs=1e-3)


def test_hof_down_is_quarter_bin_for_twelve_bins() -> None:
    assert _const_field(0.0, 2.0, bins=12).hof(WHOLE)[0, 3] == pytest.approx(1.0, abs=1e-3)


def test_hof_linear_interpolation_between_bins() -> None:
    a = math.radians(45 * 0.25)  # a quarter of the way from bin 0 (0 deg) to bin 1 (45 deg)
    hof = _const_field(math.cos(a), math.sin(a)).hof(WHOLE)[0]
    assert hof[0] == pytest.approx(0.75, abs=1e-3) and hof[1] == pytest.approx(0.25, abs=1e-3)
    b = -math.radians(45 * 0.1)  # just above the x axis in the image (up): wraps into bin 7
    hof = _const_field(math.cos(b), math.sin(b)).hof(WHOLE)[0]
    assert hof[0] == pytest.approx(0.9, abs=1e-3) and hof[7] == pytest.approx(0.1, abs=1e-3)


def test_hof_normalised_uniform_for_zero_flow_and_outside_boxes() -> None:
    rng = np.random.default_rng(3)
    field = FlowField.from_flow(rng.normal(size=(12, 16, 2)).astype(np.float32), 4.0, 8)
    boxes = np.array([[3.0, 5.0, 20.0, 30.0], [-10.0, -10.0, 200.0, 200.0], [60.0, 40.0, 30.0, 30.0]])
    assert np.allclose(field.hof(boxes).sum(axis=1), 1.0, atol=1e-5)
    outside = np.array([[100.0, 0.0, 10.0, 10.0], [-30.0, 5.0, 20.0, 20.0], [5.0, 5.0, 0.0, 10.0]])
    assert np.allclose(field.hof(outside), 1.0 / 8)
    assert np.allclose(field.mean_flow(outside), 0.0)
    assert np.allclose(_const_field(0.0, 0.0).hof(WHOLE), 1.0 / 8)
    assert field.hof(np.zeros((0, 4))).shape == (0, 8)


def _cells(box: np.ndarray, sx: float, sy: float, w: int, h: int) -> tuple[int, int, int, int] | None:
    """Documented box-to-grid rule: round edges to grid lines, clip, at least the cell holding the centre.

    None when the box does not overlap the grid.
    """
    x0, x1, y0, y1 = box[0] / sx, (box[0] + box[2]) / sx, box[1] / sy, (box[1] + box[3]) / sy
    if not (x1 > 0 and x0 < w and y1 > 0 and y0 < h):
        return None

    def span(a: float, b: float, n: int) -> tuple[int, int]:
        lo, hi = int(np.clip(round(a), 0, n)), int(np.clip(round(b), 0, n))
        if hi <= lo:
            lo = int(np.clip(math.floor((np.clip(a, 0, n) + np.clip(b, 0, n)) / 2), 0, n - 1))
            hi = lo + 1
        return lo, hi

    c0, c1 = span(x0, x1, w)
    r0, r1 = span(y0, y1, h)
    return c0, c1, r0, r1


def _random_case(seed: int) -> tuple[np.ndarray, tuple[float, float], np.ndarray]:
    rng = np.random.default_rng(seed)
    flow = rng.normal(size=(30, 40, 2)).astype(np.float32)
    scale = (4.0, 3.0)
    n = 25
    boxes = np.column_stack(
        [rng.uniform(-20, 150, n), rng.uniform(-20, 80, n), rng.uniform(1, 80, n), rng.uniform(1, 60, n)]
    )
    return flow, scale, boxes


def test_integral_hof_matches_brute_force() -> None:
    flow, (sx, sy), boxes = _random_case(4)
    bins = 8
    field = FlowField.from_flow(flow, (sx, sy), bins)
    got = field.hof(boxes)
    n_outside = 0
    for i, box in enumerate(boxes):
        cells = _cells(box, sx, sy, 40, 30)
        if cells is None:
            n_outside += 1
            np.testing.assert_allclose(got[i], 1.0 / bins)
            continue
        c0, c1, r0, r1 = cells
        hist = np.zeros(bins)
        for r in range(r0, r1):
            for c in range(c0, c1):
                u, v = float(flow[r, c, 0]), float(flow[r, c, 1])
                pos = (math.atan2(v, u) % (2 * math.pi)) * bins / (2 * math.pi)
                k = math.floor(pos)
                hist[k % bins] += math.hypot(u, v) * (1 - (pos - k))
                hist[(k + 1) % bins] += math.hypot(u, v) * (pos - k)
        np.testing.assert_allclose(got[i], hist / hist.sum(), atol=1e-4)
    assert n_outside < len(boxes) // 2


def test_integral_mean_flow_matches_brute_force_in_full_res_pixels() -> None:
    flow, (sx, sy), boxes = _random_case(5)
    got = FlowField.from_flow(flow, (sx, sy), 8).mean_flow(boxes)
    assert got.shape == (len(boxes), 2) and got.dtype == np.float64
    for i, box in enumerate(boxes):
        cells = _cells(box, sx, sy, 40, 30)
        if cells is None:
            np.testing.assert_array_equal(got[i], 0.0)
            continue
        c0, c1, r0, r1 = cells
        cell = flow[r0:r1, c0:c1].astype(np.float64).reshape(-1, 2).mean(axis=0)
        np.testing.assert_allclose(got[i], cell * [sx, sy], atol=1e-9)
    # A grid-aligned box does not depend on the rounding rule: cells [2, 5) x [1, 4).
    box = np.array([[2 * sx, 1 * sy, 3 * sx, 3 * sy]])
    expected = flow[1:4, 2:5].astype(np.float64).reshape(-1, 2).mean(axis=0) * [sx, sy]
    np.testing.assert_allclose(FlowField.from_flow(flow, (sx, sy), 8).mean_flow(box)[0], expected, atol=1e-9)


def test_from_flow_rejects_bad_input() -> None:
    with pytest.raises(FlowError):
        FlowField.from_flow(np.zeros((4, 4), np.float32), 1.0, 8)
    with pytest.raises(FlowError):
        FlowField.from_flow(np.zeros((4, 4, 2), np.float32), 1.0, 0)
    with pytest.raises(FlowError):
        FlowField.from_flow(np.zeros((4, 4, 2), np.float32), 0.0, 8)


# ---------------------------------------------------------------- Bhattacharyya similarity


def test_bhattacharyya_identical_disjoint_symmetric() -> None:
    rng = np.random.default_rng(6)
    a = rng.random((3, 8))
    a /= a.sum(axis=1, keepdims=True)
    b = rng.random((2, 8))
    b /= b.sum(axis=1, keepdims=True)
    sim = bhattacharyya_similarity(a, b, 0.3)
    assert sim.shape == (3, 2) and sim.dtype == np.float64 and np.all((sim >= 0) & (sim <= 1))
    np.testing.assert_allclose(np.diag(bhattacharyya_similarity(a, a, 0.3)), 1.0)
    np.testing.assert_allclose(bhattacharyya_similarity(b, a, 0.3), sim.T)
    disjoint = bhattacharyya_similarity(np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]]), 0.5)
    assert disjoint[0, 0] == pytest.approx(math.exp(-1.0 / (2 * 0.25)))


def test_bhattacharyya_hand_computed_two_bins() -> None:
    # BC = 2 * sqrt(0.36 * 0.64) = 0.96, d^2 = 0.04, sim = exp(-0.04 / (2 * 0.2^2)) = exp(-0.5).
    sim = bhattacharyya_similarity(np.array([[0.36, 0.64]]), np.array([[0.64, 0.36]]), 0.2)
    assert sim[0, 0] == pytest.approx(0.6065306597, abs=1e-9)
    # BC = sqrt(0.5), d^2 = 1 - 0.70710678 = 0.29289322, sim = exp(-0.29289322 / 0.5) = 0.55666791.
    sim = bhattacharyya_similarity(np.array([[0.5, 0.5]]), np.array([[1.0, 0.0]]), 0.5)
    assert sim[0, 0] == pytest.approx(0.556667905, abs=1e-8)
    with pytest.raises(FlowError):
        bhattacharyya_similarity(np.ones((1, 2)), np.ones((1, 3)), 0.5)


# ---------------------------------------------------------------- real MOT15 frames


def _frame(mot15: Path, seq: str, index: int) -> np.ndarray:
    path = mot15 / seq / "img1" / f"{index:06d}.jpg"
    img = cv2.imread(str(path))
    if img is None:
        pytest.skip(f"cannot read {path}")
    return img


def test_real_motion_between_consecutive_adl_frames(mot15: Path) -> None:
    a, b = _frame(mot15, "ADL-Rundle-6", 1), _frame(mot15, "ADL-Rundle-6", 2)
    flow = horn_schunck(to_flow_grey(a, 160), to_flow_grey(b, 160), 0.1, 20)
    mag = np.hypot(flow[..., 0], flow[..., 1])
    assert np.isfinite(flow).all()
    assert np.mean(mag > 0.1) > 0.01  # some part of the scene moves by > 0.1 grid px (1.2 full-res px)


def test_twenty_iterations_from_zero_recover_about_half_of_a_small_shift() -> None:
    """Why the tracker warm-starts Horn-Schunck (docs/fidelity.md): on a blurred random texture shifted 0.4 px,
    20 iterations from zero flow recover about half of the shift; 20 more per frame from the last flow, as a
    stream gives them, reach it."""
    rng = np.random.default_rng(0)
    base = cv2.GaussianBlur(rng.random((140, 180)).astype(np.float32), (0, 0), 3)
    base = (base - base.min()) / (base.max() - base.min())
    shifted = cv2.warpAffine(base, np.float32([[1, 0, 0.4], [0, 1, 0]]), (180, 140), flags=cv2.INTER_CUBIC,
                             borderMode=cv2.BORDER_REFLECT)
    a, b = base[10:130, 10:170].copy(), shifted[10:130, 10:170].copy()
    flow = horn_schunck(a, b, 0.1, 20)
    cold = float(np.median(flow[20:-20, 20:-20, 0]))
    for _ in range(9):
        flow = horn_schunck(a, b, 0.1, 20, init=flow)
    warm = float(np.median(flow[20:-20, 20:-20, 0]))
    assert 0.4 * 0.4 < cold < 0.4 * 0.65 and warm > 0.4 * 0.95, (cold, warm)
