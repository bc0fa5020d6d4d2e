"""The tracking node in its own process over real DDS: tracking, parameters, diagnostics, bad input, clean exits
on SIGINT/SIGTERM at any moment, and the vehicle Fast DDS profile."""
from __future__ import annotations

import signal
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from stmot_ros.core.config import preset
from test.node.harness import NS, harness, node_process, scene_frame
from test.ros_env import claim_domain

pytest.importorskip("vision_msgs.msg")

# max_queue_delay 0: the tests publish bursts far faster than a camera, on a machine shared with other tests, and
# need every frame tracked; the overload drop is tested in test_tracker_node.py
BASE_ARGS = ["-p", "reliable:=true", "-p", "calibrate:=false", "-p", "diagnostics_period:=0.2",
             "-p", "max_queue_delay:=0.0", "-r", "detections:=/detections", "-r", "tracks:=/tracks"]
T0 = 1_700_000_000 * NS
PERIOD = NS // 25


def _run_frames(h, frames: range, **kw) -> None:
    for k in frames:
        img, boxes = scene_frame(k)
        h.publish_frame(T0 + k * PERIOD, img, boxes, **kw)
    last = T0 + frames[-1] * PERIOD
    h.spin_until(lambda: last in h.tracks, what=f"tracks of frame {frames[-1]}")


def test_node_tracks_two_objects_with_stable_ids(tmp_path: Path) -> None:
    with claim_domain() as claim, node_process(claim, BASE_ARGS, tmp_path / "node.log"), harness(claim) as h:
        h.wait_ready()
        _run_frames(h, range(20))
        assert len(h.tracks) == 20, "a frame was lost"
        first, last = sorted(h.tracks)[8], sorted(h.tracks)[-1]
        assert len(h.track_ids(first)) == 2
        assert sorted(h.track_ids(first)) == sorted(h.track_ids(last))
        msg = h.tracks[last]
        assert msg.header.frame_id == "camera"
        assert msg.detections[0].results[0].hypothesis.class_id == "pedestrian"


def test_parameters_from_yaml_and_command_line(tmp_path: Path) -> None:
    yaml_file = tmp_path / "p.yaml"
    yaml_file.write_text("stmot_node:\n  ros__parameters:\n    max_age: 7\n    class_id: car\n")
    shipped = Path(__file__).resolve().parents[2] / "config" / "stmot.yaml"
    args = [*BASE_ARGS, "--params-file", str(shipped), "--params-file", str(yaml_file), "-p", "min_hits:=2",
            "-p", "safe_distance:=30"]
    with claim_domain() as claim, node_process(claim, args, tmp_path / "node.log"), harness(claim) as h:
        h.wait_ready()
        got = h.get_parameters(["max_age", "class_id", "min_hits", "safe_distance", "nms_iou"])
        assert got["max_age"] == 7 and got["class_id"] == "car" and got["min_hits"] == 2
        assert got["safe_distance"] == 30  # an integer on the command line is accepted for a float
        _run_frames(h, range(6), class_id="")  # detections without a class: the class_id parameter is theirs
        assert h.tracks[max(h.tracks)].detections[0].results[0].hypothesis.class_id == "car"


def test_runtime_parameter_change_takes_effect_and_bad_values_are_rejected(tmp_path: Path) -> None:
    args = [*BASE_ARGS, "-p", "allow_runtime_changes:=true"]  # class_id and max_age are read-only otherwise
    with claim_domain() as claim, node_process(claim, args, tmp_path / "node.log"), harness(claim) as h:
        h.wait_ready()
        results = h.set_parameters({"nms_iou": 3.0})
        assert not results[0].successful and "nms_iou" in results[0].reason
        results = h.set_parameters({"image_transport": "compressed"})
        assert not results[0].successful  # start-up only
        _run_frames(h, range(8), class_id="")  # detections without a class: the class_id parameter is theirs
        assert all(d.results[0].hypothesis.class_id == "pedestrian" for d in h.tracks[max(h.tracks)].detections)
        assert all(r.successful for r in h.set_parameters({"class_id": "cyclist", "max_age": 3}))
        _run_frames(h, range(8, 12), class_id="")
        assert h.tracks[max(h.tracks)].detections[0].results[0].hypothesis.class_id == "cyclist"
        assert h.get_parameters(["max_age"])["max_age"] == 3


def test_diagnostics_count_unpaired_detections(tmp_path: Path) -> None:
    with claim_domain() as claim, node_process(claim, BASE_ARGS, tmp_path / "node.log"), harness(claim) as h:
        h.wait_ready()
        for k in range(5):  # one frame at a time: not faster than the node tracks (that would be overload)
            _run_frames(h, range(k, k + 1))
        for k in range(5, 8):   # detections whose images never come
            _, boxes = scene_frame(k)
            h.publish_frame(T0 + k * PERIOD, None, boxes)
        for k in range(8, 10):
            _run_frames(h, range(k, k + 1))

        from msg_adapters.diagnostics import diagnostic_values

        def counted() -> bool:  # the diagnostics after frame 9: 7 frames, 3 unpaired detections
            return any(diagnostic_values(d)[2].get("unpaired_detections") == "3" and
                       diagnostic_values(d)[2].get("frames") == "7" for d in h.diagnostics)
        h.spin_until(counted, what="diagnostics reporting 7 frames and 3 unpaired detections")
        level, message, values = next(diagnostic_values(d) for d in h.diagnostics
                                      if diagnostic_values(d)[2].get("frames") == "7")
        assert level == 1 and message.startswith("3 unpaired message(s): stamps of image and detections differ")
        assert values["qos_incompatible"] == "0"  # compatible peers: none reported


def test_bad_input_never_kills_the_node(tmp_path: Path) -> None:
    """Random field values for a while; afterwards the node still tracks correctly."""
    from msg_adapters.vision import detection_array
    rng = np.random.default_rng(7)
    with claim_domain() as claim, node_process(claim, BASE_ARGS, tmp_path / "node.log") as proc, \
            harness(claim) as h:
        h.wait_ready()
        from sensor_msgs.msg import Image
        from vision_msgs.msg import Detection2D, Detection2DArray
        for k in range(60):
            stamp = T0 + k * PERIOD
            img = Image()
            img.header.stamp.sec, img.header.stamp.nanosec = divmod(stamp, NS)
            img.height, img.width = int(rng.integers(0, 50)), int(rng.integers(0, 50))
            img.encoding = str(rng.choice(["bgr8", "mono16", "yuv422", "", "rgb8"]))
            img.step = int(rng.integers(0, 200))
            img.data = bytes(rng.integers(0, 255, int(rng.integers(0, 3000))).astype(np.uint8))
            h.pub_image.publish(img)
            arr = Detection2DArray()
            arr.header = img.header
            for _ in range(int(rng.integers(0, 5))):
                d = Detection2D()
                d.bbox.center.position.x = float(rng.choice([np.nan, np.inf, -5.0, 1e12, 20.0]))
                d.bbox.center.position.y = float(rng.normal(50, 100))
                d.bbox.size_x = float(rng.choice([0.0, -3.0, np.nan, 10.0, 1e9]))
                d.bbox.size_y = float(rng.choice([0.0, 12.0, np.inf, 30.0]))
                arr.detections.append(d)
            h.pub_dets.publish(arr)
            if k % 3 == 0:  # bytes that are not a Detection2DArray or Image: truncated, or noise after a CDR header
                from rclpy.serialization import serialize_message
                for pub, msg in ((h.pub_dets, arr), (h.pub_image, img)):
                    raw = serialize_message(msg)
                    pub.publish(raw[:int(rng.integers(0, len(raw)))] if k % 2 else
                                b"\x00\x01\x00\x00" + bytes(rng.integers(0, 255, 40).astype(np.uint8)))
        h.pub_dets.publish(detection_array(h.f, T0 + 61 * PERIOD, "camera", np.zeros((0, 4)), []))  # empty
        _run_frames(h, range(70, 71))  # a valid frame after the noise: everything before it has been taken
        # time goes backwards (a looped source): the tracker resets and tracks again
        h.tracks.clear()
        _run_frames(h, range(20))
        assert proc.poll() is None, "the node died"
        last = max(h.tracks)
        assert sorted(h.track_ids(last)) == sorted(h.track_ids(sorted(h.tracks)[-5]))
        assert len(h.track_ids(last)) == 2
    log = (tmp_path / "node.log").read_text()
    assert "detections message rejected: Detection2DArray" in log and "image message rejected: Image" in log


def test_use_sim_time_follows_clock(tmp_path: Path) -> None:
    """With use_sim_time the node's clock is /clock: latency (node clock - image stamp) becomes measurable for
    stamps far from wall time (2023 here), which the wall clock would discard."""
    from rosgraph_msgs.msg import Clock
    from msg_adapters.diagnostics import diagnostic_values
    with claim_domain() as claim, node_process(claim, [*BASE_ARGS, "-p", "use_sim_time:=true"],
                                               tmp_path / "node.log"), harness(claim) as h:
        clock_pub = h.node.create_publisher(Clock, "/clock", 10)
        h.wait_ready()
        for k in range(12):
            stamp = T0 + k * PERIOD
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(stamp + PERIOD // 4, NS)
            clock_pub.publish(msg)
            img, boxes = scene_frame(k)
            h.publish_frame(stamp, img, boxes)
            h.spin_until(lambda: stamp in h.tracks, what=f"tracks of frame {k}")

        def has_latency() -> bool:
            return any(diagnostic_values(d)[2].get("latency_p50_ms", "nan") != "nan" for d in h.diagnostics)
        h.spin_until(has_latency, what="a latency figure in /diagnostics")
        values = diagnostic_values(h.diagnostics[-1])[2]
        assert 0.0 <= float(values["latency_p50_ms"]) < 1000.0


@pytest.mark.parametrize("mount_from_tf", [False, True])
def test_calibration_places_tracks_and_applies_the_safe_distance(tmp_path: Path, mount_from_tf: bool) -> None:
    """camera_info + odometry on: world positions in results[0].pose, markers in the odom frame, and the
    object beyond safe_distance (60 m away by its foot row) eliminated."""
    from msg_adapters.camera import CameraCalibration, camera_info
    from msg_adapters.geometry import odometry
    from visualization_msgs.msg import MarkerArray
    args = ["-p", "calibrate:=true", "-p", "camera_height:=1.5", "-p", "camera_pitch:=0.0",
            "-p", "safe_distance:=50.0", "-p", "reliable:=true", "-p", "diagnostics_period:=0.2", "-p",
            "max_queue_delay:=0.0",
            "-r", "detections:=/detections", "-r", "tracks:=/tracks", "-r", "odom:=/odom",
            "-r", "tracks/markers:=/markers"]
    calib = CameraCalibration(320, 240, (160.0, 0.0, 160.0, 0.0, 160.0, 120.0, 0.0, 0.0, 1.0))
    markers: list = []
    with claim_domain() as claim, node_process(claim, args, tmp_path / "node.log"), harness(claim) as h:
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        h.node.create_subscription(MarkerArray, "/markers", markers.append,
                                   QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
        h.wait_ready()
        from test.ros_env import wait_for_subscriptions
        height = 1.5
        if mount_from_tf:  # the mount published as bags and vehicles do: 3 m high, level -> distances double
            from msg_adapters.geometry import (optical_mount_rotation, quaternion_from_matrix, tf_message,
                                               transform_stamped)
            from rclpy.qos import DurabilityPolicy
            from tf2_msgs.msg import TFMessage
            height = 3.0
            tf_pub = h.node.create_publisher(TFMessage, "/tf_static", QoSProfile(
                depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
            tf_pub.publish(tf_message(h.f, [transform_stamped(h.f, T0, "base_link", "camera", (0.0, 0.0, height),
                                                              quaternion_from_matrix(optical_mount_rotation(0.0)))]))
            wait_for_subscriptions(tf_pub, executor=h.executor)
        wait_for_subscriptions(h.pub_info, executor=h.executor)
        wait_for_subscriptions(h.pub_odom, executor=h.executor)
        # calibration inputs first: camera_info and odometry travel on their own topics, so wait until the node
        # reports itself calibrated before the frames come
        from msg_adapters.diagnostics import diagnostic_values
        h.pub_info.publish(camera_info(h.f, T0 - PERIOD, "camera", calib))
        h.pub_odom.publish(odometry(h.f, T0 - PERIOD, "odom", "base_link", 0.0, 0.0, 0.0))
        h.spin_until(lambda: any(diagnostic_values(d)[2].get("calibrated") == "True" for d in h.diagnostics),
                     what="the node reporting calibrated")
        for k in range(10):
            stamp = T0 + k * PERIOD
            h.pub_odom.publish(odometry(h.f, stamp - PERIOD // 2, "odom", "base_link", 0.0, 0.0, 0.0))
            h.pub_odom.publish(odometry(h.f, stamp + PERIOD // 2, "odom", "base_link", 0.0, 0.0, 0.0))
            h.pub_info.publish(camera_info(h.f, stamp, "camera", calib))
            img, boxes = scene_frame(k)
            h.publish_frame(stamp, img, boxes)
            h.spin_until(lambda: stamp in h.tracks, what=f"tracks of frame {k}")
        last = h.tracks[T0 + 9 * PERIOD]
        assert len(last.detections) == 1, "the object 60 m away should be beyond the safe distance"
        p = last.detections[0].results[0].pose.pose.position
        # foot row 134 px, 14 px below the principal point: 160 * 1.5 / 14 = 17.1 m ahead; centre column
        # 235 px, 75 px right of the principal point: 17.1 * 75 / 160 = 8.0 m to the right (negative y)
        d = 160 * height / 14
        assert abs(p.x - d) < 0.6 and abs(p.y + d * 75 / 160) < 0.6
        h.spin_until(lambda: bool(markers), what="a MarkerArray")
        assert markers[-1].markers[0].header.frame_id == "odom"


CALIB_ARGS = ["-p", "calibrate:=true", "-p", "preset:=online", "-p", "reliable:=true", "-p", "diagnostics_period:=0.2",
              "-p", "max_queue_delay:=0.0", "-r", "detections:=/detections", "-r", "tracks:=/tracks",
              "-r", "odom:=/odom"]


def _diag(h, key: str, value: str) -> bool:  # type: ignore[no-untyped-def]
    from msg_adapters.diagnostics import diagnostic_values
    return any(diagnostic_values(d)[2].get(key) == value for d in h.diagnostics)


@pytest.mark.parametrize("late", ["camera_info", "odom", "never"])
def test_first_frame_waits_for_the_first_camera_info_and_odometry(tmp_path: Path, late: str) -> None:
    """A frame that arrives before any camera_info waits for it (up to odom_wait) and is calibrated; a stream
    without camera_info waits once, then runs uncalibrated without waiting again. Odometry alike."""
    from msg_adapters.camera import CameraCalibration, camera_info
    from msg_adapters.geometry import odometry
    from test.ros_env import wait_for_subscriptions
    calib = CameraCalibration(320, 240, (160.0, 0.0, 160.0, 0.0, 160.0, 120.0, 0.0, 0.0, 1.0))
    camera_info_comes = late != "never"
    wait = "5.0" if camera_info_comes else "0.3"  # long enough not to run out while the test publishes
    with claim_domain() as claim, node_process(claim, [*CALIB_ARGS, "-p", f"odom_wait:={wait}"],
                                               tmp_path / "node.log"), harness(claim) as h:
        h.wait_ready()
        wait_for_subscriptions(h.pub_info, executor=h.executor)
        wait_for_subscriptions(h.pub_odom, executor=h.executor)

        def odom() -> None:
            h.pub_odom.publish(odometry(h.f, T0 - PERIOD, "odom", "base_link", 0.0, 0.0, 0.0))
            h.pub_odom.publish(odometry(h.f, T0 + 30 * PERIOD, "odom", "base_link", 0.0, 0.0, 0.0))
        if late == "odom":
            h.pub_info.publish(camera_info(h.f, T0, "camera", calib))
        else:
            odom()
        img, boxes = scene_frame(0)
        h.publish_frame(T0, img, boxes)
        if camera_info_comes:  # the frame is in and waits: received, not processed
            h.spin_until(lambda: _diag(h, "waiting_frames", "1"), what=f"frame 0 waiting for {late}")
            assert not _diag(h, "frames", "1")
            if late == "odom":
                odom()
            else:
                h.pub_info.publish(camera_info(h.f, T0, "camera", calib))
        _run_frames(h, range(1, 12))
        h.spin_until(lambda: _diag(h, "frames", "12"), what="diagnostics of 12 frames")
        assert T0 in h.tracks, "frame 0 was not published"
        last = h.tracks[T0 + 11 * PERIOD]
        placed = [d.results[0].pose.pose.position.x != 0.0 for d in last.detections]
        log = (tmp_path / "node.log").read_text()
        if camera_info_comes:
            assert placed and all(placed), "tracks without world positions: calibration was off"
            assert "no camera_info received" not in log and "no odometry received" not in log
            assert _diag(h, "first_inputs_wait_timeouts", "0")
        else:
            assert placed and not any(placed)
            assert log.count("no camera_info received") == 1
            assert _diag(h, "first_inputs_wait_timeouts", "1")


def test_output_lag_publishes_each_frame_late_with_its_own_stamp_then_flushes(tmp_path: Path) -> None:
    """near-online preset: output_lag 5, min_hits 6. Frame k's tracks come after frame k+5 went in, back-filled
    from the first frame; the last 5 come after flush_timeout without frames; a resumed stream counts the flush."""
    lag = preset("near-online").output_lag
    assert lag == 5 and preset("default").output_lag == 0
    args = [*BASE_ARGS, "-p", "preset:=near-online"]
    with claim_domain() as claim, node_process(claim, args, tmp_path / "node.log"), harness(claim) as h:
        h.wait_ready()
        for k in range(12):
            img, boxes = scene_frame(k)
            h.publish_frame(T0 + k * PERIOD, img, boxes)
            if k >= lag:
                h.spin_until(lambda: T0 + (k - lag) * PERIOD in h.tracks, what=f"tracks of frame {k - lag}")
        assert max(h.tracks) == T0 + (11 - lag) * PERIOD, "nothing is published before its lag is over"
        assert len(h.track_ids(T0)) == 2, "frame 0 is reported once the tracks are confirmed (back-filled)"
        h.spin_until(lambda: T0 + 11 * PERIOD in h.tracks, what="the flush of the frames held back")
        assert sorted(h.tracks) == [T0 + k * PERIOD for k in range(12)]
        _run_frames(h, range(12, 20))  # the stream resumes: the flush above was early

        def reported() -> bool:
            from msg_adapters.diagnostics import diagnostic_values
            return any(diagnostic_values(d)[2].get("early_flushes") == "1" and
                       diagnostic_values(d)[2].get("output_lag_frames") == str(lag) for d in h.diagnostics)
        h.spin_until(reported, what="diagnostics reporting the early flush")


def test_output_lag_zero_publishes_each_frame_at_once(tmp_path: Path) -> None:
    args = [*BASE_ARGS, "-p", "preset:=near-online", "-p", "output_lag:=0"]
    with claim_domain() as claim, node_process(claim, args, tmp_path / "node.log"), harness(claim) as h:
        h.wait_ready()
        for k in range(8):
            img, boxes = scene_frame(k)
            h.publish_frame(T0 + k * PERIOD, img, boxes)
            h.spin_until(lambda: T0 + k * PERIOD in h.tracks, what=f"tracks of frame {k}")
        assert h.track_ids(T0) == [], "online, min_hits 6: nothing to report in the first frame"


def test_incompatible_qos_is_reported_naming_the_peer(tmp_path: Path) -> None:
    """The node's endpoints have no QoS event handlers: its diagnostics find the peers whose QoS cannot match
    in the graph (best-effort publishers, the node reliable), name them, and log each once."""
    from msg_adapters.diagnostics import diagnostic_values
    line = "/camera/image_raw: publisher /stmot_test_harness has incompatible QoS"
    with claim_domain() as claim, node_process(claim, BASE_ARGS, tmp_path / "node.log"), \
            harness(claim, reliable=False) as h:
        def reported() -> bool:
            return any(line in diagnostic_values(d)[1] for d in h.diagnostics)
        h.spin_until(reported, what="diagnostics naming the incompatible image publisher")
        level, message, values = next(diagnostic_values(d) for d in h.diagnostics if line in diagnostic_values(d)[1])
        assert level == 1 and values["qos_incompatible"] == "4", message  # image, detections, camera_info, odom
        assert "/detections: publisher /stmot_test_harness" in message
    log = (tmp_path / "node.log").read_text()
    assert log.count(line) == 1 and "nothing flows between them" in log


def test_debug_image_shows_the_tracks(tmp_path: Path) -> None:
    """publish_debug_image: tracks/image is the frame's image with each track drawn (stmot_ros.draw), as bgr8."""
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image

    from msg_adapters.images import image_to_bgr
    from stmot_ros.draw import draw_tracks
    from test.ros_env import wait_for_publishers
    images: list = []
    args = [*BASE_ARGS, "-p", "publish_debug_image:=true", "-r", "tracks/image:=/tracks/image"]
    with claim_domain() as claim, node_process(claim, args, tmp_path / "node.log"), harness(claim) as h:
        sub = h.node.create_subscription(Image, "/tracks/image", images.append, qos_profile_sensor_data)
        h.wait_ready()
        wait_for_publishers(sub, executor=h.executor)
        _run_frames(h, range(10))
        last = T0 + 9 * PERIOD
        h.spin_until(lambda: any(m.header.stamp.sec * NS + m.header.stamp.nanosec == last for m in images),
                     what="the debug image of frame 9")
        msg = next(m for m in images if m.header.stamp.sec * NS + m.header.stamp.nanosec == last)
        img, _ = scene_frame(9)
        rows = h.tracks[last].detections
        drawn = [(int(d.id), (d.bbox.center.position.x - d.bbox.size_x / 2, d.bbox.center.position.y -
                              d.bbox.size_y / 2, d.bbox.size_x, d.bbox.size_y)) for d in rows]
        assert len(drawn) == 2 and msg.header.frame_id == "camera" and msg.encoding == "bgr8"
        assert np.array_equal(image_to_bgr(msg), draw_tracks(img, drawn))


def _handles_sigterm(pid: int) -> bool:
    """The process has set a SIGTERM handler (Linux: the SigCgt mask of /proc/PID/status): its main() runs."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    return False


def _wait_for(predicate: Any, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.005)


@pytest.mark.parametrize("moment", ["start-up", "in the graph", "matched", "under load"])
@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_a_stop_signal_at_any_moment_ends_the_node_with_exit_0_and_no_traceback(tmp_path: Path, signame: str,
                                                                                moment: str) -> None:
    """start-up: as soon as the process handles SIGTERM (its first statement), i.e. while it imports and starts
    rclpy; in the graph: once the node is seen in the ROS graph, i.e. while it declares its parameters and makes
    its publishers and subscriptions; matched: once its subscriptions have matched the harness; under load: while
    a burst of frames with many detections is being tracked. Each ends with exit 0 and no traceback (not
    ``RCLError: publisher's context is invalid``, not killed by SIGTERM before rclpy is up)."""
    from msg_adapters.images import bgr8_image
    from msg_adapters.vision import detection_array
    sig = getattr(signal, signame)
    log = tmp_path / "node.log"
    with claim_domain() as claim, node_process(claim, BASE_ARGS, log) as proc:
        if moment == "start-up":
            _wait_for(lambda: proc.poll() is not None or _handles_sigterm(proc.pid), 30, "the SIGTERM handler")
            proc.send_signal(sig)
        else:
            with harness(claim) as h:
                if moment == "in the graph":
                    h.spin_until(lambda: "stmot_node" in h.node.get_node_names(), 30, "the node in the graph")
                else:
                    h.wait_ready()
                if moment == "under load":
                    rng = np.random.default_rng(5)
                    for k in range(40):
                        img, _ = scene_frame(k)
                        boxes = np.column_stack([rng.uniform(0, 280, (200, 2)), np.full((200, 2), 24.0)])
                        h.pub_image.publish(bgr8_image(h.f, T0 + k * PERIOD, "camera", img))
                        h.pub_dets.publish(detection_array(h.f, T0 + k * PERIOD, "camera", boxes,
                                                           rng.uniform(0, 100, 200).tolist()))
                    h.spin_until(lambda: bool(h.tracks), what="the first tracks of the burst")
                proc.send_signal(sig)
                proc.wait(timeout=30)
        proc.wait(timeout=30)
    text = log.read_text()
    assert proc.returncode == 0, text
    assert "Traceback" not in text and "RCLError" not in text, text
    if moment == "under load":
        assert f"{signame}: stopping" in text


def test_the_vehicle_profile_parses_and_the_node_runs_with_it(tmp_path: Path) -> None:
    """config/fastdds_vehicle.xml: the UDP transport held to an interface allowlist (loopback and a placeholder
    vehicle address); the node tracks over it on this host."""
    import xml.etree.ElementTree as ET
    profile = Path(__file__).resolve().parents[2] / "config" / "fastdds_vehicle.xml"
    ns = {"d": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ET.parse(profile).getroot()
    udp = [t for t in root.iterfind(".//d:transport_descriptor", ns) if t.findtext("d:type", namespaces=ns) == "UDPv4"]
    assert len(udp) == 1
    allowed = [a.text for a in udp[0].iterfind("d:interfaceWhiteList/d:address", ns)]
    assert allowed[0] == "127.0.0.1" and len(allowed) == 2
    used = [t.text for t in root.iterfind(".//d:participant//d:userTransports/d:transport_id", ns)]
    assert udp[0].findtext("d:transport_id", namespaces=ns) in used
    assert root.findtext(".//d:participant//d:useBuiltinTransports", namespaces=ns) == "false"
    with claim_domain() as claim:
        env = claim.env()
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile)
        with node_process(claim, BASE_ARGS, tmp_path / "node.log", env=env), harness(claim) as h:
            h.wait_ready()
            _run_frames(h, range(6))
    log = (tmp_path / "node.log").read_text()
    assert "Traceback" not in log and "Error" not in log, log


def test_a_parameter_value_ros_cannot_parse_is_one_line_and_exit_2() -> None:
    """A -p value that is not YAML (an unquoted mapping for class_overrides): rcl refuses it in rclpy.init; that
    was a traceback and exit 1."""
    import subprocess
    import sys
    with claim_domain() as claim:
        proc = subprocess.run([sys.executable, "-m", "stmot_ros.cli", "node", "--ros-args", "-p",
                               "class_overrides:={pedestrian: {min_hits: 2}}"], env=claim.env(),
                              capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    ours = [line for line in proc.stderr.splitlines() if line.startswith("stmot_node:")]
    assert len(ours) == 1 and "the ROS arguments were refused" in ours[0] and "Traceback" not in proc.stderr
