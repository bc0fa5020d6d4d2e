"""Ego motion: the speed profile, its analytic distance and inverse, and the pose along a road."""
from __future__ import annotations

import math

import numpy as np
import pytest

from stmot_ros.synth.road import Road
from stmot_ros.synth.trajectory import EgoTrajectory, SpeedProfile


def test_constant_speed() -> None:
    p = SpeedProfile(10.0, (0.0, 0.0), (1.0, 1.0), (0.0, 0.0))
    assert float(p.speed(3.0)) == 10.0 and float(p.distance(2.5)) == 25.0 and float(p.distance(-1.0)) == -10.0
    assert float(p.time_at(25.0)) == pytest.approx(2.5)


def test_one_sine_by_hand() -> None:
    """v = 10 + sin(pi t): s(t) = 10 t - (cos(pi t) - 1) / pi."""
    p = SpeedProfile(10.0, (1.0, 0.0), (math.pi, 1.0), (0.0, 0.0))
    assert float(p.speed(0.5)) == pytest.approx(11.0)
    assert float(p.distance(1.0)) == pytest.approx(10.0 + 2.0 / math.pi)
    assert p.v_max == 11.0
    t = np.array([0.0, 0.3, 0.7, 4.2])
    np.testing.assert_allclose(p.time_at(p.distance(t)), t, atol=1e-9)


def test_random_profiles_stay_within_the_bounds() -> None:
    rng = np.random.default_rng(1)
    t = np.linspace(-5.0, 60.0, 2000)
    for _ in range(20):
        p = SpeedProfile.random(rng, 5.0, 15.0)
        v = p.speed(t)
        assert p.v_max <= 15.0 and v.min() >= 5.0 and v.max() <= 15.0


def test_pose_and_twist_along_a_straight_road() -> None:
    road = Road(-10.0, 1.0, np.arange(-10.0, 101.0), np.zeros(111), np.zeros(111), np.zeros(111))
    ego = EgoTrajectory(road, SpeedProfile(8.0, (0.0, 0.0), (1.0, 1.0), (0.0, 0.0)))
    x, y, yaw = (float(v) for v in ego.pose(2.0))
    assert (x, y, yaw) == (16.0, 0.0, 0.0)
    v, w = (float(a) for a in ego.twist(2.0))
    assert (v, w) == (8.0, 0.0)
    assert float(ego.time_at(40.0)) == pytest.approx(5.0)
