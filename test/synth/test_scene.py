"""Scene layout: movers' waypoints, their world pose, the no-overlap rule, and a seed giving one layout."""
from __future__ import annotations

import math

import numpy as np
import pytest

from stmot_ros.synth import preset
from stmot_ros.synth.road import Road
from stmot_ros.synth.scene import CAR, PEDESTRIAN, Mover, Scene, _Occupancy, build_scene, mover_world
from stmot_ros.synth.trajectory import EgoTrajectory, SpeedProfile


def _mover(kind: str, times: list[float], s: list[float], lateral: list[float], reverse: bool = False) -> Mover:
    return Mover(1, kind, 4.0, 1.8, 1.5, np.array(times), np.array(s), np.array(lateral), reverse, 0)


def test_road_coords_interpolate_the_waypoints_and_hold_outside_them() -> None:
    m = _mover(PEDESTRIAN, [0.0, 10.0], [0.0, 20.0], [1.0, 1.0])
    assert m.road_coords(5.0) == (10.0, 1.0, 2.0, 0.0)
    assert m.road_coords(-1.0) == (0.0, 1.0, 0.0, 0.0)    # held before the first waypoint, not moving
    assert m.road_coords(11.0) == (20.0, 1.0, 0.0, 0.0)
    assert _mover(CAR, [0.0], [7.0], [-2.85]).road_coords(3.0) == (7.0, -2.85, 0.0, 0.0)


def test_walked_is_the_path_length_since_the_first_waypoint() -> None:
    m = _mover(PEDESTRIAN, [0.0, 1.0, 2.0], [0.0, 3.0, 3.0], [0.0, 0.0, 4.0])
    assert (m.walked(1.0), m.walked(1.5), m.walked(2.0)) == (3.0, 5.0, 7.0)


def _straight_scene(*movers: Mover) -> Scene:
    n = 201
    road = Road(-100.0, 1.0, np.arange(-100.0, 101.0), np.zeros(n), np.zeros(n), np.zeros(n))
    ego = EgoTrajectory(road, SpeedProfile(10.0, (0.0, 0.0), (1.0, 1.0), (0.0, 0.0)))
    return Scene(road, ego, movers, (), 10.0, 0.0)


def test_mover_world_pose_and_heading() -> None:
    walker = _mover(PEDESTRIAN, [0.0, 10.0], [10.0, 0.0], [2.0, 2.0])   # walking towards -s
    scene = _straight_scene(walker)
    x, y, heading, vx, vy = mover_world(scene, walker, 5.0)
    assert (x, y, vx, vy) == (5.0, 2.0, -1.0, 0.0) and heading == pytest.approx(math.pi)
    car = _mover(CAR, [0.0], [20.0], [3.5], reverse=True)              # parked, facing -s
    assert mover_world(scene, car, 1.0) == pytest.approx((20.0, 3.5, math.pi, 0.0, 0.0))
    standing = _mover(PEDESTRIAN, [0.0], [5.0], [-5.0])
    assert mover_world(scene, standing, 1.0)[2] == pytest.approx(math.pi / 2)  # faces across the road


def test_occupancy_rejects_a_footprint_that_would_overlap_an_accepted_one() -> None:
    t = np.arange(0.0, 5.0, 0.1)
    occ = _Occupancy(t, np.zeros_like(t))     # ego standing at s = 0
    one = np.array([0.0])
    window = occ.claim(one, np.array([5.0]), np.array([0.0]), (1.0, 1.0))
    assert window is not None and window[0] < 0.0 and window[1] > 4.9
    assert occ.claim(one, np.array([6.5]), np.array([0.0]), (1.0, 1.0)) is None      # 1.5 m apart < 2 m
    assert occ.claim(one, np.array([5.0]), np.array([2.5]), (1.0, 1.0)) is not None  # beside it, 2.5 m across
    assert occ.claim(one, np.array([300.0]), np.array([0.0]), (1.0, 1.0)) is None    # never near the ego


def test_a_seed_gives_one_layout_and_ids_count_from_one() -> None:
    o = preset("default", duration=5.0)
    a, b = build_scene(o, np.random.default_rng(2)), build_scene(o, np.random.default_rng(2))
    assert [m.id for m in a.movers] == list(range(1, len(a.movers) + 1))
    assert [(m.kind, m.style, m.s.tolist()) for m in a.movers] == [(m.kind, m.style, m.s.tolist()) for m in b.movers]
    assert a.t_end == pytest.approx((o.frames - 1) / o.fps)
    other = build_scene(o, np.random.default_rng(3))
    assert [m.style for m in other.movers] != [m.style for m in a.movers]
