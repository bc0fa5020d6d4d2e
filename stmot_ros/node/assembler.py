"""From images and detection arrays to the frames to track, in stamp order (no ROS imports).

:class:`FrameAssembler` pairs each detection array with its image (:class:`~stmot_ros.node.sync.StampSynchronizer`:
the same stamp or the nearest within ``sync_slop``), holds each pair until its calibration inputs are there, and
hands the frames over in stamp order (``on_frame``). Without images (``images=False``: the node's
``use_images``) each detection array is a frame of its own, its image None, and goes through the same odometry
wait and restart rules:

* **The odometry wait.** With calibration on, a frame waits up to ``odom_wait`` s (``clock``) for an odometry
  sample at or after its stamp, so that its ego pose is interpolated between two samples rather than
  extrapolated. The first frames wait as long for the first camera_info, odometry and (``camera_from_tf``)
  camera mount from ``/tf_static``, which come on their own topics and may come after them; once one such wait
  has run out, no frame waits for them again. At most ``sync_queue`` frames wait.
* **Restarts.** A stamp more than :data:`TIME_JUMP_BACK_NS` older than the last frame's means the source
  restarted (a looped bag): the frames waiting are handed over, ``on_restart(reason, stamp_ns)`` is called (the
  node resets the tracker and what follows it; the new stream's odometry stays) and pairing starts afresh. For
  :data:`RESTART_GRACE_S` after that, messages newer than the restarted stream by more than the jump are
  stragglers of the old one, dropped as ``stale_after_reset``.
"""
from __future__ import annotations

import time
from collections import deque
from typing import Callable, Generic, Protocol, TypeVar

from msg_adapters.common import NS_PER_S
from stmot_ros.node.params import NodeSettings
from stmot_ros.node.stats import NodeStats
from stmot_ros.node.sync import StampSynchronizer, SyncCounters

I = TypeVar("I")  # what an image is to the caller  # noqa: E741
D = TypeVar("D")  # what a detection array is to the caller

TIME_JUMP_BACK_NS = NS_PER_S // 2  # a stamp this much older than the last frame means the source restarted
RESTART_GRACE_S = 1.0              # after a restart, newer stamps from before it are stragglers for this long


class CalibrationInputs(Protocol):
    """What the odometry wait asks of the calibration state (:class:`stmot_ros.node.calibration.CalibrationState`)."""

    def missing_first_inputs(self) -> bool:
        """No camera_info or no odometry has come yet."""
        ...

    def odometry_behind(self, stamp_ns: int) -> bool:
        """A camera model is known and the newest odometry is older than ``stamp_ns``."""
        ...


class FrameAssembler(Generic[I, D]):
    """Pairs, holds and releases frames; see the module docstring. ``on_frame(stamp_ns, image, detections)``
    processes a frame; ``on_restart(reason, stamp_ns)`` resets what follows when the source restarted with a
    message stamped ``stamp_ns``."""

    def __init__(self, settings: NodeSettings, calibration: CalibrationInputs, stats: NodeStats,
                 on_frame: Callable[[int, I | None, D], None], on_restart: Callable[[str, int], None],
                 clock: Callable[[], float] = time.monotonic, images: bool = True) -> None:
        """``images``: whether detection arrays pair with images; without, ``on_frame`` gets None for the image."""
        self._sync: StampSynchronizer[I, D] = StampSynchronizer(int(settings.sync_slop * NS_PER_S),
                                                                settings.sync_queue)
        self.images = images
        self._settings = settings
        self._calibration, self._stats = calibration, stats
        self._on_frame, self._on_restart, self._clock = on_frame, on_restart, clock
        self._waiting: deque[tuple[int, I | None, D, float]] = deque()  # paired frames and their deadlines (clock s)
        self._last_frame_ns: int | None = None
        self._restart: tuple[int, float] | None = None  # (newest stamp since a restart, end of the grace period)
        self._first_wait_over = False  # a frame waited odom_wait in vain for the first camera_info or odometry

    @property
    def settings(self) -> NodeSettings:
        return self._settings

    @settings.setter
    def settings(self, settings: NodeSettings) -> None:
        self._settings = settings
        self._sync.slop_ns = int(settings.sync_slop * NS_PER_S)

    @property
    def counters(self) -> SyncCounters:
        """Paired, unpaired, late and overflow counts of the pairing."""
        return self._sync.counters

    @property
    def waiting(self) -> int:
        """Frames paired and waiting for their calibration inputs."""
        return len(self._waiting)

    def add_image(self, stamp_ns: int, image: I) -> None:
        """Offer an image; the frames it completes and may go are handed over (ignored without images)."""
        if self.images and self._admit(stamp_ns):
            self._hold(self._sync.add_image(stamp_ns, image))

    def add_detections(self, stamp_ns: int, detections: D) -> None:
        """Offer a detection array; the frames it completes (without images: its own) and may go are handed
        over."""
        if self._admit(stamp_ns):
            self._hold(self._sync.add_detections(stamp_ns, detections) if self.images
                       else self._sync.add_alone(stamp_ns, detections))

    def _admit(self, stamp: int) -> bool:
        """Restart detection: False for a straggler of the stream before a restart."""
        if self._last_frame_ns is not None and stamp < self._last_frame_ns - TIME_JUMP_BACK_NS:
            reason = (f"time went backwards ({(self._last_frame_ns - stamp) / NS_PER_S:.2f} s): the source "
                      "restarted (a looped bag?); tracker reset")
            self._restart = (stamp, self._clock() + RESTART_GRACE_S)
            self.release(force=True)  # the frames waiting belong to the stream before the restart
            self._sync.reset()
            self._last_frame_ns = None
            self._on_restart(reason, stamp)
        elif self._restart is not None:
            newest, until = self._restart
            if self._clock() > until:
                self._restart = None
            elif stamp > newest + TIME_JUMP_BACK_NS:
                self._stats.drop("stale_after_reset")
                return False
            else:
                self._restart = (max(newest, stamp), until)
        return True

    def _hold(self, pairs: list[tuple[int, I, D]] | list[tuple[int, None, D]]) -> None:
        deadline = self._clock() + self._settings.odom_wait
        for stamp_ns, image, detections in pairs:
            self._waiting.append((stamp_ns, image, detections, deadline))
        self.release()

    def release(self, force: bool = False) -> None:
        """Hand over the waiting frames, oldest first, each once the odometry has reached its stamp, its
        ``odom_wait`` is over or calibration cannot apply anyway; all of them with ``force``."""
        while self._waiting:
            stamp_ns, image, detections, deadline = self._waiting[0]
            if not force and len(self._waiting) <= self._settings.sync_queue and self._needs_inputs(stamp_ns):
                if self._clock() < deadline:
                    return
                if self._waits_for_first_inputs():  # they did not come in time: no frame waits for them again
                    self._first_wait_over = True
                    self._stats.first_inputs_timeouts += 1
                else:
                    self._stats.odom_timeouts += 1
            self._waiting.popleft()
            self._last_frame_ns = stamp_ns
            self._on_frame(stamp_ns, image, detections)

    def _needs_inputs(self, stamp_ns: int) -> bool:
        """Whether a frame should wait: for the first camera_info and odometry (until one wait for them has run
        out), or for the odometry after its stamp."""
        s = self._settings
        if not (s.calibrate and s.odom_wait > 0):
            return False
        return self._waits_for_first_inputs() or self._calibration.odometry_behind(stamp_ns)

    def _waits_for_first_inputs(self) -> bool:
        return not self._first_wait_over and self._calibration.missing_first_inputs()
