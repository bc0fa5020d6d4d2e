"""Ego-motion compensation from the camera model and two ego poses (hand-computed cases)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from stmot_ros.core.calibration import CameraModel, EgoPose, ground_points
from stmot_ros.core.config import preset
from stmot_ros.core.detection import Detections
from stmot_ros.core.ego_motion import (MAX_GROUND_SPEED, compensate, ground_velocity, moving_feet, project_ground,
                                       velocity_trust)
from stmot_ros.core.tracker import FrameInput, Tracker

CAM = CameraModel.from_fov(640, 480, 90.0, mount_height=1.5, pitch=0.0)  # fx = fy = 320, cx 320, cy 240


def test_projection_by_hand_and_inverse_of_ground_points() -> None:
    u, v, depth = project_ground(np.array([[10.0, 2.0]]), CAM)  # 10 m ahead, 2 m left
    assert u[0] == pytest.approx(320 - 320 * 2 / 10) and v[0] == pytest.approx(240 + 320 * 1.5 / 10)
    assert depth[0] == pytest.approx(10.0)
    pitched = CameraModel(300.0, 310.0, 330.0, 250.0, 640, 480, 1.65, 0.05, mount_x=0.3, mount_y=-0.1)
    pts = np.array([[5.0, -1.0], [20.0, 3.0], [60.0, 0.5]])
    u, v, _ = project_ground(pts, pitched)
    assert ground_points(v, u, pitched) == pytest.approx(pts, abs=1e-9)


def _box_of(world: np.ndarray, pose: EgoPose, size_m: tuple[float, float] = (1.8, 1.5)) -> np.ndarray:
    """The tlwh box of an object of width x height ``size_m`` standing at ``world`` seen from ``pose``."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    d = world - np.array([pose.x, pose.y])
    base = np.array([[c * d[0] + s * d[1], -s * d[0] + c * d[1]]])
    u, v, z = project_ground(base, CAM)
    w, h = CAM.fx * size_m[0] / z[0], CAM.fy * size_m[1] / z[0]
    return np.array([u[0] - w / 2, v[0] - h, w, h])


def test_a_static_object_is_moved_and_scaled_onto_its_next_box() -> None:
    """Driving 1 m forward while turning 0.02 rad left: the parked car 12 m ahead, 3 m right, lands on its new
    box exactly (centre column, foot row, size); velocities scale by the depth ratio."""
    world = np.array([12.0, -3.0])
    before, now = EgoPose(0.0, 0.0, 0.0, 0.0), EgoPose(0.1, 1.0, 0.0, 0.02)
    b0, b1 = _box_of(world, before), _box_of(world, now)
    mean = np.array([[b0[0] + b0[2] / 2, b0[1] + b0[3] / 2, b0[2], b0[3], 1.0, 1.0, 0.0, 0.0]])
    out = compensate(mean, world[None], CAM, before, now)
    expected = [b1[0] + b1[2] / 2, b1[1] + b1[3] / 2, b1[2], b1[3]]
    assert out[0, :4] == pytest.approx(expected, rel=1e-9)
    scale = b1[3] / b0[3]
    assert out[0, 4:6] == pytest.approx([scale, scale]) and scale > 1.0


def test_without_a_world_position_only_the_heading_shift() -> None:
    mean = np.array([[100.0, 200.0, 20.0, 40.0, 0, 0, 0, 0]])
    out = compensate(mean, np.full((1, 2), np.nan), CAM, EgoPose(0, 0, 0, 0.0), EgoPose(0.1, 5.0, 0, 0.05))
    assert out[0].tolist() == pytest.approx([100.0 + 320 * 0.05, 200.0, 20.0, 40.0, 0, 0, 0, 0])
    behind = compensate(mean, np.array([[-5.0, 0.0]]), CAM, EgoPose(0, 0, 0, 0.0), EgoPose(0.1, 0, 0, 0.0))
    assert behind[0].tolist() == mean[0].tolist()  # a foot point behind the camera: heading term (0) alone


@pytest.mark.parametrize("size_priors", [False, True])
def test_the_tracker_follows_a_parked_car_passed_at_speed_only_with_translation(size_priors: bool) -> None:
    """1.5 m per frame past a car parked 4 m to the right: its box grows and slides out fast; with the
    translation term one track follows it to the image edge, with the heading term alone it is lost. With size
    priors the published position is the car's centre, but the box foot is what is projected: the prediction
    lands on the next box exactly."""
    world = np.array([25.0, -4.0])
    ids = {}
    for translation in (True, False):
        cfg = preset("default").replace(adaptive_confidence=False, spatial=False, min_hits=1,
                                        fast_confirm_quantile=1.0, report_score_quantile=0.0, safe_distance=100.0,
                                        ego_motion_translation=translation, report_max_misses=0,
                                        size_priors=size_priors)
        tracker = Tracker(cfg)
        seen = []
        for k in range(12):
            pose = EgoPose(0.1 * k, 1.5 * k, 0.0, 0.0)
            box = _box_of(world, pose)
            if k and translation:
                tracker.tracks[0].mean[4:] = 0.0  # no velocity: the prediction is the compensation alone
                predicted = compensate(tracker.tracks[0].mean[None], tracker.tracks[0].foot_xy[None], CAM,
                                       EgoPose(0.1 * (k - 1), 1.5 * (k - 1), 0.0, 0.0), pose)[0]
                assert predicted[:4] == pytest.approx([box[0] + box[2] / 2, box[1] + box[3] / 2, box[2], box[3]],
                                                      rel=0.02)
            out = tracker.step(FrameInput(Detections(box[None], np.array([1.0]), np.array(["car"], dtype=object)),
                                          camera=CAM, ego_pose=pose))
            seen.append(out[0].track_id if out else None)
        ids[translation] = seen
    assert set(ids[True]) == {1}, ids[True]
    assert len({i for i in ids[False] if i is not None}) > 1, ids[False]


def test_ground_velocity_by_hand() -> None:
    foot, new = np.array([0.0, 0.0]), np.array([1.5, 0.3])
    assert ground_velocity(None, foot, 0.0, new, 0.1, 0.2) == pytest.approx([15.0, 3.0])  # the first step whole
    assert ground_velocity(np.array([10.0, 0.0]), foot, 0.0, new, 0.1, 0.2) == pytest.approx([11.0, 0.6])
    kept = np.array([1.0, 2.0])
    # a step of 100 m/s (over MAX_GROUND_SPEED, 50 m/s) is a jump of the box foot: the velocity stays
    assert ground_velocity(kept, foot, 0.0, np.array([6.0, 8.0]), 0.1, 0.2) is kept and MAX_GROUND_SPEED == 50.0
    assert ground_velocity(None, foot, 0.0, np.array([6.0, 8.0]), 0.1, 0.2) is None
    for args in [(None, 0.0, new, 0.1, 0.2), (foot, None, new, 0.1, 0.2), (foot, 0.0, None, 0.1, 0.2),
                 (foot, 0.1, new, 0.1, 0.2), (foot, 0.0, new, 0.1, 0.0), (foot, 0.0, np.array([np.nan, 0.0]), 0.1,
                                                                            0.2)]:
        assert ground_velocity(kept, *args) is kept, args  # unknown foot or stamp, no time, gain 0, NaN


def test_velocity_trust_falls_linearly_with_distance() -> None:
    d = np.array([0.0, 5.0, 15.0, 20.0, 35.0, np.nan])
    assert velocity_trust(d, 20.0) == pytest.approx([1.0, 0.75, 0.25, 0.0, 0.0, 0.0])
    assert velocity_trust(d, 0.0) == pytest.approx(np.zeros(6))  # distance 0: no velocity trusted anywhere


def test_moving_feet_move_each_foot_from_its_stamp_by_its_trusted_velocity() -> None:
    feet = np.array([[10.0, 0.0], [30.0, 0.0], [5.0, 0.0], [8.0, 2.0]])
    vel = np.array([[10.0, 0.0], [10.0, 0.0], [np.nan, np.nan], [0.0, -4.0]])
    stamps = np.array([0.0, 0.0, 0.0, 0.1])
    trust = np.array([0.5, 0.0, 1.0, 0.75])
    before, now = EgoPose(0.1, 0.0, 0.0, 0.0), EgoPose(0.2, 1.0, 0.0, 0.0)
    f0, f1 = moving_feet(feet, vel, stamps, trust, before, now)
    # the first at 5 m/s from 0 s: 0.5 m at `before` (0.1 s), 1.0 m at `now`; the second untrusted, the third
    # without a velocity (standing); the fourth measured at 0.1 s moves only from `before` to `now`, 3 m/s
    assert f0 == pytest.approx(np.array([[10.5, 0.0], [30.0, 0.0], [5.0, 0.0], [8.0, 2.0]]))
    assert f1 == pytest.approx(np.array([[11.0, 0.0], [30.0, 0.0], [5.0, 0.0], [8.0, 1.7]]))


def test_a_car_driving_ahead_at_the_vehicles_speed_keeps_its_box() -> None:
    """The vehicle drives 1.5 m and the car 6 m ahead drives the same: where it is at `now` is 1.5 m further,
    so the box stays; taken as standing it would grow by 6 / 4.5."""
    world, step = np.array([6.0, -1.0]), np.array([1.5, 0.0])
    before, now = EgoPose(0.0, 0.0, 0.0, 0.0), EgoPose(0.1, 1.5, 0.0, 0.0)
    b0 = _box_of(world, before)
    mean = np.array([[b0[0] + b0[2] / 2, b0[1] + b0[3] / 2, b0[2], b0[3], 1.0, 2.0, 0.5, 0.5]])
    moving = compensate(mean, world[None], CAM, before, now, (world + step)[None])
    assert moving[0] == pytest.approx(mean[0], rel=1e-9)
    standing = compensate(mean, world[None], CAM, before, now)
    assert standing[0, 3] == pytest.approx(b0[3] * 6.0 / 4.5, rel=1e-9)


@pytest.mark.parametrize("gain, one_track", [(0.2, True), (0.0, False)])
def test_the_tracker_keeps_a_car_driving_ahead_only_with_its_ground_velocity(gain: float, one_track: bool) -> None:
    """1.5 m per frame behind a car 6 m ahead, 1 m right, driving as fast: its box stays where it is. Taken as
    standing for each step, it is predicted 1.33 times larger every frame and its track is lost every few
    frames; with its ground velocity (learnt from its foot points) one track follows it, through two missed
    detections too."""
    world = np.array([6.0, -1.0])
    cfg = preset("default").replace(adaptive_confidence=False, spatial=False, temporal=False, min_hits=1,
                                    fast_confirm_quantile=1.0, report_score_quantile=0.0, safe_distance=100.0,
                                    report_max_misses=0, ego_motion_velocity_gain=gain)
    tracker = Tracker(cfg)
    ids = set()
    for k in range(14):
        pose = EgoPose(0.1 * k, 1.5 * k, 0.0, 0.0)
        box = _box_of(world + np.array([1.5 * k, 0.0]), pose)
        dets = Detections(box[None], np.array([1.0])) if k not in (7, 8) else Detections.empty()
        ids |= {o.track_id for o in tracker.step(FrameInput(dets, camera=CAM, ego_pose=pose))}
    assert (ids == {1}) is one_track, ids


def _two_frames_behind_a_car(speed: float = 15.0, ahead: float = 6.0,
                             distance: float = 1000.0) -> tuple[Tracker, np.ndarray, np.ndarray]:
    """A tracker that has seen a car ``ahead`` m ahead, 1 m right, driving forward at ``speed`` m/s in frames 0
    and 1 while the vehicle drives 15 m/s (its ground velocity learnt exactly from the two feet), its Kalman state
    then set to frame 1's box with no velocity so that a prediction is the compensation alone; the car's world
    position at frame 0 and its step per frame."""
    world, step = np.array([ahead, -1.0]), np.array([0.1 * speed, 0.0])
    cfg = preset("default").replace(adaptive_confidence=False, spatial=False, temporal=False, min_hits=1,
                                    fast_confirm_quantile=1.0, report_score_quantile=0.0, safe_distance=100.0,
                                    ego_motion_velocity_distance=distance)
    tracker = Tracker(cfg)
    for k in range(2):
        pose = EgoPose(0.1 * k, 1.5 * k, 0.0, 0.0)
        box = _box_of(world + k * step, pose)
        tracker.step(FrameInput(Detections(box[None], np.array([1.0])), camera=CAM, ego_pose=pose))
    assert tracker.tracks[0].foot_velocity == pytest.approx([speed, 0.0])
    tracker.tracks[0].mean = np.array([box[0] + box[2] / 2, box[1] + box[3] / 2, box[2], box[3], 0, 0, 0, 0.0])
    return tracker, world, step


def _predicted_box(tracker: Tracker) -> np.ndarray:
    x, y, w, h = tracker.tracks[0].mean[:4]
    return np.array([x - w / 2, y - h / 2, w, h])


def test_through_missed_frames_the_foot_moves_from_where_it_was_measured() -> None:
    """Four frames without detections of a car 8 m ahead driving 5 m/s (the vehicle 15 m/s): each step moves the
    foot from its measured position by the velocity times the time since that measurement (the stamp of its
    pose), so the predicted box stays on the car (within 0.5 %, what a trust of 1 - 8/1000 leaves); moving it
    one step from the measured foot every frame instead makes it 2 %, 9 % and 36 % too tall."""
    tracker, world, step = _two_frames_behind_a_car(speed=5.0, ahead=8.0)
    for k in (2, 3, 4, 5):
        pose = EgoPose(0.1 * k, 1.5 * k, 0.0, 0.0)
        tracker.step(FrameInput(Detections.empty(), camera=CAM, ego_pose=pose))
        assert _predicted_box(tracker) == pytest.approx(_box_of(world + k * step, pose), rel=0.01)


def test_the_velocity_is_trusted_by_the_distance_at_which_the_foot_was_measured() -> None:
    """At the default 20 m: the car 8 m ahead (7.07 m from the vehicle at frame 1, where its foot was measured)
    moves at 1 - 7.07 / 20 of its 5 m/s through four missed frames, though it comes 1 m closer every frame:
    the prediction is the compensation with that one trust, step after step."""
    tracker, _, _ = _two_frames_behind_a_car(speed=5.0, ahead=8.0, distance=20.0)
    t = tracker.tracks[0]
    foot, mean = t.foot_xy.copy(), t.mean.copy()
    trust = 1.0 - math.hypot(8.5 - 1.5, -1.0) / 20.0
    assert foot == pytest.approx([8.5, -1.0])

    def at(stamp: float) -> np.ndarray:  # the foot measured at 0.1 s, moving at the trusted velocity
        return (foot + trust * (stamp - 0.1) * np.array([5.0, 0.0]))[None]

    for k in (2, 3, 4, 5):
        before, now = EgoPose(0.1 * (k - 1), 1.5 * (k - 1), 0.0, 0.0), EgoPose(0.1 * k, 1.5 * k, 0.0, 0.0)
        mean = compensate(mean[None], at(before.t), CAM, before, now, at(now.t))[0]
        tracker.step(FrameInput(Detections.empty(), camera=CAM, ego_pose=now))
        assert tracker.tracks[0].mean[:4] == pytest.approx(mean[:4], rel=1e-9)


def test_a_gain_of_0_set_mid_stream_takes_every_object_as_standing() -> None:
    tracker, world, _ = _two_frames_behind_a_car()
    tracker.reconfigure(tracker.config.replace(ego_motion_velocity_gain=0.0))
    before, now = EgoPose(0.1, 1.5, 0.0, 0.0), EgoPose(0.2, 3.0, 0.0, 0.0)
    standing = compensate(tracker.tracks[0].mean[None], tracker.tracks[0].foot_xy[None], CAM, before, now)[0]
    tracker.step(FrameInput(Detections.empty(), camera=CAM, ego_pose=now))
    assert tracker.tracks[0].mean[:4] == pytest.approx(standing[:4])  # the learnt 15 m/s is not applied
    assert _predicted_box(tracker)[3] == pytest.approx(_box_of(world + np.array([1.5, 0.0]), before)[3] * 6 / 4.5,
                                                       rel=1e-6)
    t = tracker.tracks[0]
    tracker._learn_ground_velocity(t, t.foot_xy + 1.5)
    assert t.foot_velocity is None  # not learning: the old velocity is forgotten, not kept for later


def test_a_foot_off_the_ground_forgets_the_velocity() -> None:
    tracker, _, _ = _two_frames_behind_a_car()
    t = tracker.tracks[0]
    tracker._learn_ground_velocity(t, np.array([np.nan, np.nan]))
    assert t.foot_velocity is None
