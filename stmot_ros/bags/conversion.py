"""MOTChallenge sequence -> rosbag2 bag (metadata v9, MCAP, CDR), one bag per sequence.

Topics (frame ids and QoS in :mod:`stmot_ros.bags.topics`), written per frame in this order, every message
of frame k stamped (header and bag log time) ``start_ns + round((k - 1) * 1e9 / fps)``:

1. ``/odom`` ``nav_msgs/msg/Odometry`` ``odom`` -> ``base_link``: the origin with zero twist (MOT15 has no
   ego motion), or the pose interpolated from ``--odom CSV`` (:mod:`stmot_ros.bags.odom`). First in the frame
   so that a tracker has the pose of a stamp before the detections of that stamp.
2. ``/camera/camera_info`` ``sensor_msgs/msg/CameraInfo`` (:mod:`stmot_ros.bags.calibration`).
3. ``/camera/image_raw/compressed`` ``sensor_msgs/msg/CompressedImage``: the image file's bytes unchanged,
   format ``jpeg`` (``png`` for PNG files); or with ``raw=True`` ``/camera/image_raw`` ``sensor_msgs/msg/Image``
   ``bgr8`` as OpenCV decodes the file.
4. ``/detections`` ``vision_msgs/msg/Detection2DArray`` from ``det/det.txt`` (every frame, possibly empty):
   centre/size in px, ``results[0].hypothesis`` = (``class_id``, det score), ``id`` = ``""``; with
   ``det/classes.txt`` (``stmot synth`` writes one) each detection's class id from it instead.
5. ``/ground_truth`` (only when ``gt/gt.txt`` exists): ``id`` = the ground-truth id, score = the gt
   "considered" flag (1.0, or 0.0 for rows evaluators ignore).

``/tf_static`` ``tf2_msgs/msg/TFMessage`` holds ``base_link`` -> ``camera`` once, at the first stamp: the
optical frame at ``(0, 0, mount_height)`` pitched down by ``pitch_deg``.

``metadata.yaml`` ``custom_data`` records what :mod:`stmot_ros.bags.export` needs to number frames again
(``stmot.frame_rate``, ``stmot.start_time_ns``) and the conversion's inputs (see :func:`convert_sequence`).
Nothing depends on the clock or the machine, so converting the same input twice gives identical bytes.
"""
from __future__ import annotations

import math
import os
import time
from datetime import datetime, timezone
from decimal import Decimal, InvalidOperation
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from msg_adapters import cdr
from msg_adapters.camera import CameraCalibration, camera_info
from msg_adapters.factory import RosbagsFactory
from msg_adapters.geometry import odometry, optical_mount_rotation, quaternion_from_matrix, tf_message, \
    transform_stamped
from stmot_ros import __version__
from stmot_ros.bags import topics as T
from stmot_ros.bags.calibration import DEFAULT_HFOV_DEG, camera_for
from stmot_ros.bags.errors import BagError
from stmot_ros.bags.odom import frame_poses, read_odom_csv
from stmot_ros.bags.source import Source, compressed_format, image_size, open_source
from stmot_ros.bags.writer import BagWriter
from stmot_ros.errors import DatasetError, ImageError
from stmot_ros.mot15 import MOT_CLASS, decode_image, find_sequences

NS = 1_000_000_000
DEFAULT_START_NS = 1_420_070_400 * NS  # 2015-01-01T00:00:00Z (the year of MOT15)


@dataclass(frozen=True)
class ConvertOptions:
    """Conversion settings. Distances in m, angles in deg, stamps in ns since the Unix epoch."""

    raw: bool = False                   # /camera/image_raw bgr8 instead of the passed-through JPEG/PNG
    camera_file: Path | None = None     # ROS camera_calibration YAML; else CameraCalibration.from_fov
    hfov_deg: float = DEFAULT_HFOV_DEG  # assumed horizontal field of view without camera_file
    class_id: str = MOT_CLASS           # results[0].hypothesis.class_id of detections and ground truth
    odom_csv: Path | None = None        # t,x,y,yaw poses (s since frame 1, m, rad); else stationary
    mount_height: float = 1.5           # camera above base_link (m)
    pitch_deg: float = 0.0              # camera pitch, positive looking down (deg)
    start_ns: int = DEFAULT_START_NS    # stamp of frame 1
    skip_bad_frames: bool = False       # warn and skip a bad frame (any problem) instead of failing
    skip_bad_images: bool = False       # warn and skip a frame whose image is truncated or corrupt
    overwrite: bool = False             # replace an existing output bag
    verify_images: bool = False         # fully decode every passed-through image (slower)
    fsync: bool = False                 # flush the bag to disk before it is moved into place
    default_frame_rate: float | None = None  # Hz, for sequences without seqinfo.ini (required for those)

    def __post_init__(self) -> None:
        for name in ("hfov_deg", "mount_height", "pitch_deg", "default_frame_rate"):
            value = getattr(self, name)
            if value is not None and not math.isfinite(float(value)):
                raise BagError(f"{name}={value!r}: must be finite")
        if not 0.0 < self.hfov_deg < 180.0:
            raise BagError(f"hfov_deg={self.hfov_deg}: must be in (0, 180)")
        if not abs(self.pitch_deg) < 90.0:
            raise BagError(f"pitch_deg={self.pitch_deg}: must be in (-90, 90)")
        if self.default_frame_rate is not None and not self.default_frame_rate > 0:
            raise BagError(f"default_frame_rate={self.default_frame_rate}: must be > 0")
        if isinstance(self.start_ns, bool) or not isinstance(self.start_ns, int) or not 0 <= self.start_ns < 2**31 * NS:
            raise BagError(f"start_ns={self.start_ns!r}: must be integer ns in [0, 2**31 s)")
        if not self.class_id or "\x00" in self.class_id:
            raise BagError(f"class_id={self.class_id!r}: must be a non-empty string")


@dataclass(frozen=True)
class SkippedFrame:
    frame: int
    reason: str


@dataclass(frozen=True)
class ConvertResult:
    """One converted sequence: frames written, frames skipped (with reasons), messages per topic, the bag's
    size in bytes, the source image bytes read and the wall time in s."""

    sequence: str
    bag: Path
    frames: int
    skipped: tuple[SkippedFrame, ...]
    topics: dict[str, int]
    bag_bytes: int
    image_bytes: int
    seconds: float
    warnings: tuple[str, ...] = field(default=())

    @property
    def messages(self) -> int:
        return sum(self.topics.values())

    @property
    def mb(self) -> float:
        return self.bag_bytes / 1e6

    @property
    def mb_per_s(self) -> float:
        return self.mb / self.seconds if self.seconds > 0 else float("inf")

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else float("inf")


Callback = Callable[..., None]


def parse_start_time(text: str) -> int:
    """ns since the Unix epoch from seconds (``1420070400``, ``1420070400.5``; exact, no float rounding) or
    an ISO 8601 time with a zone (``2015-01-01T00:00:00Z``). BagError otherwise."""
    s = text.strip()
    try:
        seconds = Decimal(s)
        if not seconds.is_finite():
            raise BagError(f"start time {text!r}: must be a finite number of seconds")
        ns = int(seconds * NS)
    except InvalidOperation:
        try:
            when = datetime.fromisoformat(s.replace("Z", "+00:00").replace("z", "+00:00"))
        except ValueError:
            raise BagError(f"start time {text!r}: expected seconds since the epoch or an ISO 8601 time") from None
        if when.tzinfo is None:
            raise BagError(f"start time {text!r}: give a time zone (e.g. 'Z' for UTC)")
        delta = when - datetime(1970, 1, 1, tzinfo=timezone.utc)
        ns = (delta.days * 86400 + delta.seconds) * NS + delta.microseconds * 1000
    if not 0 <= ns < 2**31 * NS:
        raise BagError(f"start time {text!r}: must be between 1970 and 2038 (ROS time)")
    return ns


def frame_stamp_ns(start_ns: int, frame: int, frame_rate: float) -> int:
    """Stamp of 1-based ``frame``: ``start_ns + round((frame - 1) * 1e9 / frame_rate)``."""
    return start_ns + round((frame - 1) * 1e9 / frame_rate)


def _dir_bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.iterdir() if p.is_file())


@dataclass
class _Job:
    """Everything a conversion needs, read and checked before the bag is opened."""

    source: Source
    fmt: str | None                # "jpeg" / "png" (checked, and passed through unless raw), or None
    calib: CameraCalibration
    frames: list[int]
    stamps: list[int]
    poses: np.ndarray              # (K, 6) x, y, yaw, vx, vy, wz per frame
    moving: bool                   # poses from a CSV (else all zero)
    gt_ids: dict[int, bytes]       # ground-truth id -> its Detection2D.id bytes
    classes: bool = False          # det/classes.txt names each detection's class (else options.class_id)


def _prepare(path: Path, options: ConvertOptions, warn: Callback) -> _Job:
    src = open_source(path, skip_bad_frames=options.skip_bad_frames, default_frame_rate=options.default_frame_rate)
    seq, info = src.seq, src.seq.info
    for note in src.notes:
        warn(note)
    fmt = compressed_format(info.im_ext)
    if not options.raw and fmt is None:
        raise BagError(f"{info.path / info.im_dir}: '{info.im_ext}' images cannot be passed through as "
                       "CompressedImage (JPEG and PNG can); convert with --raw")
    calib = camera_for(info.width, info.height, options.camera_file, options.hfov_deg, source=str(info.path))
    frames = list(seq.frames())
    stamps = [frame_stamp_ns(options.start_ns, k, info.frame_rate) for k in frames]
    if stamps[-1] >= 2**31 * NS:
        raise BagError(f"{info.path}: the last frame's stamp is beyond what ROS time holds; lower --start-time")
    samples = read_odom_csv(options.odom_csv) if options.odom_csv is not None else None
    poses = frame_poses(samples, (np.array(frames) - 1) / info.frame_rate, source=str(options.odom_csv))
    gt = seq.ground_truth
    ids = np.unique(np.concatenate([g.ids for g in gt.values()])) if gt else np.zeros(0, np.int64)
    return _Job(src, fmt, calib, frames, stamps, poses, samples is not None,
                {int(j): str(int(j)).encode() for j in ids.tolist()},
                (info.path / "det" / "classes.txt").is_file())


def convert_sequence(path: Path | str, out_dir: Path | str, options: ConvertOptions = ConvertOptions(), *,
                     bag_name: str | None = None, on_start: Callback | None = None,
                     on_frame: Callback | None = None, on_warning: Callback | None = None) -> ConvertResult:
    """Convert one sequence folder into the bag ``out_dir/<bag_name or folder name>``.

    ``on_start(name, frames)`` is called once the sequence is open, ``on_frame(frame)`` after each frame
    (written or skipped) and ``on_warning(text)`` for each skipped frame or ignored input. Raises BagError
    (file and line, or frame, named) for bad input unless ``options.skip_bad_frames`` (any bad frame) or
    ``options.skip_bad_images`` (a truncated or corrupt image) makes it a skipped frame, and if the bag exists
    without ``options.overwrite``. A sequence without ``seqinfo.ini`` needs ``options.default_frame_rate``
    (the bag's clock). The bag appears only when complete.
    """
    t0 = time.perf_counter()
    path = Path(path)
    warn: Callback = on_warning or (lambda _msg: None)
    writer = BagWriter(Path(out_dir) / (bag_name or path.name), overwrite=options.overwrite, fsync=options.fsync,
                       on_warning=warn)
    writer.check_target()
    job = _prepare(path, options, warn)
    info = job.source.seq.info
    if on_start is not None:
        on_start(info.name, len(job.frames))
    with writer:
        skipped, image_bytes = _write_frames(job, writer, options, warn, on_frame)
        if len(skipped) == len(job.frames):
            raise BagError(f"{info.path}: every frame is bad; no bag written")
        writer.set_custom_data({
            "stmot.sequence": info.name,
            "stmot.frame_rate": repr(float(info.frame_rate)),
            "stmot.start_time_ns": str(options.start_ns),
            "stmot.frames": str(info.length),
            "stmot.skipped_frames": ",".join(str(s.frame) for s in skipped),
            "stmot.image_topic": T.IMAGE_RAW if options.raw else T.IMAGE_COMPRESSED,
            "stmot.class_id": options.class_id,
            "stmot.camera": "file" if options.camera_file is not None else f"hfov {options.hfov_deg:g} deg",
            "stmot.odom": "csv" if job.moving else "stationary",
            "stmot.version": __version__,
        })
        counts = writer.counts
    warnings = tuple(job.source.notes) + tuple(f"frame {s.frame} skipped: {s.reason}" for s in skipped)
    return ConvertResult(info.name, writer.path, len(job.frames) - len(skipped), tuple(skipped), counts,
                         _dir_bytes(writer.path), image_bytes, time.perf_counter() - t0, warnings)


def _write_frames(job: _Job, writer: BagWriter, options: ConvertOptions, warn: Callback,
                  on_frame: Callback | None) -> tuple[list[SkippedFrame], int]:
    """Write /tf_static, then every frame's messages; returns the skipped frames and the image bytes read."""
    seq, info = job.source.seq, job.source.seq.info
    store = writer.store
    f = RosbagsFactory(store)
    c_tf = writer.add_topic(T.TF_STATIC, "tf2_msgs/msg/TFMessage", T.LATCHED_QOS)
    c_odom = writer.add_topic(T.ODOM, "nav_msgs/msg/Odometry", T.STREAM_QOS)
    c_info = writer.add_topic(T.CAMERA_INFO, "sensor_msgs/msg/CameraInfo", T.STREAM_QOS)
    c_img = writer.add_topic(T.IMAGE_RAW, "sensor_msgs/msg/Image", T.STREAM_QOS) if options.raw else \
        writer.add_topic(T.IMAGE_COMPRESSED, "sensor_msgs/msg/CompressedImage", T.STREAM_QOS)
    c_det = writer.add_topic(T.DETECTIONS, "vision_msgs/msg/Detection2DArray", T.STREAM_QOS)
    ground_truth = seq.ground_truth
    c_gt = None if ground_truth is None else \
        writer.add_topic(T.GROUND_TRUTH, "vision_msgs/msg/Detection2DArray", T.STREAM_QOS)

    start = job.stamps[0]
    mount = quaternion_from_matrix(optical_mount_rotation(math.radians(options.pitch_deg)))
    tf = transform_stamped(f, start, T.FRAME_BASE, T.FRAME_CAMERA, (0.0, 0.0, options.mount_height), mount)
    writer.write_message(c_tf, start, tf_message(f, [tf]))
    # per-frame messages whose content does not change: serialized once, restamped per frame
    info_cdr = bytes(store.serialize_cdr(camera_info(f, start, T.FRAME_CAMERA, job.calib), c_info.msgtype))
    still_cdr = None if job.moving else bytes(store.serialize_cdr(
        odometry(f, start, T.FRAME_ODOM, T.FRAME_BASE, 0.0, 0.0, 0.0), c_odom.msgtype))
    encoder = cdr.Detection2DArrayEncoder(T.FRAME_CAMERA, options.class_id)
    detections, fmt, gt_ids = seq.detections, job.fmt, job.gt_ids
    decode = options.raw or options.verify_images
    room = 0 if options.raw else len(cdr.compressed_image_prefix(0, T.FRAME_CAMERA, fmt, 1))
    skipped: list[SkippedFrame] = []
    image_bytes = 0

    for i, k in enumerate(job.frames):
        stamp = job.stamps[i]
        problem = job.source.bad_frames.get(k)
        image = pixels = None
        damaged = False
        if problem is None:
            problem, damaged, image, pixels = _load_image(seq.image_path(k), fmt, info.width, info.height,
                                                          decode, room)
        if problem is not None:
            if not (options.skip_bad_frames or (damaged and options.skip_bad_images)):
                raise BagError(f"frame {k}: {problem}")
            skipped.append(SkippedFrame(k, problem))
            warn(f"frame {k} skipped: {problem}")
            if on_frame is not None:
                on_frame(k)
            continue
        if still_cdr is not None:
            odom = cdr.restamp(still_cdr, stamp)
        else:
            x, y, yaw, vx, vy, wz = job.poses[i].tolist()
            odom = bytes(store.serialize_cdr(odometry(f, stamp, T.FRAME_ODOM, T.FRAME_BASE, x, y, yaw, vx, vy, wz),
                                             c_odom.msgtype))
        if options.raw:
            img_msg: bytearray | list = cdr.bgr8_image_cdr(stamp, T.FRAME_CAMERA, pixels)
        else:  # the file's bytes follow the room left for the prefix
            image[:room] = cdr.compressed_image_prefix(stamp, T.FRAME_CAMERA, fmt, len(image) - room)
            img_msg = image
        d = detections[k]
        classes = list(d.labels) if job.classes and d.labels is not None else None  # det/classes.txt's
        items = [(c_odom, odom), (c_info, cdr.restamp(info_cdr, stamp)), (c_img, img_msg),
                 (c_det, encoder.encode(stamp, d.boxes, d.scores, validate=False, class_ids=classes))]
        if c_gt is not None:
            g = ground_truth[k]
            items.append((c_gt, encoder.encode(stamp, g.boxes, g.considered.astype(np.float64),
                                               [gt_ids[j] for j in g.ids.tolist()], validate=False)))
        image_bytes += len(image) - room
        writer.write_many(stamp, items)
        if on_frame is not None:
            on_frame(k)
    return skipped, image_bytes


class _Image(NamedTuple):
    """One frame's image file: ``problem`` naming the file (None when good), ``damaged`` when the problem is
    the file's content (truncated, corrupt, undecodable), ``buffer`` and ``pixels`` as :func:`_load_image`
    says."""

    problem: str | None
    damaged: bool = False
    buffer: bytearray | None = None
    pixels: np.ndarray | None = None


def _load_image(path: Path, fmt: str | None, width: int, height: int, decode: bool, room: int = 0) -> _Image:
    """One frame's image file. ``buffer`` holds ``room`` free bytes and then the file, read into it once, so
    that the message (a CDR prefix, then the file) needs no copy of the file. The file's headers and end
    marker are checked (:func:`~stmot_ros.bags.source.image_size`); with ``decode`` it is decoded into
    ``pixels`` (BGR) by :func:`stmot_ros.mot15.decode_image`, which also catches the damage libjpeg reports
    while decoding."""
    try:
        with open(path, "rb", buffering=0) as f:
            size = os.fstat(f.fileno()).st_size
            buf = bytearray(room + size)
            got = f.readinto(memoryview(buf)[room:])
            more = f.read(1)  # nothing past the size fstat gave
    except FileNotFoundError:
        return _Image(f"{path}: image file is missing")
    except OSError as e:
        return _Image(f"{path}: cannot read image: {e.strerror or e}")
    if got != size or more:
        return _Image(f"{path}: image file changed size while being read (fstat said {size} bytes)")
    data = memoryview(buf)[room:]
    if fmt is not None:
        try:
            w, h = image_size(data, fmt)
        except ValueError as e:
            return _Image(f"{path}: {e}", damaged=True)
        if (w, h) != (width, height):
            return _Image(f"{path}: image is {w}x{h} but seqinfo.ini says {width}x{height}")
    if not decode:
        return _Image(None, buffer=buf)
    try:
        img = decode_image(data, path)
    except ImageError as e:
        return _Image(str(e), damaged=True)
    if img.shape[:2] != (height, width):
        return _Image(f"{path}: image is {img.shape[1]}x{img.shape[0]} but seqinfo.ini says {width}x{height}")
    return _Image(None, buffer=buf, pixels=img)


def convert(paths: Iterable[Path | str], out_dir: Path | str, options: ConvertOptions = ConvertOptions(), *,
            on_start: Callback | None = None, on_frame: Callback | None = None,
            on_warning: Callback | None = None) -> list[ConvertResult]:
    """Convert every sequence found under ``paths`` (sequence folders or folders of sequences) into
    ``out_dir/<sequence folder name>``. Every output name is checked before anything is written: a bag that
    exists (without ``options.overwrite``) or two sequences with the same name raise BagError. Sequences are
    converted in order; the first error stops the run (bags finished before it stay)."""
    try:
        seqs = find_sequences(paths)
    except DatasetError as e:
        raise BagError(str(e)) from e
    out = Path(out_dir)
    seen: dict[str, Path] = {}
    for s in seqs:
        if s.name in seen:
            raise BagError(f"{s} and {seen[s.name]}: two sequences named {s.name!r} would write the same bag")
        seen[s.name] = s
    existing = []
    for s in seqs:
        try:
            BagWriter(out / s.name, overwrite=options.overwrite).check_target()
        except BagError as e:
            existing.append(str(e))
    if existing:
        raise BagError("; ".join(existing))
    return [convert_sequence(s, out, options, on_start=on_start, on_frame=on_frame, on_warning=on_warning)
            for s in seqs]
