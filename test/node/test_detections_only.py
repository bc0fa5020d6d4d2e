"""The node without images and with several classes, in its own process over real DDS.

Detections-only: with ``use_images:=false`` (or ``auto`` and no image feature on) the node subscribes to no image
topic, and each detection array, with odometry and camera_info alone, is a frame: its tracks equal those of the
offline tracker (:class:`~stmot_ros.core.multiclass.MultiClassTracker`) on the same detections, camera and poses.
Several classes: a detection of one class never extends a track of another, and every track is published with
its own class id.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from msg_adapters.common import NS_PER_S
from msg_adapters.diagnostics import diagnostic_values
from test.node.harness import NS, harness, node_process
from test.ros_env import claim_domain, wait_for_subscriptions

pytest.importorskip("vision_msgs.msg")

T0 = 1_700_000_000 * NS
PERIOD = NS // 10  # 10 Hz, as KITTI
W, H, F = 640, 480, 500.0
CLASSES = ("car", "pedestrian", "car", "cyclist")
ARGS = ["-p", "use_images:=false", "-p", "reliable:=true", "-p", "diagnostics_period:=0.2",
        "-p", "max_queue_delay:=0.0", "-r", "detections:=/detections", "-r", "tracks:=/tracks", "-r", "odom:=/odom"]


def _detections(k: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Frame ``k``: four objects of three classes on the road, moving, with jitter and a missed detection now
    and then; tlwh boxes, scores (logits, as KITTI's), class ids."""
    boxes, scores, classes = [], [], []
    for i, cls in enumerate(CLASSES):
        if (k + 3 * i) % 11 == 0:
            continue  # a miss
        foot = 270.0 + 8 * i + 0.5 * k          # below the horizon (cy 240): 1.5 m * 500 / 30.. px = 25.. m away
        height = 60.0 if cls == "car" else 90.0
        x = 80.0 + 120 * i + (4.0 - 2 * i) * k
        boxes.append([x + rng.normal(0, 0.5), foot - height + rng.normal(0, 0.5), 50.0 if cls == "car" else 20.0,
                      height])
        scores.append(float(rng.uniform(-1.0, 12.0)))
        classes.append(cls)
    return np.array(boxes).reshape(-1, 4), np.array(scores), classes


def _ego(k: int) -> tuple[float, float, float]:
    """The vehicle's pose at frame ``k``: 1 m per frame forward, turning slowly left."""
    return 1.0 * k, 0.02 * k * k, 0.01 * k


def _offline(frames: list[tuple[int, np.ndarray, np.ndarray, list[str]]], odometry: list[Any]) -> list[list[Any]]:
    """What the offline tracker gives for the frames, with the node's camera model (mount from camera_height,
    no /tf_static) and the ego poses interpolated from the same odometry (as the node's pose buffer)."""
    from msg_adapters.common import header_ns
    from msg_adapters.geometry import odometry_pose
    from stmot_ros.core.calibration import CameraModel, EgoPose, PoseBuffer
    from stmot_ros.core.config import preset
    from stmot_ros.core.detection import Detections
    from stmot_ros.core.multiclass import MultiClassTracker
    from stmot_ros.core.tracker import FrameInput
    camera = CameraModel(F, F, W / 2, H / 2, W, H, 1.5, 0.0)
    poses = PoseBuffer()
    for msg in odometry:
        poses.add(EgoPose(header_ns(msg) / NS_PER_S, *odometry_pose(msg)))
    tracker = MultiClassTracker(preset("default"))
    out = []
    for stamp, boxes, scores, classes in frames:
        pose = poses.at(stamp / NS_PER_S, max_extrapolation=0.5, extrapolate="hold")
        labels = np.array(classes, dtype=object)
        out.append(tracker.step(FrameInput(Detections(boxes, scores, labels), None, camera, pose)))
    return out


def _published(msg: Any) -> list[tuple[int, str, list[float], tuple[float, float]]]:
    """(track id, class id, tlwh box, world position) of each track of a tracks message."""
    rows = []
    for d in msg.detections:
        b, r = d.bbox, d.results[0]
        rows.append((int(d.id), r.hypothesis.class_id, [b.center.position.x - b.size_x / 2,
                                                         b.center.position.y - b.size_y / 2, b.size_x, b.size_y],
                     (r.pose.pose.position.x, r.pose.pose.position.y)))
    return rows


def test_without_images_the_node_equals_the_offline_tracker(tmp_path: Path) -> None:
    """Detections of three classes + camera_info + odometry of a turning drive, no image: every frame's tracks
    (ids, classes, boxes, world positions) are the offline tracker's; the node subscribed to no image topic and
    its diagnostics say use_images false without calling the missing images an error."""
    from msg_adapters.camera import CameraCalibration, camera_info
    from msg_adapters.geometry import odometry
    calib = CameraCalibration(W, H, (F, 0.0, W / 2, 0.0, F, H / 2, 0.0, 0.0, 1.0))
    rng = np.random.default_rng(4)
    frames = [(T0 + k * PERIOD, *_detections(k, rng)) for k in range(40)]
    with claim_domain() as claim, node_process(claim, [*ARGS, "-p", "odom_wait:=5.0", "-p", "camera_height:=1.5",
                                                       "-p", "camera_pitch:=0.0", "-p", "max_processing_ms:=10000"],
                                               tmp_path / "node.log"), \
            harness(claim) as h:
        h.wait_ready(images=False)
        wait_for_subscriptions(h.pub_info, executor=h.executor)
        wait_for_subscriptions(h.pub_odom, executor=h.executor)
        assert h.node.count_subscribers("/camera/image_raw") == 0
        assert h.node.count_subscribers("/camera/image_raw/compressed") == 0
        sent = []
        for k, (stamp, boxes, scores, classes) in enumerate(frames):
            msg = odometry(h.f, stamp, "odom", "base_link", *_ego(k))
            sent.append(msg)
            h.pub_odom.publish(msg)
            h.pub_info.publish(camera_info(h.f, stamp, "camera", calib))
            h.publish_detections(stamp, boxes, classes, scores.tolist())
            h.spin_until(lambda: stamp in h.tracks, what=f"tracks of frame {k}")

        def diagnosed() -> bool:
            return any(diagnostic_values(d)[2].get("frames") == str(len(frames)) for d in h.diagnostics)
        h.spin_until(diagnosed, what="diagnostics of every frame")
        level, message, values = next(diagnostic_values(d) for d in h.diagnostics
                                      if diagnostic_values(d)[2].get("frames") == str(len(frames)))
    assert values["use_images"] == "False" and level == 0 and message == "tracking", (level, message)
    want = _offline(frames, sent)
    assert sum(len(w) for w in want) > 40 and {o.label for w in want for o in w} == {"car", "pedestrian", "cyclist"}
    for (stamp, *_), outputs in zip(frames, want):
        got = _published(h.tracks[stamp])
        assert [(i, c) for i, c, _, _ in got] == [(o.track_id, o.label) for o in outputs], (stamp - T0) // PERIOD
        np.testing.assert_allclose(np.reshape([b for _, _, b, _ in got], (-1, 4)),
                                   np.reshape([o.box for o in outputs], (-1, 4)), atol=1e-9)
        np.testing.assert_allclose(np.reshape([p for _, _, _, p in got], (-1, 2)),
                                   np.reshape([o.world_xy for o in outputs], (-1, 2)), atol=1e-9)
    log = (tmp_path / "node.log").read_text()
    assert "tracking /detections without images (use_images false)" in log
    assert "no odometry received" not in log and "no camera_info received" not in log


def test_two_classes_never_share_a_track_and_each_keeps_its_class(tmp_path: Path) -> None:
    """``use_images`` auto with no image feature on (spatial off): no image topic. A car's box taken over at
    frame 8 by a pedestrian at the same place and motion (one class would extend the car's track) starts a new
    track; a cyclist beside them is tracked and published as a cyclist; no id is ever of two classes."""
    args = ["-p", "spatial:=false", "-p", "calibrate:=false", *ARGS[2:]]  # ARGS without use_images
    with claim_domain() as claim, node_process(claim, args, tmp_path / "node.log"), harness(claim) as h:
        h.wait_ready(images=False)
        assert h.node.count_subscribers("/camera/image_raw") == 0
        h.answer_first(T0)
        for k in range(16):
            stamp = T0 + k * PERIOD
            boxes = np.array([[40.0 + 3 * k, 60.0, 24.0, 64.0], [200.0 - 2 * k, 80.0, 20.0, 50.0]])
            h.publish_detections(stamp, boxes, ["car" if k < 8 else "pedestrian", "cyclist"])
            h.spin_until(lambda: stamp in h.tracks, what=f"tracks of frame {k}")
    classes: dict[int, set[str]] = {}
    for msg in h.tracks.values():
        for track_id, cls, _, _ in _published(msg):
            classes.setdefault(track_id, set()).add(cls)
    assert all(len(c) == 1 for c in classes.values()), classes
    assert sorted(c for s in classes.values() for c in s) == ["car", "cyclist", "pedestrian"], classes
    last = {cls: track_id for track_id, cls, _, _ in _published(h.tracks[T0 + 15 * PERIOD])}
    assert set(last) == {"pedestrian", "cyclist"} and classes[last["pedestrian"]] == {"pedestrian"}
    assert "without images (use_images auto)" in (tmp_path / "node.log").read_text()
