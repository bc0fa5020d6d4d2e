"""Tests of stmot_ros.core.appearance: colour histograms of boxes and (weighted) cosine similarity."""
from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from stmot_ros.core.appearance import AppearanceError, color_histograms, cosine_similarity, histogram_dim
from stmot_ros.errors import StmotError

RED, BLUE, GREEN = (0, 0, 255), (255, 0, 0), (0, 255, 0)  # BGR
# hs_v layout with bins (8, 4, 4): joint cell = hue_bin * 4 + sat_bin (0..31), then value bins 32..35.
RED_HS, BLUE_HS, GREEN_HS, FULL_V = 0 * 4 + 3, 5 * 4 + 3, 3 * 4 + 3, 32 + 3


def solid(h: int, w: int, bgr: tuple[int, int, int]) -> np.ndarray:
    img = np.empty((h, w, 3), np.uint8)
    img[:] = bgr
    return img


def test_dims_and_normalisation():
    img = np.random.default_rng(0).integers(0, 256, (120, 160, 3), dtype=np.uint8)
    boxes = np.array([[10, 10, 50, 100], [100, 5, 40, 60], [0, 0, 160, 120]], float)
    for mode, stripes, dim in [("hs_v", 2, 72), ("hs_v", 1, 36), ("hsv", 1, 16), ("bgr", 2, 32)]:
        h = color_histograms(img, boxes, mode=mode, stripes=stripes)
        assert h.shape == (3, dim) and h.dtype == np.float32
        assert histogram_dim(mode=mode, stripes=stripes) == dim
        np.testing.assert_allclose(h.sum(axis=1), 1.0, rtol=1e-6)
        assert (h >= 0).all()
    assert color_histograms(img, np.zeros((0, 4))).shape == (0, 72)


def test_red_and_blue_land_in_their_hue_bins():
    img = solid(100, 200, RED)
    img[:, 100:] = BLUE
    boxes = np.array([[10, 10, 60, 80], [120, 10, 60, 80]], float)
    h = color_histograms(img, boxes, stripes=1)
    red, blue = np.zeros(36), np.zeros(36)
    red[[RED_HS, FULL_V]] = 0.5
    blue[[BLUE_HS, FULL_V]] = 0.5
    np.testing.assert_allclose(h[0], red, atol=1e-7)
    np.testing.assert_allclose(h[1], blue, atol=1e-7)
    hm = color_histograms(img, boxes, mode="hsv", stripes=1)  # H 0..7, S 8..11, V 12..15
    np.testing.assert_allclose(hm[0][[0, 11, 15]], 1 / 3, atol=1e-7)
    np.testing.assert_allclose(hm[1][[5, 11, 15]], 1 / 3, atol=1e-7)
    hb = color_histograms(img, boxes, mode="bgr", bins=(4, 4, 4), stripes=1)  # B 0..3, G 4..7, R 8..11
    np.testing.assert_allclose(hb[0][[0, 4, 11]], 1 / 3, atol=1e-7)
    np.testing.assert_allclose(hb[1][[3, 4, 8]], 1 / 3, atol=1e-7)


def test_hue_near_360_wraps_into_the_red_bin():
    hsv = np.full((40, 40, 3), 255, np.uint8)
    hsv[..., 0] = 178  # 356 degrees
    img = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)
    h = color_histograms(img, np.array([[0, 0, 40, 40]], float), stripes=1)
    assert h[0, RED_HS] > 0.49


def test_half_red_half_blue_box_and_stripes():
    img = solid(200, 200, RED)
    img[:, 100:] = BLUE
    h = color_histograms(img, np.array([[50, 0, 100, 200]], float), stripes=1)[0]
    assert h[RED_HS] > 0.2 and h[BLUE_HS] > 0.2 and h[RED_HS] + h[BLUE_HS] > 0.45
    img = solid(200, 100, RED)
    img[100:] = BLUE  # upper body red, lower body blue
    h2 = color_histograms(img, np.array([[0, 0, 100, 200]], float), stripes=2)[0]
    assert h2[RED_HS] == pytest.approx(0.25) and h2[FULL_V] == pytest.approx(0.25)
    assert h2[36 + BLUE_HS] == pytest.approx(0.25) and h2[36 + FULL_V] == pytest.approx(0.25)


def test_large_box_snapping_keeps_the_content():
    img = solid(1080, 1920, GREEN)
    img[:, 960:] = BLUE
    h = color_histograms(img, np.array([[100.3, 50.7, 333.3, 777.7], [1000, 100, 500, 900]], float), stripes=1)
    assert h[0, GREEN_HS] == pytest.approx(0.5) and h[1, BLUE_HS] == pytest.approx(0.5)


def test_clipping_to_the_image():
    img = solid(100, 100, GREEN)
    img[:, 50:] = RED
    boxes = np.array([[-60, -20, 100, 80], [80, 80, 100, 100], [-10, 0, 20, 100]], float)
    h = color_histograms(img, boxes, stripes=1)
    np.testing.assert_allclose(h.sum(axis=1), 1.0, rtol=1e-6)
    assert h[0, GREEN_HS] == pytest.approx(0.5)  # only the green left part is inside
    assert h[1, RED_HS] == pytest.approx(0.5)    # only the red bottom-right part is inside
    assert h[2, GREEN_HS] == pytest.approx(0.5)


def test_degenerate_and_outside_boxes_give_zero_rows():
    img = solid(100, 100, RED)
    boxes = np.array([[10, 10, 0, 20], [10, 10, 20, -5], [200, 200, 30, 30], [-50, 10, 30, 30],
                      [np.nan, 0, 10, 10], [10, 10, 20, 20]], float)
    h = color_histograms(img, boxes)
    assert not h[:5].any()
    assert h[5].sum() == pytest.approx(1.0)


def test_tiny_box_is_upsampled():
    img = solid(50, 50, BLUE)
    h = color_histograms(img, np.array([[20.2, 20.2, 1.2, 1.5]], float), stripes=1)
    assert h[0, BLUE_HS] == pytest.approx(0.5)


def test_bad_arguments_raise():
    img = solid(20, 20, RED)
    box = np.array([[0, 0, 10, 10]], float)
    with pytest.raises(AppearanceError):
        color_histograms(img.astype(np.float32), box)
    with pytest.raises(AppearanceError):
        color_histograms(img[..., 0], box)
    with pytest.raises(AppearanceError):
        color_histograms(img, np.zeros((2, 3)))
    with pytest.raises(AppearanceError):
        color_histograms(img, box, patch_size=(16, 31), stripes=2)
    with pytest.raises(AppearanceError):
        color_histograms(img, box, mode="lab")
    with pytest.raises(StmotError):
        color_histograms(img, box, inner=(0.0, 1.0))


def test_cosine_hand_computed():
    a = np.array([[1.0, 0.0], [1.0, 1.0], [3.0, 4.0], [0.0, 0.0]])
    b = np.array([[1.0, 0.0], [4.0, 3.0], [-1.0, 0.0]])
    s = cosine_similarity(a, b)
    assert s.shape == (4, 3)
    expected = np.array([[1.0, 0.8, -1.0],
                         [1 / math.sqrt(2), 7 / (5 * math.sqrt(2)), -1 / math.sqrt(2)],
                         [0.6, 24 / 25, -0.6],
                         [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(s, expected, atol=1e-12)
    assert cosine_similarity(np.zeros((0, 2)), b).shape == (0, 3)


def test_weighted_cosine():
    a, b, w = np.array([[1.0, 1.0]]), np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([2.0, 1.0])
    s = cosine_similarity(a, b, w)
    np.testing.assert_allclose(s, [[4 / (2 * math.sqrt(5)), 1 / math.sqrt(5)]], atol=1e-12)
    np.testing.assert_allclose(s, cosine_similarity(a * w, b * w))
    np.testing.assert_allclose(cosine_similarity(a, b, np.ones(2)), cosine_similarity(a, b))
    assert cosine_similarity(a, b, np.array([0.0, 1.0]))[0, 0] == 0.0  # weighted to zero
    with pytest.raises(AppearanceError):
        cosine_similarity(a, b, np.ones(3))
    with pytest.raises(AppearanceError):
        cosine_similarity(a, np.ones((2, 3)))


def test_histogram_cosine_is_in_unit_interval():
    rng = np.random.default_rng(1)
    img = rng.integers(0, 256, (200, 300, 3), dtype=np.uint8)
    boxes = np.column_stack([rng.uniform(-4, 250, 10), rng.uniform(-4, 150, 10), rng.uniform(5, 80, (10, 2))])
    h = color_histograms(img, boxes)
    s = cosine_similarity(h, h, rng.uniform(0.1, 3.0, h.shape[1]))
    assert (s >= 0).all() and (s <= 1).all()
    np.testing.assert_allclose(np.diag(s), 1.0, atol=1e-6)


def test_mot15_frame(mot15: Path):
    seq = mot15 / "ADL-Rundle-6"
    img = cv2.imread(str(seq / "img1" / "000001.jpg"))
    det = np.loadtxt(seq / "det" / "det.txt", delimiter=",")
    boxes = det[det[:, 0] == 1, 2:6]
    h = color_histograms(img, boxes)
    assert h.shape == (len(boxes), 72)
    np.testing.assert_allclose(h.sum(axis=1), 1.0, rtol=1e-5)
    s = cosine_similarity(h, h)
    assert (s[~np.eye(len(boxes), dtype=bool)] < 0.999).all()  # different people differ
