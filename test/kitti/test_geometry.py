"""stmot_ros.kitti.geometry: KITTI camera axes -> REP 103, poses -> odometry (hand-computed cases)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from stmot_ros.kitti.dataset import find_kitti_sequences
from stmot_ros.kitti.errors import KittiError
from stmot_ros.kitti.geometry import (CAMERA_HEIGHT, base_from_camera, base_poses, camera_to_base_axes,
                                      finite_difference, odometry_from_poses, rotation_to_quaternion,
                                      static_base_to_camera)


def ry(deg: float) -> np.ndarray:
    """Rotation about the camera's y axis (which points down) by ``deg`` degrees."""
    a = math.radians(deg)
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def pose(r: np.ndarray, t: tuple[float, float, float]) -> np.ndarray:
    return np.column_stack([r, t])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_camera_axes_to_rep103() -> None:
    # forward (camera z) -> base x; right (camera x) -> base -y; down (camera y) -> base -z
    np.testing.assert_array_equal(camera_to_base_axes(np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]])),
                                  [[1, 0, 0], [0, -1, 0], [0, 0, -1]])
    t = base_from_camera()
    np.testing.assert_array_equal(t @ [0, 0, 0, 1], [0, 0, CAMERA_HEIGHT, 1])  # the camera is 1.65 m up
    np.testing.assert_allclose(t @ [0, CAMERA_HEIGHT, 0, 1], [0, 0, 0, 1])  # 1.65 m below it: the base
    with pytest.raises(KittiError, match="camera_height"):
        base_from_camera(0.0)


def test_static_transform_base_to_camera() -> None:
    trans, q = static_base_to_camera()
    np.testing.assert_array_equal(trans, [0, 0, 1.65])
    np.testing.assert_allclose(q, [-0.5, 0.5, -0.5, 0.5])  # the usual base -> optical frame rotation
    np.testing.assert_allclose(quat_to_matrix(q), base_from_camera()[:3, :3], atol=1e-12)
    np.testing.assert_allclose(rotation_to_quaternion(np.eye(3)), [0, 0, 0, 1])
    for r in (ry(170), ry(-100), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0])):
        np.testing.assert_allclose(quat_to_matrix(rotation_to_quaternion(r)), r, atol=1e-12)


def test_straight_forward_one_metre_a_frame() -> None:
    poses = np.stack([pose(np.eye(3), (0, 0, k)) for k in range(5)])  # camera z forward, 1 m per frame
    o = odometry_from_poses(poses, frame_rate=10.0)
    np.testing.assert_allclose(o.t, [0, 0.1, 0.2, 0.3, 0.4])
    np.testing.assert_allclose(o.x, [0, 1, 2, 3, 4], atol=1e-12)
    np.testing.assert_allclose(np.r_[o.y, o.z, o.yaw], 0, atol=1e-12)
    np.testing.assert_allclose(o.vx, 10.0)  # 1 m / 0.1 s, at the ends too (one-sided)
    np.testing.assert_allclose(np.r_[o.vy, o.wz], 0, atol=1e-12)
    assert o.distance() == pytest.approx(4.0) and o.total_abs_yaw_change() == 0.0


def test_left_turn_on_the_spot_is_positive_yaw() -> None:
    # a left turn turns the camera's forward axis towards the world's -x (left): rotation about camera y
    # (down) by -45 degrees a frame, i.e. +45 degrees about up
    poses = np.stack([pose(ry(-45 * k), (0, 0, 0)) for k in range(3)])
    assert np.allclose(poses[2][:, 2], [-1, 0, 0])  # facing left at the end
    o = odometry_from_poses(poses)
    np.testing.assert_allclose(o.yaw, [0, math.pi / 4, math.pi / 2])
    np.testing.assert_allclose(o.wz, (math.pi / 4) / 0.1)  # 7.85 rad/s: central inside, one-sided at the ends
    np.testing.assert_allclose(np.r_[o.x, o.y], 0, atol=1e-12)  # the base is below the camera's vertical axis
    assert math.degrees(o.total_abs_yaw_change()) == pytest.approx(90.0)


def test_driving_after_a_left_turn_goes_to_plus_y() -> None:
    poses = np.stack([pose(ry(-90), (-k, 0, 0)) for k in range(3)])  # facing left, 1 m a frame to the left
    o = odometry_from_poses(poses)
    np.testing.assert_allclose(o.yaw, math.pi / 2)
    np.testing.assert_allclose(o.y, [0, 1, 2], atol=1e-12)
    np.testing.assert_allclose(o.x, 0, atol=1e-12)
    np.testing.assert_allclose(o.vy_odom, 10.0)
    np.testing.assert_allclose(o.vx_odom, 0, atol=1e-12)
    np.testing.assert_allclose(o.vx, 10.0)  # forward in the base frame
    np.testing.assert_allclose(o.vy, 0, atol=1e-12)


def test_camera_height_matters_only_for_z_and_off_axis_rotation() -> None:
    poses = np.stack([pose(np.eye(3), (0, 1.0, 0))])  # camera 1 m lower (y down)
    assert base_poses(poses)[0, 2, 3] == pytest.approx(-1.0)
    # a roll of the camera about its forward axis moves the base sideways by height * sin(roll)
    a = math.radians(10)
    rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    y_lo = base_poses(np.stack([pose(rz, (0, 0, 0))]), camera_height=1.0)[0, 1, 3]
    y_hi = base_poses(np.stack([pose(rz, (0, 0, 0))]), camera_height=2.0)[0, 1, 3]
    assert y_hi == pytest.approx(2 * y_lo) and abs(y_lo) == pytest.approx(math.sin(a))


def test_yaw_is_unwrapped_and_rows_wrapped() -> None:
    poses = np.stack([pose(ry(-40 * k), (0, 0, 0)) for k in range(11)])  # 400 degrees to the left
    o = odometry_from_poses(poses)
    assert np.all(np.diff(o.yaw) > 0) and math.degrees(o.yaw[-1]) == pytest.approx(400.0)
    assert math.degrees(o.total_abs_yaw_change()) == pytest.approx(400.0)
    assert math.degrees(o.odom_rows()[-1, 3]) == pytest.approx(40.0)
    assert np.all(np.abs(o.yaw_wrapped) <= math.pi)
    np.testing.assert_allclose(o.wz, math.radians(40) / 0.1)


def test_finite_difference_ends_and_single_sample() -> None:
    np.testing.assert_allclose(finite_difference(np.array([0.0, 1.0, 4.0]), 1.0), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(finite_difference(np.array([5.0]), 0.1), [0.0])
    o = odometry_from_poses(np.stack([pose(np.eye(3), (0, 0, 0))]))
    assert len(o) == 1 and o.vx[0] == 0.0
    with pytest.raises(KittiError, match="frame_rate"):
        odometry_from_poses(np.stack([pose(np.eye(3), (0, 0, 0))]), frame_rate=0)
    with pytest.raises(KittiError, match="poses must be"):
        base_poses(np.zeros((2, 3, 3)))


# per sequence: (distance driven m, total |yaw change| deg, net yaw change deg), as docs/kitti.md reports them
DRIVES = {"0000": (73.8, 136.5, -13.2), "0002": (118.4, 17.2, -16.8), "0003": (177.8, 14.5, 8.1),
          "0004": (415.2, 98.4, -75.1), "0005": (375.9, 12.6, 8.6), "0007": (528.7, 525.5, 82.0),
          "0009": (734.0, 245.7, -180.2), "0011": (221.1, 26.8, -6.7), "0017": (0.1, 0.3, -0.0),
          "0020": (677.5, 130.3, 0.6)}


def test_shared_kitti_drives(kitti: Path) -> None:
    for s in find_kitti_sequences(kitti, with_detections=False):
        o = odometry_from_poses(s.poses)
        dist, total, net = DRIVES[s.name]
        assert o.distance() == pytest.approx(dist, abs=0.05), s.name
        assert math.degrees(o.total_abs_yaw_change()) == pytest.approx(total, abs=0.05), s.name
        assert math.degrees(o.yaw[-1] - o.yaw[0]) == pytest.approx(net, abs=0.05), s.name
        # a car drives forward and does not slide: the axes are right if vx dominates and vy stays small
        assert np.abs(o.vy).max() < 1.0, s.name
        if dist > 10:
            assert o.vx.mean() > 1.0 and np.quantile(o.vx, 0.02) > -0.5, s.name  # forward, never backwards
            assert np.abs(o.vy).mean() < 0.05 * np.abs(o.vx).mean(), s.name
