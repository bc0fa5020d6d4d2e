"""``generate``: one synthetic drive -> a rosbag2 bag plus a MOTChallenge folder, deterministically.

    from stmot_ros.synth import generate, preset
    result = generate(preset("clean", seed=3, duration=5.0), "bags/synth-clean")
    print(result.bag, result.mot_dir, f"{result.fps:.0f} frames/s")

Frame k (1-based) is stamped ``start_ns + round((k - 1) * 1e9 / fps)``, as ``stmot convert`` stamps frames.
Log times: ``/tf_static`` first (at the first odometry stamp); ``/odom`` at its stamps (50 Hz, between
frames); ``/camera/camera_info`` and the image at the frame stamp; ``/detections`` and ``/ground_truth``
(header stamp = the frame stamp) ``det_latency`` later, as a detector delivers them, so that a node reading
the bag in log-time order already holds the odometry sample after the image stamp and interpolates
rather than extrapolates. Nothing depends on the clock or the machine: the same options give the same bytes.

``scene.json`` (in the MOT folder): ``options``, ``camera`` (fx, fy, cx, cy, width, height, mount_height,
pitch rad, mount_x, mount_y), ``start_ns``, ``fps``, ``yaw0``, ``objects`` (id, class, length, width,
height m), ``odom`` (``stamps_ns``, ``true`` and ``written`` [x, y, yaw]) and ``frames``: per frame the true
ego pose [x, y, yaw] at the frame stamp, speed, yaw rate and, per object whose projection reaches the image,
id, class, world footprint centre, nearest footprint point, distance from base_link, clipped and full boxes
(tlwh px or null) and visibility, plus the source id of every detection (-1 = false positive), in the order
of ``det/det.txt``.
"""
from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from msg_adapters import cdr
from msg_adapters.camera import CameraCalibration, camera_info
from msg_adapters.common import NS_PER_S
from msg_adapters.factory import RosbagsFactory
from msg_adapters.geometry import optical_mount_rotation, quaternion_from_matrix, tf_message, transform_stamped
from stmot_ros import __version__
from stmot_ros.bags import topics as T
from stmot_ros.bags.conversion import frame_stamp_ns
from stmot_ros.bags.errors import BagError
from stmot_ros.bags.writer import BagWriter
from stmot_ros.core.calibration import CameraModel
from stmot_ros.synth import textures as X
from stmot_ros.synth.appearance import TextureBank
from stmot_ros.synth.detector import DetectorSim
from stmot_ros.synth.errors import SynthError
from stmot_ros.synth.frame import FrameBuilder
from stmot_ros.synth.odometry import simulate_odometry
from stmot_ros.synth.options import SynthOptions
from stmot_ros.synth.output import MotFolder, check_targets, encode_detections, encode_odometry, frame_json
from stmot_ros.synth.render import Renderer
from stmot_ros.synth.scene import build_scene


@dataclass(frozen=True)
class SynthResult:
    """A finished run: paths, frames, messages per topic, ground-truth and detection rows, wall time (s)."""

    name: str
    bag: Path
    mot_dir: Path
    frames: int
    topics: dict[str, int]
    gt_rows: int
    det_rows: int
    seconds: float
    notes: tuple[str, ...] = field(default=())

    @property
    def fps(self) -> float:
        """Generated frames per second of wall time (rendering, encoding and writing)."""
        return self.frames / self.seconds if self.seconds > 0 else math.inf


def camera_model(o: SynthOptions) -> CameraModel:
    """The camera of a run (ideal pinhole from the field of view, mounted at (0, 0, mount_height))."""
    return CameraModel.from_fov(o.width, o.height, o.hfov_deg, o.mount_height, o.pitch)


def frame_stamps(o: SynthOptions) -> list[int]:
    """Header stamps (ns) of frames 1..frames, on the clock of ``stmot convert`` (:func:`frame_stamp_ns`)."""
    return [frame_stamp_ns(o.start_ns, k, o.fps) for k in range(1, o.frames + 1)]


def _rngs(seed: int) -> tuple[np.random.Generator, ...]:
    return tuple(np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4))


def generate(options: SynthOptions, output: Path | str, *, overwrite: bool = False,
             on_frame: Callable[[int], None] | None = None) -> SynthResult:
    """Generate the run of ``options`` into the bag folder ``output`` and the MOT folder ``output_mot``.

    Raises SynthError for existing outputs (without ``overwrite``) or unwritable paths; nothing half-written
    is left behind on an error or Ctrl-C (both outputs are written under temporary names)."""
    t0 = time.perf_counter()
    o = options
    bag_path = Path(output)
    mot_path = bag_path.parent / f"{bag_path.name}_mot"
    if not bag_path.name or bag_path.name in (".", ".."):
        raise SynthError(f"{output}: not a bag folder name")
    check_targets(bag_path, mot_path, overwrite)
    r_scene, r_odom, r_det, r_tex = _rngs(o.seed)
    scene = build_scene(o, r_scene)
    cam = camera_model(o)
    calib = CameraCalibration.from_fov(o.width, o.height, o.hfov_deg)
    if o.images:
        sky = X.sky_panorama(r_tex, round(2 * math.pi * cam.fx), max(1, math.ceil(cam.horizon_row)))
        renderer = Renderer(cam, sky, X.pyramid(X.ground_texture(r_tex)), True)
    else:
        renderer = Renderer(cam, None, None, False)
    builder = FrameBuilder(scene, cam, TextureBank(o.seed), renderer)
    odom = simulate_odometry(scene, o, r_odom)
    detector = DetectorSim(o, cam, r_det)
    stamps = frame_stamps(o)
    notes = []
    if not o.images:
        notes.append(f"no images: {bag_path.name} has no image topic and {mot_path.name} no img1/ "
                     "(stmot track/eval open only folders with images)")
    try:
        mot = MotFolder(mot_path, o.mot_images and o.images, _scene_header(o, cam, scene, odom))
    except OSError as e:
        raise SynthError(f"{mot_path}: cannot write: {e}") from e
    try:
        writer = BagWriter(bag_path, overwrite=overwrite)
        with writer:
            gt_rows, det_rows = _write(o, writer, mot, builder, detector, odom, stamps, cam, calib, on_frame)
            writer.set_custom_data(_custom_data(o, cam))
            counts = writer.counts
            odom_t = (odom.stamps_ns - o.start_ns) / NS_PER_S
            mot.finish(o.name, o.fps, o.frames, o.width, o.height, np.column_stack([odom_t, odom.written]), calib)
        mot.publish(overwrite)
    except BagError as e:
        mot.abort()
        raise SynthError(str(e)) from e
    except OSError as e:
        mot.abort()
        raise SynthError(f"{mot_path}: cannot write: {e}") from e
    except BaseException:
        mot.abort()
        raise
    return SynthResult(o.name, bag_path, mot_path, o.frames, counts, gt_rows, det_rows, time.perf_counter() - t0,
                       tuple(notes))


def _custom_data(o: SynthOptions, cam: CameraModel) -> dict[str, str]:
    import json
    return {
        "stmot.sequence": o.name,
        "stmot.frame_rate": repr(float(o.fps)),
        "stmot.start_time_ns": str(o.start_ns),
        "stmot.frames": str(o.frames),
        "stmot.skipped_frames": "",
        "stmot.image_topic": "" if not o.images else (T.IMAGE_RAW if o.raw else T.IMAGE_COMPRESSED),
        "stmot.class_id": "pedestrian,car",
        "stmot.camera": f"synthetic hfov {o.hfov_deg:g} deg",
        "stmot.camera_height": repr(float(cam.mount_height)),
        "stmot.camera_pitch": repr(float(cam.pitch)),
        "stmot.odom": f"synthetic {o.odom_rate:g} Hz",
        "stmot.det_latency": repr(float(o.det_latency)),
        "stmot.synth": json.dumps(o.to_json(), separators=(",", ":")),
        "stmot.version": __version__,
    }


def _write(o: SynthOptions, writer: BagWriter, mot: MotFolder, builder: FrameBuilder, detector: DetectorSim,
           odom: Any, stamps: list[int], cam: CameraModel, calib: CameraCalibration,
           on_frame: Callable[[int], None] | None) -> tuple[int, int]:
    f = RosbagsFactory(writer.store)
    enc = cdr.Detection2DArrayEncoder(T.FRAME_CAMERA)
    c_tf = writer.add_topic(T.TF_STATIC, "tf2_msgs/msg/TFMessage", T.LATCHED_QOS)
    c_odom = writer.add_topic(T.ODOM, "nav_msgs/msg/Odometry", T.STREAM_QOS)
    c_info = writer.add_topic(T.CAMERA_INFO, "sensor_msgs/msg/CameraInfo", T.STREAM_QOS)
    c_img = None
    if o.images:
        c_img = writer.add_topic(T.IMAGE_RAW, "sensor_msgs/msg/Image", T.STREAM_QOS) if o.raw else \
            writer.add_topic(T.IMAGE_COMPRESSED, "sensor_msgs/msg/CompressedImage", T.STREAM_QOS)
    c_det = writer.add_topic(T.DETECTIONS, "vision_msgs/msg/Detection2DArray", T.STREAM_QOS)
    c_gt = writer.add_topic(T.GROUND_TRUTH, "vision_msgs/msg/Detection2DArray", T.STREAM_QOS)

    first = int(min(odom.stamps_ns[0], stamps[0]))
    mount = quaternion_from_matrix(optical_mount_rotation(cam.pitch))
    tf = transform_stamped(f, first, T.FRAME_BASE, T.FRAME_CAMERA, (cam.mount_x, cam.mount_y, cam.mount_height), mount)
    writer.write_message(c_tf, first, tf_message(f, [tf]))
    info_cdr = bytes(writer.store.serialize_cdr(camera_info(f, stamps[0], T.FRAME_CAMERA, calib), c_info.msgtype))
    latency = round(o.det_latency * NS_PER_S)

    events: list[tuple[int, int, int]] = [(int(s), 1, j) for j, s in enumerate(odom.stamps_ns.tolist())]
    events += [(s, 2, k) for k, s in enumerate(stamps)]
    events += [(s + latency, 3, k) for k, s in enumerate(stamps)]
    heapq.heapify(events)
    pending: dict[int, tuple[Any, Any]] = {}
    gt_rows = det_rows = 0
    quality = [cv2.IMWRITE_JPEG_QUALITY, int(o.jpeg_quality)]
    while events:
        log, kind, k = heapq.heappop(events)
        if kind == 1:
            writer.write(c_odom, log, encode_odometry(f, log, odom.written[k], odom.twist[k]))
            continue
        stamp = stamps[k]
        if kind == 2:
            image, truth = builder.build(k + 1, stamp, (stamp - o.start_ns) / NS_PER_S)
            dets = detector.step(truth)
            items: list = [(c_info, cdr.restamp(info_cdr, stamp))]
            if c_img is not None and image is not None:
                if o.raw:
                    items.append((c_img, cdr.bgr8_image_cdr(stamp, T.FRAME_CAMERA, image)))
                if not o.raw or mot.images:
                    ok, buf = cv2.imencode(".jpg", image, quality)
                    if not ok:
                        raise SynthError(f"frame {k + 1}: JPEG encoding failed")
                    jpeg = buf.tobytes()
                    if not o.raw:
                        items.append((c_img, cdr.compressed_image_cdr(stamp, T.FRAME_CAMERA, jpeg, "jpeg")))
                    if mot.images:
                        mot.add_image(k + 1, jpeg)
            writer.write_many(log, items)
            pending[k] = (truth, dets)
            continue
        truth, dets = pending.pop(k)
        sel = truth.rows(o.gt_min_visibility, o.gt_max_distance)
        gt_boxes = np.round(truth.boxes[sel], 2)
        det_boxes, det_scores = np.round(dets.boxes, 2), np.round(dets.scores, 4)
        ok = (gt_boxes[:, 2] > 0) & (gt_boxes[:, 3] > 0)
        sel, gt_boxes = sel[ok], gt_boxes[ok]
        keep = (det_boxes[:, 2] > 0) & (det_boxes[:, 3] > 0)
        det_boxes, det_scores = det_boxes[keep], det_scores[keep]
        det_classes = tuple(c for c, kk in zip(dets.classes, keep) if kk)
        world = np.round(truth.world[sel], 3)
        ids = truth.ids[sel]
        writer.write_many(log, [
            (c_det, encode_detections(enc, stamp, det_boxes, det_scores, det_classes)),
            (c_gt, encode_detections(enc, stamp, gt_boxes, np.ones(len(sel)), tuple(truth.kinds[i] for i in sel),
                                     [str(i) for i in ids.tolist()], world))])
        mot.add_frame(k + 1, det_boxes, det_scores, ids, gt_boxes, world, frame_json(truth, dets.sources[keep]),
                      det_classes)
        gt_rows += len(sel)
        det_rows += len(det_scores)
        if on_frame is not None:
            on_frame(k + 1)
    return gt_rows, det_rows


def _scene_header(o: SynthOptions, cam: CameraModel, scene: Any, odom: Any) -> dict[str, Any]:
    """scene.json without its ``frames`` (streamed after it)."""
    return {
        "format": "stmot-synth-scene/1",
        "options": o.to_json(),
        "camera": {"fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy, "width": cam.width, "height": cam.height,
                   "mount_height": cam.mount_height, "pitch": cam.pitch, "mount_x": cam.mount_x,
                   "mount_y": cam.mount_y},
        "start_ns": o.start_ns, "fps": o.fps, "yaw0": scene.yaw0,
        "objects": [{"id": m.id, "class": m.kind, "length": round(m.length, 4), "width": round(m.width, 4),
                     "height": round(m.height, 4)} for m in scene.movers],
        "odom": {"stamps_ns": odom.stamps_ns.tolist(),
                 "true": [[round(v, 9) for v in row] for row in odom.true.tolist()],
                 "written": [[round(v, 9) for v in row] for row in odom.written.tolist()]},
    }
