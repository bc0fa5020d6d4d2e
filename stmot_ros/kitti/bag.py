"""KITTI tracking sequence -> rosbag2 bag (metadata v9, MCAP, CDR), one bag per sequence, as
:mod:`stmot_ros.bags.conversion` writes MOTChallenge ones (same writer, topics, frame ids, QoS and stamps).

KITTI frame k (0-based) is stamped (header and bag log time) ``start_ns + round(k * 1e9 / 10)``: the MOTChallenge
rule with tracker frame k + 1 (:func:`stmot_ros.bags.conversion.frame_stamp_ns`), so ``stmot export`` numbers
the frames 1.. (KITTI frame + 1, as ``stmot track``'s tracker does). There are no images, so no image topic.
Per frame, in this order, all at the frame's stamp:

1. ``/odom`` ``nav_msgs/msg/Odometry`` ``odom`` -> ``base_link``: the base's planar pose (x, y, yaw; z 0) in
   REP 103 axes and its twist (vx, vy in ``base_link``, wz), from the camera poses
   (:func:`stmot_ros.kitti.geometry.odometry_from_poses`). First, so that a tracker has the pose of a stamp
   before its detections.
2. ``/camera/camera_info`` ``sensor_msgs/msg/CameraInfo``: the image size (:attr:`KittiSequence.width` /
   ``height``), K = P2's 3x3, P = P2 unchanged (its fourth column is camera 2's offset from the rectified
   reference camera, as ROS writes a stereo camera's), R identity and zero plumb_bob distortion (the images
   are rectified).
3. ``/detections`` ``vision_msgs/msg/Detection2DArray`` (every frame, possibly empty): every class of the
   chosen detector, ``results[0].hypothesis`` = (``car``/``pedestrian``/``cyclist``, the file's raw score:
   PointRCNN logits), ``id`` = ``""``; box centre/size px from (x1, y1, x2 - x1, y2 - y1).
4. ``/ground_truth`` (when ``label_02/`` exists): every label row of the frame in file order, DontCare
   included; ``class_id`` the lowercased KITTI type (``car``, ``van``, ``person_sitting``, ``dontcare``, ...),
   ``id`` the track id (``-1`` for DontCare), score 1.0 (0.0 for DontCare, a region evaluators ignore, as
   the MOTChallenge bags' "considered" flag), ``results[0].pose.pose.position`` the bottom centre of the 3D
   box in ``odom`` (x, y m; z 0), as the synthetic drive's ground truth carries its footprint centre
   (DontCare, which has no 3D box: the origin).

``/tf_static`` holds ``base_link`` -> ``camera`` once, at the first stamp: (0, 0, 1.65) m and the optical
rotation (x, y, z, w) = (-0.5, 0.5, -0.5, 0.5) (:func:`stmot_ros.kitti.geometry.static_base_to_camera`).

``metadata.yaml`` ``custom_data`` holds the clock ``stmot export`` reads (``stmot.frame_rate``,
``stmot.start_time_ns``) and what was converted (see :func:`convert_kitti_sequence`). Nothing depends on the
clock, the machine or the input's path, so converting the same sequence twice gives identical bytes.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from msg_adapters import cdr
from msg_adapters.camera import CameraCalibration, camera_info
from msg_adapters.errors import AdapterError
from msg_adapters.factory import RosbagsFactory
from msg_adapters.geometry import odometry, tf_message, transform_stamped
from stmot_ros import __version__
from stmot_ros.bags import topics as T
from stmot_ros.bags.conversion import DEFAULT_START_NS, NS, ConvertResult, frame_stamp_ns
from stmot_ros.bags.errors import BagError
from stmot_ros.bags.writer import BagWriter
from stmot_ros.kitti.dataset import KITTI_CLASSES, KittiSequence, find_kitti_sequences, list_sequences
from stmot_ros.kitti.errors import KittiError
from stmot_ros.kitti.geometry import CAMERA_HEIGHT, R_BASE_CAM, odometry_from_poses, static_base_to_camera

__all__ = ["KittiBagOptions", "camera_calibration", "convert_kitti", "convert_kitti_sequence",
           "ground_truth_positions", "kitti_stamps"]

Callback = Callable[..., None]


@dataclass(frozen=True)
class KittiBagOptions:
    """Conversion settings: ``start_ns`` the stamp of KITTI frame 0 (ns since the Unix epoch; the MOTChallenge
    converter's default and ``--start-time`` rule), ``overwrite`` an existing bag, ``fsync`` before it is moved
    into place, ``max_frames`` to write only frames 0..max_frames-1 (None: all)."""

    start_ns: int = DEFAULT_START_NS
    overwrite: bool = False
    fsync: bool = False
    max_frames: int | None = None

    def __post_init__(self) -> None:
        if isinstance(self.start_ns, bool) or not isinstance(self.start_ns, int) or not 0 <= self.start_ns < 2**31 * NS:
            raise BagError(f"start_ns={self.start_ns!r}: must be integer ns in [0, 2**31 s)")
        if self.max_frames is not None and (isinstance(self.max_frames, bool) or not isinstance(self.max_frames, int)
                                            or self.max_frames < 1):
            raise BagError(f"max_frames={self.max_frames!r}: must be an integer >= 1")


def kitti_stamps(start_ns: int, num_frames: int, frame_rate: float) -> list[int]:
    """Stamps (ns) of KITTI frames 0..num_frames-1: ``start_ns + round(k * 1e9 / frame_rate)``."""
    return [frame_stamp_ns(start_ns, k + 1, frame_rate) for k in range(num_frames)]


def camera_calibration(seq: KittiSequence) -> CameraCalibration:
    """CameraInfo terms of camera 2: the image size, K from P2, P = P2, R identity, no distortion."""
    try:
        return CameraCalibration(seq.width, seq.height, tuple(seq.intrinsics.ravel()), p=tuple(seq.p2.ravel()),
                                 camera_name=f"kitti_{seq.name}_cam2")
    except AdapterError as e:
        raise KittiError(f"{seq.root / 'calib' / (seq.name + '.txt')}: P2: {e}") from e


def ground_truth_positions(seq: KittiSequence) -> np.ndarray:
    """(N, 2) x, y m in ``odom`` of every label row's 3D box bottom centre (KITTI camera-2 coordinates of its
    frame, carried by that frame's pose: ``T_base_cam @ T_world_cam2(k) @ location``; the camera's height only
    moves z); NaN for DontCare rows, which have no 3D box. Needs labels and poses."""
    labels, poses = seq.labels, seq.poses
    if labels is None or poses is None:
        raise KittiError(f"sequence {seq.name} of {seq.root}: ground-truth positions need labels and poses")
    pose = poses[labels.frames]                                     # (N, 3, 4) T_world_cam2 of each row's frame
    world_cam = np.einsum("nij,nj->ni", pose[:, :, :3], labels.locations) + pose[:, :, 3]
    out = (world_cam @ R_BASE_CAM.T)[:, :2]                         # odom = base at frame 0: the axes swap
    out[labels.types == "DontCare"] = np.nan
    return out


@dataclass
class _Job:
    """Everything a conversion writes, read and checked before the bag is opened."""

    seq: KittiSequence
    frames: int
    stamps: list[int]
    odom: np.ndarray                         # (frames, 6) x, y, yaw (wrapped), vx, vy, wz
    calib: CameraCalibration
    gt_bounds: np.ndarray | None             # label rows of frame k: gt_order[gt_bounds[k]:gt_bounds[k + 1]]
    gt_order: np.ndarray | None
    gt_ids: list[bytes]
    gt_classes: list[str]
    gt_scores: np.ndarray | None
    gt_positions: list[tuple[float, float] | None]


def _require_inputs(seq: KittiSequence) -> None:
    """KittiError naming the folder when ``seq`` lacks what a bag needs: poses (/odom) and detections."""
    if seq.poses is None:
        raise KittiError(f"{seq.root / 'poses'}: folder not found; a bag's /odom needs the camera poses "
                         f"(poses/{seq.name}.txt)")
    if seq.detections is None:
        raise KittiError(f"{seq.root / 'det'}: folder not found; a bag's /detections needs "
                         f"det/<detector>/<Class>/{seq.name}.txt")


def _prepare(seq: KittiSequence, options: KittiBagOptions) -> _Job:
    _require_inputs(seq)
    assert seq.poses is not None
    n = seq.num_frames if options.max_frames is None else min(seq.num_frames, options.max_frames)
    stamps = kitti_stamps(options.start_ns, n, seq.frame_rate)
    if stamps[-1] >= 2**31 * NS:
        raise BagError(f"sequence {seq.name}: the last frame's stamp is beyond what ROS time holds; "
                       "lower --start-time")
    odo = odometry_from_poses(seq.poses[:n], seq.frame_rate, CAMERA_HEIGHT)
    odom = np.column_stack([odo.x, odo.y, odo.yaw_wrapped, odo.vx, odo.vy, odo.wz])
    job = _Job(seq, n, stamps, odom, camera_calibration(seq), None, None, [], [], None, [])
    labels = seq.labels
    if labels is not None:
        job.gt_order = np.argsort(labels.frames, kind="stable")
        job.gt_bounds = np.searchsorted(labels.frames[job.gt_order], np.arange(n + 1))
        job.gt_ids = [str(int(i)).encode() for i in labels.track_ids.tolist()]
        job.gt_classes = [str(t).lower() for t in labels.types.tolist()]
        job.gt_scores = np.where(labels.types == "DontCare", 0.0, 1.0)
        job.gt_positions = [None if math.isnan(x) else (x, y) for x, y in ground_truth_positions(seq).tolist()]
    return job


def _custom_data(seq: KittiSequence, frames: int, options: KittiBagOptions) -> dict[str, str]:
    return {
        "stmot.sequence": seq.name,
        "stmot.frame_rate": repr(float(seq.frame_rate)),
        "stmot.start_time_ns": str(options.start_ns),
        "stmot.frames": str(frames),
        "stmot.skipped_frames": "",
        "stmot.image_topic": "",
        "stmot.class_id": ",".join(KITTI_CLASSES),
        "stmot.camera": f"kitti P2, {seq.width}x{seq.height} ({seq.image_size_source})",
        "stmot.camera_height": repr(float(CAMERA_HEIGHT)),
        "stmot.camera_pitch": repr(0.0),
        "stmot.odom": "kitti poses",
        "stmot.dataset": "kitti",
        "stmot.kitti_first_frame": "0",
        "stmot.detector": seq.detector or "",
        "stmot.dropped_detections": str(seq.dropped_detections),
        "stmot.version": __version__,
    }


def _dir_bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.iterdir() if p.is_file())


def convert_kitti_sequence(seq: KittiSequence, out_dir: Path | str, options: KittiBagOptions = KittiBagOptions(),
                           *, on_start: Callback | None = None, on_frame: Callback | None = None,
                           on_warning: Callback | None = None) -> ConvertResult:
    """Convert ``seq`` into the bag ``out_dir/<seq.name>`` (see the module docstring).

    ``on_start(name, frames)`` once the sequence is checked, ``on_frame(kitti_frame)`` after each frame,
    ``on_warning(text)`` for detections left out and hidden folders of earlier, unfinished writes. KittiError
    when the sequence has no poses or no detections; BagError if the bag exists without ``options.overwrite``.
    The bag appears only when complete (:class:`~stmot_ros.bags.writer.BagWriter`)."""
    t0 = time.perf_counter()
    warn: Callback = on_warning or (lambda _msg: None)
    writer = BagWriter(Path(out_dir) / seq.name, overwrite=options.overwrite, fsync=options.fsync, on_warning=warn)
    writer.check_target()
    job = _prepare(seq, options)
    notes = []
    if seq.dropped_detections:
        notes.append(f"sequence {seq.name}: {seq.dropped_detections} detection(s) with zero width or height "
                     "left out")
        warn(notes[-1])
    if on_start is not None:
        on_start(seq.name, job.frames)
    with writer:
        _write_frames(job, writer, on_frame)
        writer.set_custom_data(_custom_data(seq, job.frames, options))
        counts = writer.counts
    return ConvertResult(seq.name, writer.path, job.frames, (), counts, _dir_bytes(writer.path), 0,
                         time.perf_counter() - t0, tuple(notes))


def _write_frames(job: _Job, writer: BagWriter, on_frame: Callback | None) -> None:
    """Write /tf_static, then every frame's /odom, /camera/camera_info, /detections and /ground_truth."""
    seq, store = job.seq, writer.store
    f = RosbagsFactory(store)
    c_tf = writer.add_topic(T.TF_STATIC, "tf2_msgs/msg/TFMessage", T.LATCHED_QOS)
    c_odom = writer.add_topic(T.ODOM, "nav_msgs/msg/Odometry", T.STREAM_QOS)
    c_info = writer.add_topic(T.CAMERA_INFO, "sensor_msgs/msg/CameraInfo", T.STREAM_QOS)
    c_det = writer.add_topic(T.DETECTIONS, "vision_msgs/msg/Detection2DArray", T.STREAM_QOS)
    c_gt = None if job.gt_order is None else \
        writer.add_topic(T.GROUND_TRUTH, "vision_msgs/msg/Detection2DArray", T.STREAM_QOS)

    start = job.stamps[0]
    translation, rotation = static_base_to_camera(CAMERA_HEIGHT)
    tf = transform_stamped(f, start, T.FRAME_BASE, T.FRAME_CAMERA, translation.tolist(), rotation.tolist())
    writer.write_message(c_tf, start, tf_message(f, [tf]))
    info_cdr = bytes(store.serialize_cdr(camera_info(f, start, T.FRAME_CAMERA, job.calib), c_info.msgtype))
    encoder = cdr.Detection2DArrayEncoder(T.FRAME_CAMERA, KITTI_CLASSES[0])
    detections, labels = seq.detections, seq.labels
    assert detections is not None

    for k in range(job.frames):
        stamp = job.stamps[k]
        x, y, yaw, vx, vy, wz = job.odom[k].tolist()
        odom = bytes(store.serialize_cdr(odometry(f, stamp, T.FRAME_ODOM, T.FRAME_BASE, x, y, yaw, vx, vy, wz),
                                         c_odom.msgtype))
        d = detections[k]
        items = [(c_odom, odom), (c_info, cdr.restamp(info_cdr, stamp)),
                 (c_det, encoder.encode(stamp, d.boxes, d.scores, validate=False, class_ids=d.classes.tolist()))]
        if c_gt is not None:
            assert labels is not None and job.gt_order is not None and job.gt_bounds is not None
            rows = job.gt_order[job.gt_bounds[k]:job.gt_bounds[k + 1]].tolist()
            items.append((c_gt, encoder.encode(
                stamp, labels.boxes[rows], job.gt_scores[rows], [job.gt_ids[i] for i in rows], validate=False,
                positions=[job.gt_positions[i] for i in rows], class_ids=[job.gt_classes[i] for i in rows])))
        writer.write_many(stamp, items)
        if on_frame is not None:
            on_frame(k)


def convert_kitti(root: Path | str, out_dir: Path | str, options: KittiBagOptions = KittiBagOptions(), *,
                  sequences: Sequence[str] | None = None, detector: str | None = None,
                  image_size: tuple[int, int] | Mapping[str, tuple[int, int]] | None = None,
                  on_start: Callback | None = None, on_frame: Callback | None = None,
                  on_warning: Callback | None = None) -> list[ConvertResult]:
    """Convert the sequences of the KITTI tracking folder ``root`` (all, or ``sequences`` in that order) into
    ``out_dir/<seq>/``; ``detector`` and ``image_size`` as :func:`~stmot_ros.kitti.dataset.find_kitti_sequences`
    takes them. Every sequence is read and checked, and every output name too (a bag that exists without
    ``options.overwrite``), before anything is written; the first error stops the run (bags finished before
    it stay)."""
    root = Path(root)
    list_sequences(root)  # a missing root or calib/ is named first
    for folder, need in (("poses", "/odom needs the camera poses (poses/<seq>.txt)"),
                         ("det", "/detections needs det/<detector>/<Class>/<seq>.txt")):
        if not (root / folder).is_dir():
            raise KittiError(f"{root / folder}: folder not found; a bag's {need}")
    seqs = find_kitti_sequences(root, None if sequences is None else list(sequences), detector=detector,
                                image_size=image_size)
    problems = []
    for s in seqs:
        try:
            BagWriter(Path(out_dir) / s.name, overwrite=options.overwrite).check_target()
        except BagError as e:
            problems.append(str(e))
    if problems:
        raise BagError("; ".join(problems))
    for s in seqs:
        _require_inputs(s)  # no poses or no detections: said before any bag is written
    return [convert_kitti_sequence(s, out_dir, options, on_start=on_start, on_frame=on_frame, on_warning=on_warning)
            for s in seqs]
