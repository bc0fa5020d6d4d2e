"""Projection in CameraModel's conventions, the road and the ego trajectory."""
from __future__ import annotations

import math

import numpy as np
import pytest

from stmot_ros.core.calibration import CameraModel, ground_points, world_positions_and_distances, EgoPose
from stmot_ros.synth import preset
from stmot_ros.synth.projection import CameraGeometry, clip_near
from stmot_ros.synth.road import build_road
from stmot_ros.synth.scene import build_scene


@pytest.fixture
def cam() -> CameraModel:
    return CameraModel.from_fov(1280, 720, 60.0, 1.5, math.radians(3.0))


def test_ground_points_invert_the_projection(cam: CameraModel) -> None:
    geo = CameraGeometry(cam)
    rng = np.random.default_rng(0)
    pose = (12.0, -4.0, 2.5)
    for _ in range(200):
        d, bearing = rng.uniform(3, 80), rng.uniform(-0.5, 0.5)
        world = np.array([[pose[0] + d * math.cos(pose[2] + bearing), pose[1] + d * math.sin(pose[2] + bearing), 0.0]])
        pc = geo.world_to_camera(world, pose)
        if pc[0, 2] <= 0:
            continue
        (u, v), = geo.project(pc)
        g = ground_points(np.array(v), np.array(u), cam)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        back = (pose[0] + c * g[0] - s * g[1], pose[1] + s * g[0] + c * g[1])
        assert np.allclose(back, world[0, :2], atol=1e-9)


def test_optical_axis_and_horizon(cam: CameraModel) -> None:
    geo = CameraGeometry(cam)
    pose = (0.0, 0.0, 0.0)
    far = geo.world_to_camera(np.array([[1e6, 0.0, cam.mount_height]]), pose)
    (u, v), = geo.project(far)
    assert math.isclose(u, cam.cx, abs_tol=1e-6) and math.isclose(v, cam.horizon_row, abs_tol=1e-3)
    ahead = geo.world_to_camera(np.array([[10.0, 0.0, cam.mount_height - 10.0 * math.tan(cam.pitch)]]), pose)
    assert np.allclose(geo.project(ahead)[0], (cam.cx, cam.cy))
    left = geo.project(geo.world_to_camera(np.array([[10.0, 2.0, 0.0]]), pose))[0]
    assert left[0] < cam.cx  # y left in base_link is image left


def test_billboard_foot_point_gives_the_world_position(cam: CameraModel) -> None:
    geo = CameraGeometry(cam)
    pose = EgoPose(0.0, 3.0, 1.0, -3.0)
    for lateral in (-5.0, 0.0, 4.0):
        foot = (pose.x + 20 * math.cos(pose.yaw) - lateral * math.sin(pose.yaw),
                pose.y + 20 * math.sin(pose.yaw) + lateral * math.cos(pose.yaw))
        box, depth, _ = geo.billboard(foot, 0.6, 1.75, (pose.x, pose.y, pose.yaw))
        tlwh = np.array([[box[0], box[1], box[2] - box[0], box[3] - box[1]]])
        pos, dist = world_positions_and_distances(tlwh, cam, pose)
        assert np.hypot(*(pos[0] - foot)) < 0.005 * dist[0]
        assert depth > 0


def test_cuboid_shows_only_faces_towards_the_camera(cam: CameraModel) -> None:
    geo = CameraGeometry(cam)
    faces, dist = geo.cuboid((20.0, 0.0), 0.0, 4.0, 1.8, 1.5, (0.0, 0.0, 0.0))
    assert {f.name for f in faces} == {"rear"} and 19 < dist < 21
    faces, _ = geo.cuboid((20.0, 5.0), 0.0, 4.0, 1.8, 1.5, (0.0, 0.0, 0.0))
    assert {f.name for f in faces} == {"rear", "right"}
    faces, _ = geo.cuboid((20.0, 0.0), math.pi, 4.0, 1.8, 1.2, (0.0, 0.0, 0.0))
    assert {f.name for f in faces} == {"front", "top"}  # camera at 1.5 m sees the roof of a 1.2 m box


def test_clip_near() -> None:
    quad = np.array([[0, 0, -1.0], [1, 0, -1.0], [1, 0, 3.0], [0, 0, 3.0]])
    out = clip_near(quad, 0.5)
    assert len(out) == 4 and out[:, 2].min() == pytest.approx(0.5)


def test_road_and_yaw_rate_limits() -> None:
    o = preset("curvy", duration=30.0)
    scene = build_scene(o, np.random.default_rng(3))
    t = np.linspace(0, scene.t_end, 2000)
    v, w = scene.ego.twist(t)
    assert v.min() >= o.speed_min - 1e-9 and v.max() <= o.speed_max + 1e-9
    assert np.abs(w).max() <= math.radians(o.max_yaw_rate_deg) + 1e-9
    assert np.abs(w).max() > math.radians(5.0)  # there are curves
    x, y, yaw = scene.ego.pose(t)
    dt = t[1] - t[0]
    # the pose is consistent with the twist: heading change = yaw rate, displacement = speed
    assert np.allclose(np.diff(yaw) / dt, 0.5 * (w[1:] + w[:-1]), atol=2e-3)
    assert np.allclose(np.hypot(np.diff(x), np.diff(y)) / dt, 0.5 * (v[1:] + v[:-1]), atol=1e-2)
    assert (x[0], y[0]) == (0.0, 0.0)
    road = build_road(np.random.default_rng(1), -10, 500, 0.02, (30, 60), (20, 90))
    assert abs(road.curvature).max() <= 0.02 + 1e-12
