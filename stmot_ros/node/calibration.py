"""The node's calibration state: camera_info + camera mount -> camera model, odometry -> ego pose (no rclpy).

:class:`CalibrationState` takes the messages of ``camera/camera_info``, ``/tf_static`` and ``odom`` (either
flavour: they are read by attribute, through :mod:`msg_adapters`) and gives, for a frame's stamp, the camera
model and the ego pose that the tracker's world placement and safe distance need (:meth:`inputs`). The mount
(height, pitch, offsets) comes from ``/tf_static`` when ``camera_from_tf`` and a transform to the image's frame
are there, from ``camera_height`` / ``camera_pitch`` otherwise. Bad messages are counted (``stats.dropped``) and
warned about (throttled); they never raise.

While calibration is asked for, each frame's outcome goes into ``stats.calibration`` for the health rules: None
when its pose was interpolated, else what was missing (``no camera_info``, ``no odometry``, ``odometry silent
for X s``) or degraded (``pose extrapolated``). Odometry is *gone* for a frame when its newest sample is more
than ``max_odom_gap`` older than the frame and none has come for ``max_odom_gap`` s of wall time: the frame
does not wait for one (:meth:`odometry_behind` is False) and is processed uncalibrated at once; when odometry
comes back, frames wait for it again. (Odometry that still comes but lags, e.g. queued behind a burst, is
waited for.)
"""
from __future__ import annotations

import time
from collections import deque
from typing import Any, Callable

from msg_adapters.camera import CameraCalibration, camera_info_calibration
from msg_adapters.common import NS_PER_S, header_ns
from msg_adapters.errors import AdapterError
from msg_adapters.geometry import camera_mount, odometry_pose
from stmot_ros.core.calibration import CalibrationError, CameraModel, EgoPose, PoseBuffer
from stmot_ros.errors import StmotError
from stmot_ros.node.params import NodeSettings

from stmot_ros.node.stats import NodeStats
from stmot_ros.node.throttle import ThrottledLog

POSE_SAMPLES = 4096  # odometry samples kept at most (besides the odom_buffer seconds): 40 s at 100 Hz
TF_MESSAGES_KEPT = 16  # /tf_static messages kept to look the mount up in again (one per latched publisher)


class CalibrationState:
    """What the node knows of its camera and of the vehicle's motion; see the module docstring."""

    def __init__(self, settings: NodeSettings, stats: NodeStats, log: ThrottledLog, info: Callable[[str], object],
                 clock: Callable[[], float] = time.monotonic) -> None:
        """``info``: where the one-off lines go (the camera mount found); ``clock``: monotonic s, for the input
        rates (``camera_info``, ``odom``)."""
        self._settings = settings
        self._stats, self._log, self._info, self._clock = stats, log, info, clock
        self.poses = PoseBuffer(maxlen=POSE_SAMPLES, max_age=settings.odom_buffer)
        self.odom_frame = "odom"        # frame of the odometry, where markers are placed
        self.camera_frame = "camera"    # frame of camera_info, whose mount is looked up in /tf_static
        self.calibration: CameraCalibration | None = None
        self.camera: CameraModel | None = None
        self._mount: tuple[float, float, float, float] | None = None  # (x, y, height, pitch) from /tf_static
        self._tf_static: deque[Any] = deque(maxlen=TF_MESSAGES_KEPT)  # looked up again when the frame changes
        self._odom_at: float | None = None       # clock s of the last odometry taken
        self._last_applied: bool | None = None   # whether the last frame was calibrated (None: no frame yet)

    @property
    def settings(self) -> NodeSettings:
        return self._settings

    @settings.setter
    def settings(self, settings: NodeSettings) -> None:
        """New settings: the mount parameters and odom_buffer apply at once."""
        self._settings = settings
        self.poses.max_age = settings.odom_buffer
        if self.calibration is not None:
            self.camera = self._camera_model(self.calibration)

    # ------------------------------------------------------------------ messages
    def camera_info(self, msg: Any) -> bool:
        """Take a CameraInfo; False when it is rejected (counted as ``bad_camera_info``)."""
        self._stats.tick("camera_info", self._clock())
        try:
            calib = camera_info_calibration(msg)
        except AdapterError as e:
            self._stats.drop("bad_camera_info")
            self._log.warning("bad_camera_info", f"camera_info rejected: {e}")
            return False
        frame = str(msg.header.frame_id) or self.camera_frame
        if frame != self.camera_frame:  # the latched mount may have come first, for a frame not known then
            self.camera_frame = frame
            for tf in reversed(self._tf_static):
                if self._take_mount(tf):
                    break
        if calib != self.calibration:
            self.calibration = calib
            self.camera = self._camera_model(calib)
            self._last_applied = None if self._last_applied is False else self._last_applied
        return True

    def tf_static(self, msg: Any) -> None:
        """Take a TFMessage: the mount of the camera frame, when it holds one (said once per change). The last
        :data:`TF_MESSAGES_KEPT` are kept, for a camera_info that names another frame later."""
        self._tf_static.append(msg)
        self._take_mount(msg)

    def _take_mount(self, msg: Any) -> bool:
        """Apply the mount of the camera frame in ``msg``; False when it holds none."""
        mount = camera_mount(msg, self.camera_frame)
        if mount is None:
            return False
        parent, x, y, z, pitch = mount
        if (x, y, z, pitch) != self._mount:
            self._mount = (x, y, z, pitch)
            self._info(f"camera mount from /tf_static ({parent} -> {self.camera_frame}): "
                       f"height {z:.3f} m, pitch {pitch:.4f} rad, offset ({x:.2f}, {y:.2f}) m")
            if self.calibration is not None:
                self.camera = self._camera_model(self.calibration)
        return True

    def odometry(self, msg: Any) -> bool:
        """Take an Odometry; False when it is rejected (counted as ``bad_odom``). Odometry older than the newest
        sample clears the poses (the source restarted)."""
        self._stats.tick("odom", self._clock())
        try:
            x, y, yaw = odometry_pose(msg)
            pose = EgoPose(header_ns(msg) / NS_PER_S, x, y, yaw)
            if not self.poses.add(pose):
                self.poses.clear()
                self.poses.add(pose)
                self._log.warning("odom_back", "odometry time went backwards: pose buffer cleared")
        except (AdapterError, CalibrationError, ValueError) as e:
            self._stats.drop("bad_odom")
            self._log.warning("odom", f"odometry rejected: {e}")
            return False
        self.odom_frame = str(msg.header.frame_id) or "odom"
        self._odom_at = self._clock()
        self._last_applied = None if self._last_applied is False else self._last_applied  # the next frame tells
        return True

    def restart(self, stamp_ns: int, jump_s: float) -> None:
        """The source restarted with a frame stamped ``stamp_ns``: poses more than ``jump_s`` newer belong to the
        stream before the restart and go; those of the new stream (its odometry may come first) stay."""
        span = self.poses.span
        if span is not None and span[1] > stamp_ns / NS_PER_S + jump_s:
            self.poses.clear()

    # ------------------------------------------------------------------ what frames need
    def inputs(self, stamp_ns: int) -> tuple[CameraModel | None, EgoPose | None]:
        """(camera model, ego pose) for a frame stamped ``stamp_ns``; (None, None) when calibration is off or
        cannot apply (warned; an odometry gap is counted as ``odom_gap``). The outcome goes into
        ``stats.calibration`` (see the module docstring)."""
        if not self._settings.calibrate:
            return None, None
        camera, pose, problem = self._inputs(stamp_ns / NS_PER_S)
        self._stats.calibration.add(problem)
        self._last_applied = pose is not None
        return camera, pose

    def _inputs(self, t: float) -> tuple[CameraModel | None, EgoPose | None, str | None]:
        if self.camera is None:
            if self.calibration is None:
                self._log.warning("no_camera_info",
                                  "no camera_info received: world placement and safe distance are off")
                return None, None, "no camera_info"
            return None, None, "camera model invalid (see the warning)"
        span = self.poses.span
        if span is None:
            self._log.warning("no_odom", "no odometry received: world placement and safe distance are off")
            return None, None, "no odometry"
        try:
            pose = self.poses.at(t, max_extrapolation=self._settings.max_odom_gap, extrapolate="hold")
        except CalibrationError as e:
            self._stats.drop("odom_gap")
            behind = t - span[1]
            if self._gone(behind):
                problem = (f"odometry silent for {self.odometry_silent_s():.1f} s (newest sample {behind:.2f} s "
                           "before the frame): frames are processed uncalibrated at once, without odom_wait")
            elif behind > 0:
                problem = (f"odometry {behind:.2f} s behind the frame (beyond max_odom_gap "
                           f"{self._settings.max_odom_gap} s after odom_wait)")
            else:
                problem = f"no ego pose at the frame's stamp ({e})"
            self._log.warning("odom_gap", f"no ego pose at {t:.3f} s: {e}; {problem}")
            return None, None, problem
        if t > span[1] or t < span[0]:
            edge = span[1] if t > span[1] else span[0]
            return self.camera, pose, (f"pose extrapolated (the nearest odometry sample is {abs(t - edge):.2f} s "
                                       "from the frame)")
        return self.camera, pose, None

    def odometry_silent_s(self) -> float:
        """Seconds (``clock``) since the last odometry was taken; inf when none came."""
        return float("inf") if self._odom_at is None else self._clock() - self._odom_at

    def missing(self) -> str | None:
        """What calibration still lacks before any frame told: ``no camera_info``, ``no odometry``, or None."""
        if self.camera is None:
            return "no camera_info" if self.calibration is None else "camera model invalid"
        return None if len(self.poses) else "no odometry"

    def missing_first_inputs(self) -> bool:
        """No camera_info or no odometry has come yet, or (``camera_from_tf``) no camera mount from /tf_static:
        a frame tracked before the mount came would be placed with ``camera_height`` / ``camera_pitch``."""
        return self.calibration is None or not len(self.poses) or \
            (self._settings.camera_from_tf and self._mount is None)

    def odometry_behind(self, stamp_ns: int) -> bool:
        """The camera model is known and the newest odometry is older than ``stamp_ns`` (a frame of that stamp
        would have its pose extrapolated), unless odometry is gone (see the module docstring): waiting for it
        would only delay the frame."""
        span = self.poses.span
        if self.camera is None or span is None:
            return False
        behind = stamp_ns / NS_PER_S - span[1]
        return behind > 0 and not self._gone(behind)

    def _gone(self, behind_s: float) -> bool:
        """Odometry is gone for a frame ``behind_s`` after its newest sample (see the module docstring)."""
        gap = self._settings.max_odom_gap
        return behind_s > gap and self.odometry_silent_s() > gap

    @property
    def calibrated(self) -> bool:
        """A camera model and odometry are there, and the last frame (if one came since they last came) was
        calibrated."""
        return self.camera is not None and len(self.poses) > 0 and self._last_applied is not False

    def _camera_model(self, calib: CameraCalibration) -> CameraModel | None:
        fx, _, cx, _, fy, cy, *_ = calib.k
        s = self._settings
        x, y, height, pitch = self._mount if (self._mount and s.camera_from_tf) else \
            (0.0, 0.0, s.camera_height, s.camera_pitch)
        try:
            return CameraModel(fx, fy, cx, cy, calib.width, calib.height, height, pitch, x, y)
        except StmotError as e:
            self._log.warning("camera_model", f"camera model invalid, calibration off: {e}")
            return None
