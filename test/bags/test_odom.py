"""Ego motion for /odom: stationary or interpolated from a t,x,y,yaw CSV."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from stmot_ros.bags import BagError
from stmot_ros.bags.odom import frame_poses, read_odom_csv


def test_read_csv(tmp_path: Path) -> None:
    f = tmp_path / "o.csv"
    f.write_text("# recorded\nt, x, y, yaw\n\n0,0,0,0\n1.5,3,0,0.5\n")
    assert read_odom_csv(f).tolist() == [[0, 0, 0, 0], [1.5, 3, 0, 0.5]]
    f.write_text("")
    with pytest.raises(BagError, match="no odometry rows"):
        read_odom_csv(f)
    f.write_text("0,0,0,inf\n")
    with pytest.raises(BagError, match=r"o\.csv:1: non-finite"):
        read_odom_csv(f)


def test_stationary_and_interpolated() -> None:
    times = np.array([0.0, 0.5, 1.0])
    assert (frame_poses(None, times) == 0).all()
    samples = np.array([[0, 0, 0, math.pi - 0.1], [1, 1, 1, -math.pi + 0.1]])  # turns through +-pi
    p = frame_poses(samples, times)
    np.testing.assert_allclose(p[:, :2], [[0, 0], [0.5, 0.5], [1, 1]])
    assert abs(abs(p[1, 2]) - math.pi) < 1e-12  # the short arc, not through 0
    np.testing.assert_allclose(p[:, 5], [0.2, 0.2, 0.2])  # +0.2 rad in 1 s across +-pi
    with pytest.raises(BagError, match="outside the pose span"):
        frame_poses(samples, np.array([0.0, 2.0]))
