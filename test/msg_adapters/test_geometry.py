"""Quaternions, the optical camera mount, Odometry and TF."""
from __future__ import annotations

import math

import numpy as np
import pytest

from msg_adapters.errors import AdapterError
from msg_adapters.factory import RosbagsFactory
from msg_adapters.geometry import (
    odometry,
    odometry_pose,
    optical_mount_rotation,
    quaternion_from_matrix,
    quaternion_from_yaw,
    tf_message,
    transform_stamped,
    yaw_from_quaternion,
)
from msg_adapters.typestore import typestore


def rotation(q: tuple[float, ...]) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@pytest.mark.parametrize("yaw", [0.0, 0.3, -2.0, math.pi, -math.pi + 1e-9])
def test_yaw(yaw: float) -> None:
    back = yaw_from_quaternion(quaternion_from_yaw(yaw))
    assert math.isclose(math.cos(back), math.cos(yaw), abs_tol=1e-12)
    assert math.isclose(math.sin(back), math.sin(yaw), abs_tol=1e-12)


@pytest.mark.parametrize("pitch_deg", [0.0, 10.0, -25.0, 80.0])
def test_optical_mount(pitch_deg: float) -> None:
    p = math.radians(pitch_deg)
    r = optical_mount_rotation(p)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(r[:, 2], [math.cos(p), 0, -math.sin(p)], atol=1e-12)  # looks forward, down by p
    np.testing.assert_allclose(r[:, 0], [0, -1, 0], atol=1e-12)                       # x right
    q = quaternion_from_matrix(r)
    np.testing.assert_allclose(rotation(q), r, atol=1e-12)
    assert q[3] >= 0


def test_quaternion_from_matrix_all_branches() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        r = rotation(tuple(q))
        np.testing.assert_allclose(rotation(quaternion_from_matrix(r)), r, atol=1e-9)


def test_odometry_and_tf() -> None:
    f = RosbagsFactory()
    store = typestore()
    msg = odometry(f, 7, "odom", "base_link", 1.5, -2.0, 0.5, vx=1.0, wz=0.1)
    back = store.deserialize_cdr(store.serialize_cdr(msg, "nav_msgs/msg/Odometry"), "nav_msgs/msg/Odometry")
    assert odometry_pose(back) == pytest.approx((1.5, -2.0, 0.5))
    assert (back.child_frame_id, back.twist.twist.linear.x, back.twist.twist.angular.z) == ("base_link", 1.0, 0.1)
    with pytest.raises(AdapterError, match="finite"):
        odometry(f, 7, "odom", "base_link", math.nan, 0, 0)
    t = transform_stamped(f, 7, "base_link", "camera", (0, 0, 1.5), (0, 0, 0, 2))
    assert t.transform.rotation.w == 1.0 and t.header.frame_id == "base_link"
    tf = tf_message(f, [t])
    blob = store.serialize_cdr(tf, "tf2_msgs/msg/TFMessage")
    assert store.deserialize_cdr(blob, "tf2_msgs/msg/TFMessage").transforms[0].child_frame_id == "camera"
    with pytest.raises(AdapterError, match="invalid"):
        transform_stamped(f, 7, "a", "b", (0, 0), (0, 0, 0, 1))
    with pytest.raises(AdapterError, match="invalid"):
        transform_stamped(f, 7, "a", "b", (0, 0, 0), (0, 0, 0, 0))
