"""The road: a tabulated centreline, road coordinates (s, lateral) to the world, and its curvature profile."""
from __future__ import annotations

import math

import numpy as np
import pytest

from stmot_ros.synth.road import Road, build_road, curvature_knots


def _straight(n: int = 3) -> Road:
    """The x axis from s = 0 to s = n - 1 on a 1 m grid."""
    zeros = np.zeros(n)
    return Road(0.0, 1.0, np.arange(n, dtype=float), zeros.copy(), zeros.copy(), zeros.copy())


def test_centre_interpolates_the_table_and_continues_straight_beyond_it() -> None:
    road = _straight()
    assert road.s_end == 2.0
    assert [float(v) for v in road.centre(0.5)] == [0.5, 0.0, 0.0]
    assert [float(v) for v in road.centre(5.0)] == [5.0, 0.0, 0.0]   # 3 m past the end
    assert [float(v) for v in road.centre(-1.0)] == [-1.0, 0.0, 0.0]


def test_lateral_is_to_the_left_of_the_direction_of_travel_and_rotation_turns_the_road() -> None:
    road = _straight()
    assert [float(v) for v in road.point(1.0, 2.0)] == [1.0, 2.0]      # heading +x: left is +y
    turned = road.rotated(math.pi / 2)                                 # now heading +y: left is -x
    x, y, h = (float(v) for v in turned.centre(1.0))
    assert (x, y, h) == pytest.approx((0.0, 1.0, math.pi / 2))
    assert [float(v) for v in turned.point(1.0, 1.0)] == pytest.approx([-1.0, 1.0])


def test_curvature_is_zero_outside_the_table() -> None:
    road = Road(0.0, 1.0, np.arange(3.0), np.zeros(3), np.zeros(3), np.array([0.0, 0.1, 0.0]))
    np.testing.assert_allclose(road.curvature_at(np.array([-1.0, 0.5, 1.0, 3.0])), [0.0, 0.05, 0.1, 0.0])


def test_without_curvature_the_road_is_the_x_axis_through_the_origin() -> None:
    road = build_road(np.random.default_rng(0), -10.0, 100.0, 0.0, (30.0, 60.0), (20.0, 90.0))
    assert road.s0 == pytest.approx(-10.0) and road.s_end == pytest.approx(100.0)
    x, y, h = road.centre(np.array([-10.0, 0.0, 42.0]))
    np.testing.assert_allclose(x, [-10.0, 0.0, 42.0], atol=1e-9)
    np.testing.assert_allclose(np.concatenate([y, h]), 0.0, atol=1e-12)


def test_each_curve_turns_by_an_angle_in_the_range() -> None:
    """The curvature integrates to the turn of each curve: ramp, arc and ramp give peak * (ramp + arc)."""
    ks, kv = curvature_knots(np.random.default_rng(4), 2000.0, 0.02, (30.0, 60.0), (20.0, 90.0))
    assert ks[0] == 0.0 and np.all(np.diff(ks) >= 0) and abs(kv).max() <= 0.02 + 1e-12
    # knots: start, straight end, then per curve (ramp end, arc end, ramp end, straight end)
    turns = []
    for i in range(1, len(ks) - 4, 4):
        seg_s, seg_k = ks[i:i + 4], kv[i:i + 4]
        turns.append(float(np.sum(0.5 * (seg_k[1:] + seg_k[:-1]) * np.diff(seg_s))))
    assert len(turns) >= 5
    assert all(math.radians(20.0) - 1e-9 <= abs(t) <= math.radians(90.0) + 1e-9 for t in turns), turns
