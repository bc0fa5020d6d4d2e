"""The node's calibration state from camera_info, /tf_static and odometry messages (rosbags flavour, no DDS)."""
from __future__ import annotations

import dataclasses
import math

import pytest

from msg_adapters.camera import CameraCalibration, camera_info
from msg_adapters.factory import RosbagsFactory
from msg_adapters.geometry import odometry, optical_mount_rotation, quaternion_from_matrix, tf_message, \
    transform_stamped
from stmot_ros.node.calibration import CalibrationState
from stmot_ros.node.params import NodeSettings
from stmot_ros.node.stats import NodeStats
from stmot_ros.node.throttle import ThrottledLog
from test.node.fakes import FakeClock, FakeLogger

NS = 1_000_000_000
T0 = 1_700_000_000 * NS
CALIB = CameraCalibration(320, 240, (160.0, 0.0, 160.0, 0.0, 160.0, 120.0, 0.0, 0.0, 1.0))
f = RosbagsFactory()


def _state(**settings: object) -> tuple[CalibrationState, NodeStats, FakeLogger, FakeClock]:
    stats, logger, clock = NodeStats(), FakeLogger(), FakeClock()
    state = CalibrationState(NodeSettings(**settings), stats, ThrottledLog(logger, clock=clock),  # type: ignore[arg-type]
                             logger.info, clock)
    return state, stats, logger, clock


def _odom(stamp_ns: int, x: float = 0.0, frame: str = "odom") -> object:
    return odometry(f, stamp_ns, frame, "base_link", x, 0.0, 0.0)


def test_camera_model_and_interpolated_pose() -> None:
    state, stats, logger, _ = _state(camera_height=1.5, camera_pitch=0.1, camera_from_tf=False)
    assert state.inputs(T0) == (None, None) and state.missing_first_inputs()
    assert logger.lines["warning"] == ["no camera_info received: world placement and safe distance are off"]
    assert state.camera_info(camera_info(f, T0, "cam", CALIB))
    assert state.camera_frame == "cam" and state.camera is not None
    assert (state.camera.mount_height, state.camera.pitch, state.camera.fx) == (1.5, 0.1, 160.0)
    assert state.inputs(T0) == (None, None) and state.missing_first_inputs() and not state.calibrated
    assert "no odometry received" in logger.lines["warning"][-1]
    assert state.odometry(_odom(T0, 0.0, "map")) and state.odometry(_odom(T0 + NS // 10, 1.0, "map"))
    assert state.odom_frame == "map" and state.calibrated and not state.missing_first_inputs()
    camera, pose = state.inputs(T0 + NS // 20)
    assert camera is state.camera and pose is not None and pose.x == pytest.approx(0.5)  # interpolated
    assert state.odometry_behind(T0 + NS // 5) and not state.odometry_behind(T0 + NS // 10)
    assert stats.rates["camera_info"] and stats.rates["odom"] and not stats.dropped


def test_odometry_gap_bad_messages_and_time_going_back() -> None:
    state, stats, logger, clock = _state(max_odom_gap=0.2)
    state.camera_info(camera_info(f, T0, "camera", CALIB))
    state.odometry(_odom(T0))
    assert state.inputs(T0 + NS) == (None, None)  # 1 s after the only sample: beyond max_odom_gap
    assert stats.dropped == {"odom_gap": 1} and logger.lines["warning"][-1].startswith("no ego pose at ")
    assert state.inputs(T0 + NS // 10)[1] is not None  # held within the gap
    bad = _odom(T0 + 2 * NS)
    bad.pose.pose.position.x = math.nan
    assert not state.odometry(bad) and stats.dropped["bad_odom"] == 1
    assert logger.lines["warning"][-1].startswith("odometry rejected: ")
    bad_info = camera_info(f, T0, "camera", CALIB)
    bad_info.k[0] = -1.0
    assert not state.camera_info(bad_info) and stats.dropped["bad_camera_info"] == 1 and state.camera is not None
    assert state.odometry(_odom(T0 + 3 * NS)) and state.odometry(_odom(T0 + NS))  # back in time: cleared, restarted
    assert len(state.poses) == 1 and state.poses.span == (T0 / NS + 1, T0 / NS + 1)
    assert logger.lines["warning"][-1] == "odometry time went backwards: pose buffer cleared"


def test_mount_from_tf_static_and_from_parameters() -> None:
    state, _, logger, _ = _state(camera_height=1.5)
    state.camera_info(camera_info(f, T0, "camera", CALIB))
    other = tf_message(f, [transform_stamped(f, T0, "base_link", "lidar", (0.0, 0.0, 2.0), (0.0, 0.0, 0.0, 1.0))])
    state.tf_static(other)  # not the camera's frame
    assert state.camera is not None and state.camera.mount_height == 1.5 and not logger.lines["info"]
    mount = tf_message(f, [transform_stamped(f, T0, "base_link", "camera", (0.5, 0.2, 3.0),
                                             quaternion_from_matrix(optical_mount_rotation(0.05)))])
    state.tf_static(mount)
    state.tf_static(mount)  # the same again: said once
    assert (state.camera.mount_height, state.camera.mount_x, state.camera.mount_y) == (3.0, 0.5, 0.2)
    assert state.camera.pitch == pytest.approx(0.05)
    assert len(logger.lines["info"]) == 1 and "camera mount from /tf_static (base_link -> camera)" in \
        logger.lines["info"][0]
    state.settings = dataclasses.replace(state.settings, camera_from_tf=False, camera_height=2.5)
    assert state.camera.mount_height == 2.5 and state.camera.mount_x == 0.0  # the parameters apply at once
    state.settings = dataclasses.replace(state.settings, odom_buffer=3.0)
    assert state.poses.max_age == 3.0
    state.settings = dataclasses.replace(state.settings, camera_from_tf=True)
    below = tf_message(f, [transform_stamped(f, T0, "base_link", "camera", (0.0, 0.0, -1.0),
                                             quaternion_from_matrix(optical_mount_rotation(0.0)))])
    state.tf_static(below)  # a camera under the ground: no model, said
    assert state.camera is None and logger.lines["warning"][-1].startswith("camera model invalid, calibration off")
    state.settings = dataclasses.replace(state.settings, calibrate=False)
    warned = len(logger.lines["warning"])
    assert state.inputs(T0) == (None, None) and len(logger.lines["warning"]) == warned  # off: nothing warned


def test_with_camera_from_tf_the_first_frames_wait_for_the_mount_too() -> None:
    """Without it a frame tracked before /tf_static came is placed with camera_height (a KITTI bag at rate 1: the
    camera_info and odometry of frame 0 can come before the latched mount)."""
    state, _, _, _ = _state(camera_height=1.2)
    state.camera_info(camera_info(f, T0, "camera", CALIB))
    state.odometry(_odom(T0))
    assert state.missing_first_inputs() and state.camera is not None and state.camera.mount_height == 1.2
    state.tf_static(tf_message(f, [transform_stamped(f, T0, "base_link", "camera", (0.0, 0.0, 1.65),
                                                     quaternion_from_matrix(optical_mount_rotation(0.0)))]))
    assert not state.missing_first_inputs() and state.camera.mount_height == 1.65
    state.settings = dataclasses.replace(state.settings, camera_from_tf=False)
    assert not state.missing_first_inputs()


def test_a_mount_that_came_before_the_camera_info_naming_its_frame_is_found() -> None:
    """On a real stack the latched /tf_static usually comes first, while the camera frame is not known yet."""
    state, _, logger, _ = _state(camera_height=1.2)
    state.tf_static(tf_message(f, [transform_stamped(f, T0, "base_link", "cam_optical", (0.0, 0.0, 1.65),
                                                     quaternion_from_matrix(optical_mount_rotation(0.0)))]))
    assert not logger.lines["info"]  # not the default frame "camera": nothing found yet
    state.camera_info(camera_info(f, T0, "cam_optical", CALIB))
    state.odometry(_odom(T0))
    assert state.camera is not None and state.camera.mount_height == 1.65 and not state.missing_first_inputs()
    assert "camera mount from /tf_static (base_link -> cam_optical)" in logger.lines["info"][0]


def test_each_frames_calibration_outcome_names_what_is_missing() -> None:
    state, stats, _, clock = _state(max_odom_gap=0.5)
    state.inputs(T0)
    assert stats.calibration.last_problem == "no camera_info" and state.missing() == "no camera_info"
    state.camera_info(camera_info(f, T0, "camera", CALIB))
    state.inputs(T0)
    assert stats.calibration.last_problem == "no odometry" and state.missing() == "no odometry"
    state.odometry(_odom(T0))
    state.odometry(_odom(T0 + NS // 10))
    assert state.missing() is None and state.calibrated
    state.inputs(T0 + NS // 20)
    assert stats.calibration.failed == 2 and stats.calibration._items[-1] is None  # interpolated
    state.inputs(T0 + NS // 5)  # 0.1 s after the newest sample: held, applied but extrapolated
    assert stats.calibration.last_problem == ("pose extrapolated (the nearest odometry sample is 0.10 s from the "
                                              "frame)")
    assert state.calibrated
    clock.t += 3.0  # odometry stopped: 3 s later a frame 2 s after the newest sample
    assert state.inputs(T0 + 2 * NS) == (None, None)
    assert stats.calibration.last_problem == ("odometry silent for 3.0 s (newest sample 1.90 s before the frame): "
                                              "frames are processed uncalibrated at once, without odom_wait")
    assert not state.calibrated  # the last frame was not calibrated: reported so
    assert state.odometry_silent_s() == 3.0


def test_frames_do_not_wait_for_odometry_that_is_gone_and_wait_again_when_it_returns() -> None:
    state, stats, _, clock = _state(max_odom_gap=0.5)
    state.camera_info(camera_info(f, T0, "camera", CALIB))
    state.odometry(_odom(T0))
    assert state.odometry_behind(T0 + NS // 10)          # 0.1 s behind: the sample after the frame may come
    assert state.odometry_behind(T0 + 6 * NS // 10)      # 0.6 s behind, but it came just now: lagging, waited for
    clock.t += 0.6
    assert not state.odometry_behind(T0 + 6 * NS // 10)  # 0.6 s behind and silent for 0.6 s: gone, no wait
    assert state.odometry_behind(T0 + 4 * NS // 10)      # within max_odom_gap of the newest sample: waited for
    state.odometry(_odom(T0 + NS))                       # it returns
    assert state.odometry_behind(T0 + 16 * NS // 10)
    state.inputs(T0 + 2 * NS)                            # lagging 1 s behind the frame, not silent: said so
    assert stats.calibration.last_problem == "odometry 1.00 s behind the frame (beyond max_odom_gap 0.5 s after odom_wait)"


def test_a_restart_keeps_the_odometry_of_the_new_stream() -> None:
    state, _, _, _ = _state()
    state.camera_info(camera_info(f, T0, "camera", CALIB))
    for k in range(5):
        state.odometry(_odom(T0 + 10 * NS + k * NS // 10))
    state.odometry(_odom(T0))        # the looped source's first odometry, before its first frame
    state.restart(T0 + NS // 100, 0.5)
    assert state.poses.span == (T0 / NS, T0 / NS) and state.inputs(T0)[1] is not None
    state.odometry(_odom(T0 + 30 * NS))  # odometry far ahead of the frame the source restarts with:
    state.restart(T0, 0.5)               # it belongs to the stream before the restart
    assert not len(state.poses)
