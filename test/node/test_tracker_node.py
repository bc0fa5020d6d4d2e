"""The node's health rules, overload policy and read-only parameters, in its own process over real DDS.

Each case is one the operator's probe found: odometry loss or every image rejected reported as healthy, an
overloaded node whose latency climbed to seconds and was misdiagnosed as stamps that differ, and any peer
able to switch the safety logic off with ``set_parameters``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from msg_adapters.diagnostics import diagnostic_values
from test.node.harness import NS, harness, node_process, scene_frame
from test.ros_env import claim_domain, wait_for_subscriptions

pytest.importorskip("vision_msgs.msg")

# max_queue_delay 0 unless the test is about it: bursts far faster than a camera on a machine shared with other
# tests must not lose frames to the overload drop
BASE_ARGS = ["-p", "reliable:=true", "-p", "calibrate:=false", "-p", "diagnostics_period:=0.2",
             "-p", "max_queue_delay:=0.0", "-r", "detections:=/detections", "-r", "tracks:=/tracks"]
T0 = 1_700_000_000 * NS
PERIOD = NS // 25


def _diagnostics(h: Any) -> list[tuple[int, str, dict[str, str]]]:
    return [diagnostic_values(d) for d in h.diagnostics]


def _wait_diag(h: Any, what: str, predicate: Any, timeout: float = 20.0) -> tuple[int, str, dict[str, str]]:
    """The first diagnostics status (level, message, values) for which ``predicate`` holds."""
    found: list[tuple[int, str, dict[str, str]]] = []

    def seen() -> bool:
        found.extend(d for d in _diagnostics(h)[len(found):] if predicate(*d))
        return bool(found)
    h.spin_until(seen, timeout, what)
    return found[0]


def test_odometry_loss_is_a_warn_naming_it_and_frames_stop_waiting_for_it(tmp_path: Path) -> None:
    """Odometry stops after frame 9: the frames within max_odom_gap of its last sample wait odom_wait, the later
    ones no more (processed uncalibrated at once); the diagnostics say so instead of OK/calibrated. When odometry
    returns, frames are calibrated again."""
    from msg_adapters.camera import CameraCalibration, camera_info
    from msg_adapters.geometry import odometry
    calib = CameraCalibration(320, 240, (160.0, 0.0, 160.0, 0.0, 160.0, 120.0, 0.0, 0.0, 1.0))
    args = ["-p", "calibrate:=true", "-p", "reliable:=true", "-p", "diagnostics_period:=0.2", "-p",
            "max_odom_gap:=0.2", "-p", "odom_wait:=0.3", "-p", "max_queue_delay:=0.0", "-r", "detections:=/detections",
            "-r", "tracks:=/tracks",
            "-r", "odom:=/odom"]
    with claim_domain() as claim, node_process(claim, args, tmp_path / "node.log"), harness(claim) as h:
        h.wait_ready()
        wait_for_subscriptions(h.pub_info, executor=h.executor)
        wait_for_subscriptions(h.pub_odom, executor=h.executor)

        def frames(ks: range, with_odom: bool) -> None:
            for k in ks:
                stamp = T0 + k * PERIOD
                if with_odom:
                    for dt in (-PERIOD // 2, PERIOD // 2):
                        h.pub_odom.publish(odometry(h.f, stamp + dt, "odom", "base_link", 0.0, 0.0, 0.0))
                h.pub_info.publish(camera_info(h.f, stamp, "camera", calib))
                img, boxes = scene_frame(k)
                h.publish_frame(stamp, img, boxes)
            h.spin_until(lambda: T0 + ks[-1] * PERIOD in h.tracks, 30.0, f"tracks of frame {ks[-1]}")

        h.pub_info.publish(camera_info(h.f, T0 - PERIOD, "camera", calib))  # the calibration inputs first
        h.pub_odom.publish(odometry(h.f, T0 - PERIOD, "odom", "base_link", 0.0, 0.0, 0.0))
        _wait_diag(h, "the node calibrated", lambda lv, m, v: v["calibrated"] == "True")
        frames(range(10), with_odom=True)
        frames(range(10, 40), with_odom=False)
        level, message, values = _wait_diag(h, "diagnostics of 40 frames", lambda lv, m, v: v["frames"] == "40")
        assert level == 1 and "odometry silent for" in message, (message, values)
        assert "calibration asked for but not applied on 25 of the last 25 frames: odometry silent" in message
        assert values["calibrated"] == "False" and values["uncalibrated_recent_frames"] == "25"
        # only the frames within max_odom_gap (0.2 s) of the last sample (at frame 9.5) waited: 10..14
        assert int(values["odom_wait_timeouts"]) <= 5, values
        frames(range(40, 70), with_odom=True)  # odometry is back: frames wait for it and are calibrated again
        level, message, values = _wait_diag(h, "diagnostics of 70 frames", lambda lv, m, v: v["frames"] == "70")
        # calibrated again (the level itself may still show a slow frame of a busy machine)
        assert "calibration" not in message and values["calibrated"] == "True", message
        assert values["uncalibrated_recent_frames"] == "0"
        last = h.tracks[T0 + 69 * PERIOD]
        assert last.detections and all(d.results[0].pose.pose.position.x != 0.0 for d in last.detections)


@pytest.mark.parametrize("bad", ["image", "detections"])
def test_every_image_or_detection_array_rejected_is_an_error_with_the_reason(tmp_path: Path, bad: str) -> None:
    """Images of an encoding the node cannot read (yuv422), or arrays whose every box is invalid: ERROR naming
    the reason (it said OK "tracking" with 0 frames)."""
    from sensor_msgs.msg import Image

    from msg_adapters.images import bgr8_image
    from msg_adapters.vision import detection_array
    with claim_domain() as claim, node_process(claim, BASE_ARGS, tmp_path / "node.log"), harness(claim) as h:
        h.wait_ready()
        for k in range(30):
            stamp = T0 + k * PERIOD
            img, boxes = scene_frame(k)
            if bad == "image":
                msg = Image(height=240, width=320, encoding="yuv422", step=640, data=bytes(240 * 640))
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, NS)
                msg.header.frame_id = "camera"
                h.pub_image.publish(msg)
                h.pub_dets.publish(detection_array(h.f, stamp, "camera", boxes, [50.0, 50.0]))
            else:  # boxes whose centre is NaN: left out of every array
                from vision_msgs.msg import Detection2D, Detection2DArray
                h.pub_image.publish(bgr8_image(h.f, stamp, "camera", img))
                arr = Detection2DArray()
                arr.header.stamp.sec, arr.header.stamp.nanosec = divmod(stamp, NS)
                arr.header.frame_id = "camera"
                for _ in range(2):
                    d = Detection2D()
                    d.bbox.center.position.x, d.bbox.size_x, d.bbox.size_y = float("nan"), 10.0, 20.0
                    arr.detections.append(d)
                h.pub_dets.publish(arr)
        # the ERROR that names the reason (a start-up ERROR of another rule would not say it; that rule waits
        # half a second of one input without the other: test/node/test_health.py)
        level, message, _ = _wait_diag(h, "an ERROR naming the rejected input",
                                       lambda lv, m, v: lv == 2 and m.startswith("every "))
        if bad == "image":
            assert message.startswith("every image of the last ") and "yuv422" in message, message
        else:
            assert message.startswith("every detection array of the last ") and "boxes invalid" in message, message


def test_overload_drops_the_frames_that_waited_and_says_overloaded(tmp_path: Path) -> None:
    """A burst of frames with 300 detections each, far faster than the node tracks them: the frames that waited
    longer than max_queue_delay are dropped unprocessed and counted, the WARN says "overloaded" with the
    processing time against the frame period - not "stamps differ (raise sync_slop?)"."""
    from msg_adapters.images import bgr8_image
    from msg_adapters.vision import detection_array
    rng = np.random.default_rng(3)
    args = [*BASE_ARGS, "-p", "max_queue_delay:=0.05"]
    with claim_domain() as claim, node_process(claim, args, tmp_path / "node.log"), harness(claim) as h:
        h.wait_ready()
        for k in range(60):
            stamp = T0 + k * PERIOD
            img, _ = scene_frame(k)
            xy = rng.uniform(0, 280, (300, 2))
            boxes = np.column_stack([xy, np.full((300, 2), 20.0)])
            h.pub_image.publish(bgr8_image(h.f, stamp, "camera", img))
            h.pub_dets.publish(detection_array(h.f, stamp, "camera", boxes, rng.uniform(0, 100, 300).tolist()))
        level, message, values = _wait_diag(h, "an overload WARN with frames dropped",
                                            lambda lv, m, v: "overloaded" in m and "dropped_overload" in v)
        assert level == 1 and int(values["dropped_overload"]) > 0, (message, values)
        assert message.startswith("overloaded: processing ") and " ms per frame against a frame period of " in message
        assert "frames dropped unprocessed to keep latency bounded" in message
        assert all("raise sync_slop" not in m for _, m, _ in _diagnostics(h))
    assert "overloaded: a frame waited" in (tmp_path / "node.log").read_text()


SAFETY = {"safe_distance": 1.0, "calibrate": False, "min_confidence": 1e9, "nms_iou": 0.1}


def test_safety_parameters_are_read_only_at_runtime_by_default(tmp_path: Path) -> None:
    """Another node on the domain asks to switch the safety logic off: refused, counted, logged; the values
    stay. A display parameter may change, logged with old -> new."""
    with claim_domain() as claim, node_process(claim, BASE_ARGS, tmp_path / "node.log"), harness(claim) as h:
        h.wait_ready()
        before = h.get_parameters(list(SAFETY))
        for name, value in SAFETY.items():
            (result,) = h.set_parameters({name: value})
            assert not result.successful and "read-only" in result.reason, (name, result.reason)
        assert h.get_parameters(list(SAFETY)) == before
        (result,) = h.set_parameters({"allow_runtime_changes": True})
        assert not result.successful
        assert all(r.successful for r in h.set_parameters({"publish_markers": False}))
        _wait_diag(h, "the changes counted", lambda lv, m, v: v["runtime_changes_refused"] == "5" and
                   v["runtime_changes"] == "1")
    log = (tmp_path / "node.log").read_text()
    assert "refused a runtime change of safe_distance (50.0 -> 1.0): read-only while the node runs (start the " \
           "node with allow_runtime_changes:=true to allow)" in log
    assert "runtime parameter change: publish_markers True -> False" in log


def test_allow_runtime_changes_opens_them_and_each_change_is_logged(tmp_path: Path) -> None:
    args = [*BASE_ARGS, "-p", "allow_runtime_changes:=true"]
    with claim_domain() as claim, node_process(claim, args, tmp_path / "node.log"), harness(claim) as h:
        h.wait_ready()
        assert all(r.successful for r in h.set_parameters({"safe_distance": 30.0, "min_confidence": 5.0}))
        assert h.get_parameters(["safe_distance", "min_confidence"]) == {"safe_distance": 30.0,
                                                                         "min_confidence": 5.0}
        (result,) = h.set_parameters({"preset": "paper"})  # start-up only, whatever allow_runtime_changes says
        assert not result.successful
        _wait_diag(h, "the changes counted", lambda lv, m, v: v["runtime_changes"] == "2")
    log = (tmp_path / "node.log").read_text()
    assert "allow_runtime_changes is true: any node on the domain may change what is tracked" in log
    assert "runtime parameter change: safe_distance 50.0 -> 30.0" in log
    assert "runtime parameter change: min_confidence -1000000000.0 -> 5.0" in log


def test_the_first_frame_after_a_loop_keeps_its_calibration(tmp_path: Path) -> None:
    """A looped bag: the new stream's odometry comes before its first frame. The restart (time went backwards)
    drops only the poses of the stream before it, so that frame is calibrated at once instead of waiting
    odom_wait and going uncalibrated ("no odometry received")."""
    from msg_adapters.camera import CameraCalibration, camera_info
    from msg_adapters.geometry import odometry
    calib = CameraCalibration(320, 240, (160.0, 0.0, 160.0, 0.0, 160.0, 120.0, 0.0, 0.0, 1.0))
    args = ["-p", "calibrate:=true", "-p", "reliable:=true", "-p", "diagnostics_period:=0.2", "-p",
            "max_queue_delay:=0.0", "-r", "detections:=/detections", "-r", "tracks:=/tracks", "-r", "odom:=/odom"]
    with claim_domain() as claim, node_process(claim, args, tmp_path / "node.log"), harness(claim) as h:
        h.wait_ready()
        wait_for_subscriptions(h.pub_info, executor=h.executor)
        wait_for_subscriptions(h.pub_odom, executor=h.executor)
        h.pub_info.publish(camera_info(h.f, T0, "camera", calib))
        h.pub_odom.publish(odometry(h.f, T0 + 100 * NS - PERIOD, "odom", "base_link", 0.0, 0.0, 0.0))
        _wait_diag(h, "the node calibrated", lambda lv, m, v: v["calibrated"] == "True")
        for k in range(10):
            stamp = T0 + 100 * NS + k * PERIOD  # the stream before the loop, 100 s later than the looped one
            for dt in (-PERIOD // 2, PERIOD // 2):
                h.pub_odom.publish(odometry(h.f, stamp + dt, "odom", "base_link", 0.0, 0.0, 0.0))
            img, boxes = scene_frame(k)
            h.publish_frame(stamp, img, boxes)
        h.spin_until(lambda: T0 + 100 * NS + 9 * PERIOD in h.tracks, 30.0, "tracks of the stream before the loop")
        _, _, before = _wait_diag(h, "diagnostics of 10 frames", lambda lv, m, v: v["frames"] == "10")
        for dt in (-PERIOD // 2, PERIOD // 2):  # the looped stream's odometry first, as a bag plays it
            h.pub_odom.publish(odometry(h.f, T0 + dt, "odom", "base_link", 0.0, 0.0, 0.0))
        h.pub_odom.wait_for_all_acked()
        seen = len(h.diagnostics)  # two diagnostics periods for the node to take them
        h.spin_until(lambda: len(h.diagnostics) >= seen + 2, 10.0, "two diagnostics periods")
        img, boxes = scene_frame(0)
        h.publish_frame(T0, img, boxes)
        h.spin_until(lambda: T0 in h.tracks, 30.0, "tracks of the looped frame 0")
        level, message, values = _wait_diag(h, "diagnostics after the loop", lambda lv, m, v: v["resets"] == "1")
        for waits in ("first_inputs_wait_timeouts", "odom_wait_timeouts"):  # the looped frame 0 waited for nothing
            assert values[waits] == before[waits], (waits, before[waits], values[waits])
    log = (tmp_path / "node.log").read_text()
    assert "the source restarted" in log and "no odometry received" not in log
