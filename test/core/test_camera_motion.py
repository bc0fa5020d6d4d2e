"""Camera motion from the images: the transform of a known shift, its use on Kalman means, by hand."""
from __future__ import annotations

import numpy as np
import pytest

from stmot_ros.core.camera_motion import ImageMotion, apply


def _texture(h: int = 480, w: int = 640, seed: int = 0) -> np.ndarray:
    """A smooth random BGR texture with corners everywhere (blurred noise)."""
    import cv2
    rng = np.random.default_rng(seed)
    noise = rng.integers(0, 255, (h // 8, w // 8, 3), dtype=np.uint8)
    return cv2.resize(noise, (w, h), interpolation=cv2.INTER_CUBIC)


def test_a_shifted_image_gives_the_shift() -> None:
    big = _texture(560, 720)
    before, after = big[40:520, 40:680], big[44:524, 32:672]  # content moves 8 px right and 4 px up
    motion = ImageMotion(320)
    assert motion.estimate(before, np.zeros((0, 4))) is None  # the first image: nothing to compare with
    transform = motion.estimate(after, np.zeros((0, 4)))
    assert transform is not None
    np.testing.assert_allclose(transform[:, :2], np.eye(2), atol=0.01)
    np.testing.assert_allclose(transform[:, 2], [8.0, -4.0], atol=0.5)


@pytest.mark.parametrize("masked", [True, False])
def test_what_moves_inside_the_detections_does_not_count(masked: bool) -> None:
    """The camera stands still; a textured object covering most of the frame moves 12 px right. With its
    detection box kept out of the corners the transform is the identity; without, the object's motion wins."""
    scene = _texture()
    obj = _texture(400, 520, seed=1)
    first, second = scene.copy(), scene.copy()
    first[40:440, 40:560] = obj
    second[40:440, 52:572] = obj
    boxes = (np.array([[36.0, 36.0, 528.0, 408.0]]), np.array([[48.0, 36.0, 528.0, 408.0]])) if masked else \
        (np.zeros((0, 4)), np.zeros((0, 4)))
    motion = ImageMotion(320)
    motion.estimate(first, boxes[0])
    transform = motion.estimate(second, boxes[1])
    assert transform is not None
    np.testing.assert_allclose(transform[:, :2], np.eye(2), atol=0.01)
    assert transform[:, 2] == pytest.approx([0.0, 0.0] if masked else [12.0, 0.0], abs=0.5)


def test_a_blank_image_gives_no_estimate() -> None:
    motion = ImageMotion(320)
    blank = np.full((480, 640, 3), 128, dtype=np.uint8)
    motion.estimate(blank, np.zeros((0, 4)))
    assert motion.estimate(blank, np.zeros((0, 4))) is None


def test_a_size_change_restarts_the_estimate() -> None:
    motion = ImageMotion(320)
    motion.estimate(_texture(), np.zeros((0, 4)))
    assert motion.estimate(_texture(360, 640), np.zeros((0, 4))) is None


def test_apply_moves_centres_rotates_velocities_and_scales_sizes() -> None:
    mean = np.array([[10.0, 20.0, 4.0, 8.0, 1.0, 0.0, 0.5, 0.25]])
    shifted = apply(mean, np.array([[1.0, 0.0, 5.0], [0.0, 1.0, -3.0]]))
    np.testing.assert_allclose(shifted, [[15.0, 17.0, 4.0, 8.0, 1.0, 0.0, 0.5, 0.25]])
    # a quarter turn with scale 2: (x, y) -> (-2y, 2x) + (1, 1)
    turned = apply(mean, np.array([[0.0, -2.0, 1.0], [2.0, 0.0, 1.0]]))
    np.testing.assert_allclose(turned, [[-39.0, 21.0, 8.0, 16.0, 0.0, 2.0, 1.0, 0.5]])
    assert apply(np.zeros((0, 8)), np.eye(2, 3)).shape == (0, 8)
    assert mean[0, 0] == pytest.approx(10.0)  # the input is left as it was


def test_a_box_through_a_message_masks_the_same_pixels() -> None:
    """Edges a float rounding away from a pixel boundary (a box sent as centre and size) mask what the box
    itself masks: pixels 10..19 x 20..39 for tlwh (10, 20, 10, 20)."""
    from stmot_ros.core.camera_motion import _outside
    exact = _outside((60, 60), np.array([[10.0, 20.0, 10.0, 20.0]]))
    cx, cy = 10.0 + 10.0 / 3 * 1.5, 20.0 + 20.0 / 2  # 15.000000000000002 after the round trip below
    sent = _outside((60, 60), np.array([[cx - 5.0 - 1e-12, cy - 10.0 + 1e-12, 10.0 + 2e-12, 20.0 - 2e-12]]))
    assert (exact == sent).all()
    assert (exact[20:40, 10:20] == 0).all() and exact[19, 10] == 255 and exact[20, 20] == 255
    assert int((exact == 0).sum()) == 200


@pytest.mark.parametrize("shape", [(0, 0, 3), (10, 0, 3), (0, 10, 3), (1, 640, 3)])
def test_an_empty_or_one_pixel_image_gives_no_estimate_and_no_error(shape: tuple[int, int, int]) -> None:
    motion = ImageMotion(320)
    motion.estimate(_texture(), np.zeros((0, 4)))
    assert motion.estimate(np.zeros(shape, dtype=np.uint8), np.zeros((0, 4))) is None
    assert motion.estimate(_texture(), np.zeros((0, 4))) is None  # the empty image was not kept either


def test_an_image_narrower_than_the_width_is_used_at_its_size_and_a_bad_box_masks_nothing() -> None:
    big = _texture(200, 260)
    before, after = big[20:180, 20:240], big[20:180, 26:246]  # 220 px wide: content 6 px to the left
    motion = ImageMotion(320)
    motion.estimate(before, np.array([[np.nan, 0.0, 10.0, 10.0], [0.0, 0.0, np.inf, 5.0]]))
    assert motion._prev is not None and motion._prev.shape == (160, 220)
    transform = motion.estimate(after, np.zeros((0, 4)))
    assert transform is not None
    np.testing.assert_allclose(transform[:, 2], [-6.0, 0.0], atol=0.5)


def test_is_still_measures_the_largest_corner_displacement_against_the_height() -> None:
    from stmot_ros.core.camera_motion import is_still

    shift = np.array([[1.0, 0.0, 2.0], [0.0, 1.0, 0.0]])  # 2 px right: 2/480 = 0.42 % of the height
    assert is_still(np.eye(2, 3), 640, 480, 0.005) and is_still(shift, 640, 480, 0.005)
    assert not is_still(shift, 640, 480, 0.004)
    zoom = np.array([[1.01, 0.0, 0.0], [0.0, 1.01, 0.0]])  # the far corner moves by (6.4, 4.8) px: 1.67 %
    assert is_still(zoom, 640, 480, 0.0167) and not is_still(zoom, 640, 480, 0.0166)
    assert not is_still(np.eye(2, 3), 640, 480, 0.0)  # 0: never still, even for a camera that did not move
