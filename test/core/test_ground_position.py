"""Tests of stmot_ros.core.ground_position on hand-computed cameras and boxes (no data needed).

The camera of most cases: fx = fy = 100 px, principal point (50, 50), 1.5 m up, no pitch, at base_link's origin.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from stmot_ros.core.calibration import CameraModel
from stmot_ros.core.ground_position import (
    KITTI_SIZE_PRIORS,
    SizePrior,
    centre_from_near,
    cut_at_bottom,
    footprint_centres,
    footprint_depth_extent,
    height_depth,
    height_ground_points,
    ray_points_at_depth,
)

CAM = CameraModel(100.0, 100.0, 50.0, 50.0, 100, 100, 1.5, 0.0)


def test_height_depth() -> None:
    # 1.6 m tall, 20 px tall: 100 * 1.6 / 20 = 8 m
    assert height_depth(np.array([20.0, 40.0]), 1.6, CAM) == pytest.approx([8.0, 4.0])
    # per-box heights broadcast against box heights
    assert height_depth(np.array([20.0, 20.0]), np.array([1.6, 0.8]), CAM) == pytest.approx([8.0, 4.0])


@pytest.mark.parametrize("box_h,obj_h", [(0.0, 1.6), (-3.0, 1.6), (20.0, math.nan), (20.0, 0.0), (math.nan, 1.6)])
def test_height_depth_unknown_is_nan(box_h: float, obj_h: float) -> None:
    assert np.isnan(height_depth(np.array([box_h]), obj_h, CAM)).all()


def test_ray_points_at_depth_no_pitch() -> None:
    # u = 60: a = 0.1, so at depth 8 the point is 0.8 m right of the axis (y = -0.8); v does not matter
    assert ray_points_at_depth(np.array([60.0]), np.array([50.0]), np.array([8.0]), CAM) == \
        pytest.approx(np.array([[8.0, -0.8]]))
    assert ray_points_at_depth(np.array([40.0]), np.array([90.0]), np.array([8.0]), CAM) == \
        pytest.approx(np.array([[8.0, 0.8]]))


def test_ray_points_at_depth_pitch_and_mount() -> None:
    # sin(pitch) = 0.6, cos(pitch) = 0.8; mounted 1 m forward, 0.5 m left
    cam = CameraModel(100.0, 100.0, 50.0, 50.0, 100, 100, 1.5, math.asin(0.6), mount_x=1.0, mount_y=0.5)
    # centre row (b = 0): forward 8 * 0.8 = 6.4 m; row 100 (b = 0.5): 8 * (0.8 - 0.5 * 0.6) = 4 m
    p = ray_points_at_depth(np.array([60.0, 50.0]), np.array([50.0, 100.0]), np.array([8.0, 8.0]), cam)
    assert p == pytest.approx(np.array([[1.0 + 6.4, 0.5 - 0.8], [1.0 + 4.0, 0.5]]))


def test_height_ground_points() -> None:
    # box centre (60, 50), 20 px tall, object 1.6 m: depth 8 m -> (8, -0.8); a flat box has no point
    boxes = np.array([[50.0, 40.0, 20.0, 20.0], [0.0, 10.0, 5.0, 0.0]])
    p = height_ground_points(boxes, 1.6, CAM)
    assert p[0] == pytest.approx([8.0, -0.8])
    assert np.isnan(p[1]).all()


def test_footprint_depth_extent_hand_cases() -> None:
    # length 4, width 2: end-on (W = 2) -> D = 4; turned by 30 deg, W = 2 cos 30 + 4 sin 30 = 3.732 and
    # D = 4 cos 30 + 2 sin 30 = 4.464; at the widest view W = hypot(4, 2) -> D = 2 * 4 * 2 / hypot(4, 2)
    c30, s30 = math.cos(math.radians(30)), 0.5
    w = np.array([2.0, 2 * c30 + 4 * s30, math.hypot(4, 2)])
    assert footprint_depth_extent(w, 4.0, 2.0) == pytest.approx([4.0, 4 * c30 + 2 * s30, 16 / math.hypot(4, 2)])


def test_footprint_depth_extent_clips() -> None:
    # narrower than the footprint's width: end-on; wider than its diagonal: the widest view
    assert footprint_depth_extent(np.array([0.5, 9.0]), 4.0, 2.0) == pytest.approx([4.0, 16 / math.hypot(4, 2)])


def test_centre_from_near() -> None:
    # (10, 2) is 10 m ahead: 5 m further along its ray is 1.5 times as far -> (15, 3)
    assert centre_from_near(np.array([[10.0, 2.0]]), np.array([5.0]), CAM) == pytest.approx(np.array([[15.0, 3.0]]))
    # from a camera mounted at (1, 0): (11, 2) is 10 m ahead of it -> (1, 0) + 1.5 * (10, 2) = (16, 3)
    cam = CameraModel(100.0, 100.0, 50.0, 50.0, 100, 100, 1.5, 0.0, mount_x=1.0)
    assert centre_from_near(np.array([[11.0, 2.0]]), np.array([5.0]), cam) == pytest.approx(np.array([[16.0, 3.0]]))


def test_centre_from_near_leaves_points_behind_and_unknown_extras() -> None:
    p = np.array([[-2.0, 1.0], [10.0, 2.0], [0.0, 3.0]])
    out = centre_from_near(p, np.array([5.0, math.nan, 5.0]), CAM)
    assert out == pytest.approx(p)


def test_footprint_centres() -> None:
    # near point 10 m ahead, box 20 px wide: 20 * 10 / 100 = 2 m across = a 4 x 2 footprint end-on: + 2 m
    # box 10 px wide (1 m, narrower than the footprint): end-on too; a NaN footprint leaves the point
    near = np.array([[10.0, 0.0], [10.0, 1.0], [10.0, 0.0]])
    boxes = np.array([[40.0, 40.0, 20.0, 30.0], [45.0, 40.0, 10.0, 30.0], [40.0, 40.0, 20.0, 30.0]])
    fp = np.array([[4.0, 2.0], [4.0, 2.0], [math.nan, math.nan]])
    assert footprint_centres(near, boxes, fp, CAM) == pytest.approx(np.array([[12.0, 0.0], [12.0, 1.2], [10.0, 0.0]]))


def test_boxes_cut_at_the_bottom_keep_their_point() -> None:
    # the image is 100 px tall: bottoms at 100 and 99.5 are cut (1 px margin), 98.9 is not
    boxes = np.array([[40.0, 70.0, 20.0, 30.0], [40.0, 69.5, 20.0, 30.0], [40.0, 68.9, 20.0, 30.0]])
    assert cut_at_bottom(boxes, CAM).tolist() == [True, True, False]
    near = np.array([[10.0, 0.0]] * 3)
    out = footprint_centres(near, boxes, np.array([4.0, 2.0]), CAM)
    assert out == pytest.approx(np.array([[10.0, 0.0], [10.0, 0.0], [12.0, 0.0]]))


def test_kitti_priors_are_plausible_sizes() -> None:
    assert set(KITTI_SIZE_PRIORS) == {"car", "pedestrian", "cyclist"}
    car, ped = KITTI_SIZE_PRIORS["car"], KITTI_SIZE_PRIORS["pedestrian"]
    assert isinstance(car, SizePrior)
    assert car.length > car.width and 1.3 < car.height < 1.7
    assert 1.5 < ped.height < 1.9 and ped.length < 1.0


def test_size_prior_arrays_per_label_with_nan_for_unknown_classes() -> None:
    from stmot_ros.core.ground_position import KITTI_SIZE_PRIORS, size_prior_arrays
    heights, footprints = size_prior_arrays(np.array(["car", "tram", "pedestrian"], dtype=object))
    car, ped = KITTI_SIZE_PRIORS["car"], KITTI_SIZE_PRIORS["pedestrian"]
    assert heights[[0, 2]].tolist() == [car.height, ped.height] and np.isnan(heights[1])
    assert footprints[0].tolist() == [car.length, car.width] and np.isnan(footprints[1]).all()
    assert size_prior_arrays(np.array([], dtype=object))[1].shape == (0, 2)
