"""Tests of stmot_ros.core.calibration with hand-made poses and cameras (no data needed)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from stmot_ros.core.calibration import (
    CalibrationError,
    CameraModel,
    EgoPose,
    PoseBuffer,
    azimuth,
    crossing_fraction,
    ground_distance,
    interpolate_crossing,
    interpolate_pose,
    within_safe_distance,
    world_positions,
    world_positions_and_distances,
    wrap_angle,
)
from stmot_ros.errors import StmotError

DEG = math.pi / 180.0


def ang_diff(a: float, b: float) -> float:
    return abs(wrap_angle(a - b))


# ---------------------------------------------------------------- time calibration (the ego pose)

def test_error_type() -> None:
    assert issubclass(CalibrationError, StmotError)


def test_wrap_angle_range() -> None:
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(0.0) == 0.0
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def test_midpoint_interpolation() -> None:
    s = [EgoPose(0.0, 0.0, 0.0, 0.0), EgoPose(1.0, 2.0, -4.0, 0.5), EgoPose(3.0, 4.0, 0.0, -0.5)]
    p = interpolate_pose(s, 0.5)
    assert (p.t, p.x, p.y, p.yaw) == pytest.approx((0.5, 1.0, -2.0, 0.25))
    p = interpolate_pose(s, 2.5)
    assert (p.x, p.y, p.yaw) == pytest.approx((3.5, -1.0, -0.25))


@pytest.mark.parametrize("y0,y1", [(170.0, -170.0), (-170.0, 170.0)])
def test_yaw_wraps_through_shortest_arc(y0: float, y1: float) -> None:
    s = [EgoPose(0.0, 0.0, 0.0, y0 * DEG), EgoPose(2.0, 0.0, 0.0, y1 * DEG)]
    mid = interpolate_pose(s, 1.0).yaw
    assert ang_diff(mid, math.pi) < 1e-12
    assert -math.pi < mid <= math.pi
    q = interpolate_pose(s, 0.5).yaw  # a quarter of the 20 deg arc from y0
    assert ang_diff(q, (y0 + math.copysign(5.0, y0)) * DEG) < 1e-12


def test_exact_hit_returns_sample() -> None:
    s = [EgoPose(0.0, 0.0, 0.0, 0.0), EgoPose(1.0, 1.0, 1.0, 1.0), EgoPose(2.0, 5.0, 5.0, 2.0)]
    for sample in s:
        assert interpolate_pose(s, sample.t) is sample


def test_array_samples() -> None:
    arr = np.array([[0.0, 0.0, 0.0, 0.0], [2.0, 4.0, 2.0, 1.0]])
    p = interpolate_pose(arr, 0.5)
    assert (p.x, p.y, p.yaw) == pytest.approx((1.0, 0.5, 0.25))
    with pytest.raises(CalibrationError):
        interpolate_pose(np.zeros((3, 3)), 0.0)


def test_out_of_range_and_extrapolation() -> None:
    s = [EgoPose(1.0, 0.0, 0.0, 0.0), EgoPose(2.0, 1.0, 0.0, 0.1)]
    for t in (0.99, 2.01):
        with pytest.raises(CalibrationError, match="outside the pose span"):
            interpolate_pose(s, t)
    lin = interpolate_pose(s, 2.05, max_extrapolation=0.1)
    assert (lin.t, lin.x, lin.yaw) == pytest.approx((2.05, 1.05, 0.105))
    hold = interpolate_pose(s, 0.95, max_extrapolation=0.1, extrapolate="hold")
    assert (hold.t, hold.x, hold.yaw) == pytest.approx((0.95, 0.0, 0.0))
    with pytest.raises(CalibrationError):
        interpolate_pose(s, 2.5, max_extrapolation=0.1)
    with pytest.raises(CalibrationError):
        interpolate_pose([], 0.0)
    with pytest.raises(CalibrationError, match=r"samples\[1\]"):
        interpolate_pose([EgoPose(1.0, 0, 0, 0), EgoPose(1.0, 1, 0, 0)], 1.0)


def test_pose_buffer_ordering_and_bound() -> None:
    buf = PoseBuffer(maxlen=5)
    assert buf.span is None and len(buf) == 0
    for k in range(12):
        assert buf.add(EgoPose(float(k), float(2 * k), 0.0, 0.0))
        assert len(buf) == min(k + 1, 5)
    assert buf.span == (7.0, 11.0)
    assert [p.t for p in buf.poses()] == [7.0, 8.0, 9.0, 10.0, 11.0]
    assert buf.at(9.5).x == pytest.approx(19.0)
    assert buf.at(8.0).x == 16.0
    with pytest.raises(CalibrationError):
        buf.at(6.5)  # dropped from the buffer
    assert not buf.add(EgoPose(10.5, 0.0, 0.0, 0.0))  # time went backwards: rejected, nothing stored
    assert buf.span == (7.0, 11.0) and len(buf) == 5
    assert buf.add(EgoPose(11.0, 99.0, 0.0, 0.0))  # same stamp replaces the newest sample
    assert buf.at(11.0).x == 99.0 and len(buf) == 5
    with pytest.raises(CalibrationError):
        buf.add(EgoPose(12.0, math.nan, 0.0, 0.0))
    buf.clear()
    assert buf.span is None and buf.add(EgoPose(0.0, 0.0, 0.0, 0.0))


def test_pose_buffer_matches_interpolate_pose() -> None:
    rng = np.random.default_rng(0)
    ts = np.cumsum(rng.uniform(0.01, 0.1, 200))
    poses = [EgoPose(float(t), *map(float, rng.normal(size=2)), float(rng.uniform(-math.pi, math.pi)))
             for t in ts]
    buf = PoseBuffer(maxlen=50)
    for p in poses:
        buf.add(p)
    tail = poses[-50:]
    for t in rng.uniform(tail[0].t, tail[-1].t, 40):
        a, b = buf.at(float(t)), interpolate_pose(tail, float(t))
        assert (a.x, a.y, a.yaw) == (b.x, b.y, b.yaw)


# ---------------------------------------------------------------- camera model

def test_camera_constructors() -> None:
    cam = CameraModel.from_fov(640, 480, 90.0, 1.5, 0.0)
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == pytest.approx((320.0, 320.0, 320.0, 240.0))
    k = [500.0, 0.0, 300.0, 0.0, 510.0, 200.0, 0.0, 0.0, 1.0]
    cam2 = CameraModel.from_k(k, 640, 480, 1.2, 0.1, mount_x=1.0)
    assert (cam2.fx, cam2.fy, cam2.cx, cam2.cy, cam2.mount_x) == (500.0, 510.0, 300.0, 200.0, 1.0)
    assert cam2.horizon_row == pytest.approx(200.0 - 510.0 * math.tan(0.1))
    for bad in (dict(mount_height=0.0), dict(pitch=math.pi / 2), dict(fx=0.0)):
        args = dict(fx=500.0, fy=500.0, cx=320.0, cy=240.0, width=640, height=480, mount_height=1.5, pitch=0.0)
        args.update(bad)
        with pytest.raises(CalibrationError):
            CameraModel(**args)


# ---------------------------------------------------------------- space calibration (eqs. 2-3)

CAM_FLAT = CameraModel(fx=600.0, fy=600.0, cx=640.0, cy=360.0, width=1280, height=720, mount_height=1.6, pitch=0.0)
CAM_TILT = CameraModel(fx=700.0, fy=690.0, cx=630.0, cy=350.0, width=1280, height=720, mount_height=1.4,
                       pitch=6.0 * DEG, mount_x=1.2, mount_y=-0.3)
POSES = [EgoPose(0.0, 0.0, 0.0, 0.0), EgoPose(0.0, 0.0, 0.0, 90 * DEG), EgoPose(0.0, 0.0, 0.0, -135 * DEG),
         EgoPose(0.0, 12.5, -7.25, 30 * DEG), EgoPose(0.0, -40.0, 3.0, 179.9 * DEG)]


def project_ground_point(xw: float, yw: float, cam: CameraModel, pose: EgoPose) -> tuple[float, float]:
    """Hand-written forward projection of the odom ground point (xw, yw, 0) into pixel (u, v)."""
    dx, dy = xw - pose.x, yw - pose.y
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    xb, yb = c * dx + s * dy, -s * dx + c * dy  # base_link (x forward, y left)
    px, py, pz = xb - cam.mount_x, yb - cam.mount_y, -cam.mount_height  # relative to the camera
    sp, cp = math.sin(cam.pitch), math.cos(cam.pitch)
    x_opt = -py  # right
    y_opt = -sp * px - cp * pz  # down
    z_opt = cp * px - sp * pz  # forward
    assert z_opt > 0
    return cam.cx + cam.fx * x_opt / z_opt, cam.cy + cam.fy * y_opt / z_opt


def foot_box(u: float, v: float, w: float = 40.0, h: float = 90.0) -> list[float]:
    return [u - w / 2.0, v - h, w, h]


def test_azimuth() -> None:
    a = azimuth(np.array([CAM_FLAT.cx, CAM_FLAT.cx - CAM_FLAT.fx, CAM_FLAT.cx + CAM_FLAT.fx]), CAM_FLAT)
    assert a == pytest.approx([0.0, math.pi / 4, -math.pi / 4], abs=1e-15)


def test_ground_distance_known_point() -> None:
    v = CAM_FLAT.cy + CAM_FLAT.fy * CAM_FLAT.mount_height / 10.0  # 10 m straight ahead
    assert ground_distance(np.array([v]), np.array([CAM_FLAT.cx]), CAM_FLAT) == pytest.approx([10.0], abs=1e-12)


def _targets(pose: EgoPose) -> list[tuple[float, float, float]]:
    """Ground points at known (distance, bearing) from base_link, expressed in odom."""
    out = []
    for d, th in [(5.0, 0.0), (10.0, 20 * DEG), (25.0, -15 * DEG), (40.0, 5 * DEG), (8.0, -30 * DEG)]:
        out.append((pose.x + d * math.cos(pose.yaw + th), pose.y + d * math.sin(pose.yaw + th), d))
    return out


@pytest.mark.parametrize("pose", POSES)
def test_round_trip_flat_camera_paper_equations(pose: EgoPose) -> None:
    tg = _targets(pose)
    uv = np.array([project_ground_point(x, y, CAM_FLAT, pose) for x, y, _ in tg])
    d = ground_distance(uv[:, 1], uv[:, 0], CAM_FLAT)
    th = azimuth(uv[:, 0], CAM_FLAT)
    assert d == pytest.approx([t[2] for t in tg], abs=1e-6)
    xy_eq = np.stack([pose.x + d * np.cos(pose.yaw + th), pose.y + d * np.sin(pose.yaw + th)], axis=1)
    truth = np.array([(x, y) for x, y, _ in tg])
    np.testing.assert_allclose(xy_eq, truth, atol=1e-6, rtol=0)
    boxes = np.array([foot_box(u, v) for u, v in uv])
    for bearing in ("exact", "paper"):  # identical for a level camera without lateral offset
        np.testing.assert_allclose(world_positions(boxes, CAM_FLAT, pose, bearing=bearing), truth, atol=1e-6, rtol=0)


@pytest.mark.parametrize("pose", POSES)
def test_round_trip_tilted_offset_camera(pose: EgoPose) -> None:
    tg = _targets(pose)
    uv = np.array([project_ground_point(x, y, CAM_TILT, pose) for x, y, _ in tg])
    boxes = np.array([foot_box(u, v) for u, v in uv])
    pos, dist = world_positions_and_distances(boxes, CAM_TILT, pose)
    np.testing.assert_allclose(pos, [(x, y) for x, y, _ in tg], atol=1e-6, rtol=0)
    np.testing.assert_allclose(dist, [t[2] for t in tg], atol=1e-6, rtol=0)
    np.testing.assert_allclose(ground_distance(uv[:, 1], uv[:, 0], CAM_TILT), dist, atol=1e-9, rtol=0)


def test_rows_above_horizon_are_infinite() -> None:
    for cam in (CAM_FLAT, CAM_TILT):
        vs = np.array([0.0, cam.horizon_row - 1.0, cam.horizon_row, cam.horizon_row + 1.0])
        d = ground_distance(vs, np.full(4, cam.cx), cam)
        assert np.isinf(d[:3]).all() and np.isfinite(d[3]) and d[3] > 0
        boxes = np.array([foot_box(cam.cx, v) for v in vs])
        pos, dist = world_positions_and_distances(boxes, cam, POSES[3])
        assert np.isinf(dist[:3]).all() and np.isnan(pos[:3]).all() and np.isfinite(pos[3]).all()
        assert not within_safe_distance(dist, 1e9)[:3].any()


def test_empty_boxes() -> None:
    pos, dist = world_positions_and_distances(np.zeros((0, 4)), CAM_FLAT, POSES[0])
    assert pos.shape == (0, 2) and dist.shape == (0,)


# ---------------------------------------------------------------- class size priors (optional arguments)

CAM_100 = CameraModel(100.0, 100.0, 50.0, 50.0, 100, 100, 1.5, 0.0)


def test_size_priors_default_and_unknown_are_the_foot() -> None:
    boxes = np.array([foot_box(u, v) for u, v in [(640.0, 500.0), (300.0, 420.0)]])
    foot = world_positions_and_distances(boxes, CAM_TILT, POSES[3])
    for kwargs in ({"heights_m": None, "footprints_m": None}, {"heights_m": math.nan},
                   {"heights_m": np.array([math.nan, math.nan]), "footprints_m": [math.nan, math.nan]}):
        pos, dist = world_positions_and_distances(boxes, CAM_TILT, POSES[3], **kwargs)
        assert np.array_equal(pos, foot[0]) and np.array_equal(dist, foot[1])


def test_heights_place_by_box_height() -> None:
    # box centre (60, 50), 20 px tall, 1.6 m: depth 100 * 1.6 / 20 = 8 m, 0.8 m right -> base_link (8, -0.8);
    # the vehicle at (1, 2) heading +y (yaw 90 deg): odom (1 + 0.8, 2 + 8)
    pose = EgoPose(0.0, 1.0, 2.0, 90 * DEG)
    boxes = np.array([[50.0, 40.0, 20.0, 20.0], [50.0, 40.0, 20.0, 20.0]])
    pos, dist = world_positions_and_distances(boxes, CAM_100, pose, heights_m=np.array([1.6, math.nan]))
    assert pos[0] == pytest.approx([1.8, 10.0])
    assert dist[0] == pytest.approx(math.hypot(8.0, 0.8))
    # the second height is unknown: its foot row 60 is 0.1 below the axis -> 1.5 / 0.1 = 15 m, 1.5 m right
    assert dist[1] == pytest.approx(math.hypot(15.0, 1.5))


def test_footprints_move_the_foot_to_the_centre() -> None:
    # foot (50, 60): 15 m straight ahead; the box is 10 px = 1.5 m wide, narrower than a 4 x 2 footprint, so
    # it is seen end-on and the centre is 4 / 2 m further: 17 m
    box = np.array([[45.0, 40.0, 10.0, 20.0]])
    pos, dist = world_positions_and_distances(box, CAM_100, POSES[0], footprints_m=(4.0, 2.0))
    assert pos[0] == pytest.approx([17.0, 0.0]) and dist[0] == pytest.approx(17.0)
    # with the height too (20 px, 1.5 m): depth 7.5 m; 10 px there is 0.75 m: end-on again -> 9.5 m
    pos, dist = world_positions_and_distances(box, CAM_100, POSES[0], heights_m=1.5, footprints_m=(4.0, 2.0))
    assert pos[0] == pytest.approx([9.5, 0.0])


@pytest.mark.parametrize("kwargs,match", [
    ({"heights_m": -1.0}, "heights_m"), ({"heights_m": np.array([1.5, 1.5, 1.5])}, "heights_m"),
    ({"heights_m": math.inf}, "heights_m"), ({"footprints_m": (4.0, 2.0, 1.0)}, "footprints_m"),
    ({"footprints_m": (4.0, 0.0)}, "footprints_m")])
def test_size_prior_bad_values(kwargs: dict, match: str) -> None:
    boxes = np.array([[45.0, 40.0, 10.0, 20.0], [10.0, 40.0, 10.0, 20.0]])
    with pytest.raises(CalibrationError, match=match):
        world_positions_and_distances(boxes, CAM_100, POSES[0], **kwargs)


def test_safe_distance_mask() -> None:
    d = np.array([0.0, 5.0, 29.999, 30.0, 30.001, np.inf, np.nan])
    assert within_safe_distance(d, 30.0).tolist() == [True, True, True, True, False, False, False]
    with pytest.raises(CalibrationError):
        within_safe_distance(d, 0.0)


# ---------------------------------------------------------------- crossing time

def test_crossing_linear_approach() -> None:
    ego = EgoPose(0.0, 0.0, 0.0, 0.0)
    # object closes from 30 m to 20 m in 1 s: crosses 25 m at t = 10.5
    t = interpolate_crossing(10.0, (30.0, 0.0), 11.0, (20.0, 0.0), ego, ego, 25.0)
    assert t == pytest.approx(10.5, abs=1e-12)


def test_crossing_leaving_with_moving_ego() -> None:
    # parked object; vehicle drives away along y at 10 m/s from 15 m to 25 m: leaves 20 m at t = 0.5
    e0, e1 = EgoPose(0.0, 0.0, -15.0, 0.0), EgoPose(1.0, 0.0, -25.0, 0.0)
    t = interpolate_crossing(0.0, (0.0, 0.0), 1.0, (0.0, 0.0), e0, e1, 20.0)
    assert t == pytest.approx(0.5, abs=1e-12)


def test_crossing_tangential_exact() -> None:
    # object passes at lateral offset 3 m, relative x from 8 -> 0 over 2 s; |r| = 5 at x = 4 -> t = 1
    ego = EgoPose(0.0, 0.0, 0.0, 0.0)
    t = interpolate_crossing(0.0, (8.0, 3.0), 2.0, (0.0, 3.0), ego, ego, 5.0)
    assert t == pytest.approx(1.0, abs=1e-12)


def test_crossing_point_is_the_linear_interpolation_of_the_target_at_the_crossing() -> None:
    """Eq. 1: vehicle at (0, 0) then (2, 0); the target from (10, 4) to (14, 8), i.e. relative to the vehicle
    from (10, 4) (10.8 m) to (12, 8) (14.4 m): it crosses 13 m where |(10 + 2s, 4 + 4s)| = 13."""
    e0, e1 = EgoPose(0.0, 0.0, 0.0, 0.0), EgoPose(1.0, 2.0, 0.0, 0.0)
    s = crossing_fraction((10.0, 4.0), (14.0, 8.0), e0, e1, 13.0)
    # (10 + 2s)^2 + (4 + 4s)^2 = 169  ->  20 s^2 + 72 s - 53 = 0  ->  s = (-72 + sqrt(72^2 + 80 * 53)) / 40
    assert s == pytest.approx((-72.0 + math.sqrt(72.0 ** 2 + 80.0 * 53.0)) / 40.0, abs=1e-12)
    point = np.array([10.0, 4.0]) + s * np.array([4.0, 4.0])
    assert np.hypot(*(point - (2.0 * s, 0.0))) == pytest.approx(13.0, abs=1e-9)  # on the circle around the ego
    assert crossing_fraction((13.0, 0.0), (20.0, 0.0), e0, e1, 13.0) == 0.0
    with pytest.raises(CalibrationError, match="do not bracket"):
        crossing_fraction((1.0, 0.0), (2.0, 0.0), e0, e1, 13.0)


def test_crossing_errors_and_endpoints() -> None:
    ego = EgoPose(0.0, 0.0, 0.0, 0.0)
    assert interpolate_crossing(0.0, (25.0, 0.0), 1.0, (10.0, 0.0), ego, ego, 25.0) == 0.0
    with pytest.raises(CalibrationError, match="do not bracket"):
        interpolate_crossing(0.0, (30.0, 0.0), 1.0, (28.0, 0.0), ego, ego, 25.0)
    with pytest.raises(CalibrationError):
        interpolate_crossing(1.0, (30.0, 0.0), 1.0, (20.0, 0.0), ego, ego, 25.0)


def test_pose_buffer_keeps_the_last_max_age_seconds() -> None:
    """With ``max_age`` (the node's odom_buffer) the buffer holds the samples at most that old beside the newest;
    a changed max_age applies from the next sample on."""
    buf = PoseBuffer(maxlen=10_000, max_age=2.0)
    for k in range(101):                       # 10 s at 10 Hz
        buf.add(EgoPose(k / 10, float(k), 0.0, 0.0))
    assert buf.span == (8.0, 10.0) and len(buf) == 21
    with pytest.raises(CalibrationError, match="outside the pose span"):
        buf.at(7.5)                            # dropped: more than 2 s before the newest
    assert buf.at(8.05).x == pytest.approx(80.5)
    buf.max_age = 0.5
    buf.add(EgoPose(10.1, 101.0, 0.0, 0.0))
    assert buf.span == (9.6, 10.1) and [p.x for p in buf.poses()] == [96.0, 97.0, 98.0, 99.0, 100.0, 101.0]
    with pytest.raises(CalibrationError, match="must be > 0"):
        PoseBuffer(max_age=0.0)
