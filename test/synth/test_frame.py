"""One frame's ground truth: boxes by the pinhole model, distances, visibility from the label image."""
from __future__ import annotations

import math

import numpy as np
import pytest

from stmot_ros.core.calibration import CameraModel
from stmot_ros.synth.appearance import TextureBank
from stmot_ros.synth.frame import FrameBuilder, FrameTruth
from stmot_ros.synth.render import Renderer
from stmot_ros.synth.road import Road
from stmot_ros.synth.scene import PEDESTRIAN, Mover, Scene
from stmot_ros.synth.trajectory import EgoTrajectory, SpeedProfile

CAM = CameraModel.from_fov(640, 480, 90.0, 1.5, 0.0)   # fx = fy = 320, principal point (320, 240)


def _standing(ident: int, s: float, lateral: float = 0.0, width: float = 0.6, height: float = 1.75) -> Mover:
    return Mover(ident, PEDESTRIAN, 0.4, width, height, np.array([0.0]), np.array([s]), np.array([lateral]), False,
                 ident)


def _builder(*movers: Mover) -> FrameBuilder:
    n = 401
    road = Road(-100.0, 1.0, np.arange(-100.0, 301.0), np.zeros(n), np.zeros(n), np.zeros(n))
    ego = EgoTrajectory(road, SpeedProfile(10.0, (0.0, 0.0), (1.0, 1.0), (0.0, 0.0)))
    scene = Scene(road, ego, movers, (), 1.0, 0.0)
    return FrameBuilder(scene, CAM, TextureBank(0), Renderer(CAM, None, None, draw_images=False))


def test_a_pedestrian_ahead_gets_its_pinhole_box_distance_and_full_visibility() -> None:
    """Standing 10 m ahead, 0.6 x 1.75 m: u = 320 +- 320 * 0.3 / 10, v from 240 - 320 * 0.25 / 10 to
    240 + 320 * 1.5 / 10."""
    image, truth = _builder(_standing(1, 10.0)).build(1, 123, 0.0)
    assert image is None and (truth.frame, truth.stamp_ns, truth.t) == (1, 123, 0.0)
    assert truth.ego == (0.0, 0.0, 0.0) and truth.speed == 10.0 and truth.yaw_rate == 0.0
    assert truth.ids.tolist() == [1] and truth.kinds == (PEDESTRIAN,)
    np.testing.assert_allclose(truth.boxes_full[0], [310.4, 232.0, 19.2, 56.0], atol=1e-9)
    np.testing.assert_allclose(truth.boxes[0], truth.boxes_full[0])
    np.testing.assert_allclose(truth.world[0], [10.0, 0.0]) and np.testing.assert_allclose(truth.near[0], [10.0, 0.0])
    assert truth.distance[0] == pytest.approx(10.0)
    assert truth.visibility[0] > 0.9


def test_nearer_pedestrians_hide_farther_ones_and_one_behind_the_vehicle_is_not_listed() -> None:
    """At 20 m straight behind the one at 10 m: hidden (its box lies inside the nearer one's); 0.5 m to the
    left (8 px): partly hidden."""
    _, truth = _builder(_standing(1, 10.0), _standing(2, 20.0), _standing(3, -30.0)).build(1, 0, 0.0)
    assert truth.ids.tolist() == [1, 2]
    assert truth.visibility[0] > 0.9 and truth.visibility[1] == 0.0
    assert truth.distance.tolist() == pytest.approx([10.0, 20.0])
    _, truth = _builder(_standing(1, 10.0), _standing(2, 20.0, lateral=0.5)).build(1, 0, 0.0)
    assert truth.visibility[0] > 0.9 and 0.1 < truth.visibility[1] < 0.9


def test_rows_select_by_visibility_distance_and_a_box_in_the_image() -> None:
    nan4 = [math.nan] * 4
    truth = FrameTruth(1, 0, 0.0, (0.0, 0.0, 0.0), 0.0, 0.0, np.array([1, 2, 3, 4]), ("car",) * 4,
                       np.zeros((4, 2)), np.zeros((4, 2)), np.array([10.0, 60.0, 10.0, 10.0]),
                       np.ones((4, 4)), np.array([[0, 0, 5, 5], [0, 0, 5, 5], [0, 0, 5, 5], nan4], float),
                       np.array([0.5, 0.5, 0.1, 0.5]))
    assert truth.rows().tolist() == [0, 1, 2]
    assert truth.rows(min_visibility=0.2, max_distance=50.0).tolist() == [0]
