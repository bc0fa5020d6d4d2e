"""Writing a generated run: message encoding for the bag, and the MOTChallenge folder beside it.

Bag topics and layout are those of ``stmot convert`` (:mod:`stmot_ros.bags.topics`): ``/tf_static`` once,
``/odom``, ``/camera/camera_info``, ``/camera/image_raw/compressed`` (JPEG) or ``/camera/image_raw`` (bgr8),
``/detections`` and ``/ground_truth`` (``vision_msgs/Detection2DArray``; ``results[0].hypothesis.class_id`` is
``pedestrian`` or ``car`` per detection; ground truth has ``id`` = the object id, score 1 and the object's
world footprint centre (x, y m in ``odom``, z 0) in ``results[0].pose.pose.position``).

The MOTChallenge folder ``NAME_mot/`` holds ``seqinfo.ini``, ``det/det.txt`` (``frame,-1,x,y,w,h,score,-1,-1,-1``),
``gt/gt.txt`` (``frame,id,x,y,w,h,1,wx,wy,0``: MOT15's world-coordinate columns carry the footprint centre in
m), ``img1/`` (the same JPEG bytes as the bag, with ``mot_images``), ``scene.json`` (true ego poses, objects
and odometry), ``odom.csv`` (``t,x,y,yaw`` as written to /odom, t in s since frame 1: what ``stmot convert
--odom`` reads) and ``camera.yaml`` (``camera_calibration`` layout). It is written under a hidden temporary
name and renamed into place when complete.
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from msg_adapters.camera import CameraCalibration, calibration_to_yaml
from msg_adapters.cdr import Detection2DArrayEncoder
from msg_adapters.factory import RosbagsFactory
from msg_adapters.geometry import odometry
from stmot_ros.bags import topics as T
from stmot_ros.synth.errors import SynthError


def encode_odometry(f: RosbagsFactory, stamp_ns: int, pose: np.ndarray, twist: np.ndarray) -> bytes:
    x, y, yaw = (float(v) for v in pose)
    vx, vy, wz = (float(v) for v in twist)
    msg = odometry(f, stamp_ns, T.FRAME_ODOM, T.FRAME_BASE, x, y, yaw, vx, vy, wz)
    return bytes(f.store.serialize_cdr(msg, "nav_msgs/msg/Odometry"))


def encode_detections(enc: Detection2DArrayEncoder, stamp_ns: int, boxes: np.ndarray, scores: np.ndarray,
                      classes: tuple[str, ...], ids: list[str] | None = None,
                      positions: np.ndarray | None = None) -> bytes:
    """A Detection2DArray in the encoder's frame (``camera``): tlwh boxes px, scores, a class per detection,
    optional ids and world positions (x, y m) in ``results[0].pose.pose.position``."""
    places = None if positions is None else positions[:, :2].tolist()
    return enc.encode(stamp_ns, boxes, scores, ids, positions=places, class_ids=classes)


def check_targets(bag: Path, mot: Path, overwrite: bool) -> None:
    """SynthError if an output exists and may not be replaced (only our own kind of folder is replaced)."""
    from stmot_ros.bags.writer import is_bag
    for path, ours in ((bag, is_bag(bag)), (mot, (mot / "seqinfo.ini").is_file() and (mot / "scene.json").is_file())):
        if path.exists() or path.is_symlink():
            if not overwrite:
                raise SynthError(f"{path}: exists (use --overwrite to replace it)")
            if not (ours or (path.is_dir() and not path.is_symlink() and not any(path.iterdir()))):
                raise SynthError(f"{path}: exists and is not a synth output; not replacing it")


def _r(x: float, nd: int = 6) -> float:
    return round(float(x), nd)


class MotFolder:
    """The MOTChallenge folder being written (temporary until :meth:`publish`); rows and scene frames are
    streamed to their files as they come, so memory does not grow with the run."""

    def __init__(self, target: Path, images: bool, scene_header: dict[str, Any]) -> None:
        self.target = target
        target.parent.mkdir(parents=True, exist_ok=True)
        self._holder = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
        self.tmp = self._holder / target.name
        self.tmp.mkdir()
        self.images = images
        for sub in ("det", "gt") + (("img1",) if images else ()):
            (self.tmp / sub).mkdir()
        self._det = (self.tmp / "det" / "det.txt").open("w", encoding="utf-8")
        self._classes = (self.tmp / "det" / "classes.txt").open("w", encoding="utf-8")
        self._gt = (self.tmp / "gt" / "gt.txt").open("w", encoding="utf-8")
        self._scene = (self.tmp / "scene.json").open("w", encoding="utf-8")
        head = json.dumps(scene_header, separators=(",", ":"), allow_nan=False)
        self._scene.write(head[:-1] + (',"frames":[' if len(scene_header) else '"frames":['))
        self._frames = 0

    def add_image(self, frame: int, jpeg: bytes) -> None:
        (self.tmp / "img1" / f"{frame:06d}.jpg").write_bytes(jpeg)

    def add_frame(self, frame: int, det_boxes: np.ndarray, det_scores: np.ndarray, gt_ids: np.ndarray,
                  gt_boxes: np.ndarray, gt_world: np.ndarray, scene_frame: dict[str, Any],
                  det_classes: tuple[str, ...]) -> None:
        """Rows of one frame (boxes already rounded to 0.01 px, scores to 1e-4: what the bag carries), the
        class id of each detection (``det/classes.txt``, a line per ``det.txt`` row) and its scene.json entry."""
        self._classes.write("".join(f"{c}\n" for c in det_classes))
        self._det.write("".join(f"{frame},-1,{x:.2f},{y:.2f},{w:.2f},{h:.2f},{s:.4f},-1,-1,-1\n"
                                for (x, y, w, h), s in zip(det_boxes.tolist(), det_scores.tolist())))
        self._gt.write("".join(f"{frame},{j},{x:.2f},{y:.2f},{w:.2f},{h:.2f},1,{wx:.3f},{wy:.3f},0\n"
                               for j, (x, y, w, h), (wx, wy) in zip(gt_ids.tolist(), gt_boxes.tolist(),
                                                                    gt_world.tolist())))
        self._scene.write(("," if self._frames else "") + json.dumps(scene_frame, separators=(",", ":"),
                                                                     allow_nan=False))
        self._frames += 1

    def finish(self, name: str, fps: float, frames: int, width: int, height: int, odom_rows: np.ndarray,
               calib: CameraCalibration) -> None:
        d = self.tmp
        self._scene.write("]}\n")
        for fh in (self._det, self._classes, self._gt, self._scene):
            fh.close()
        (d / "seqinfo.ini").write_text(
            f"[Sequence]\nname={name}\nimDir=img1\nframeRate={fps:g}\nseqLength={frames}\nimWidth={width}\n"
            f"imHeight={height}\nimExt=.jpg\n", encoding="utf-8")
        (d / "odom.csv").write_text("t,x,y,yaw\n" + "".join(
            f"{t:.9f},{x:.6f},{y:.6f},{yaw:.9f}\n" for t, x, y, yaw in odom_rows.tolist()), encoding="utf-8")
        (d / "camera.yaml").write_text(yaml.safe_dump(calibration_to_yaml(calib), sort_keys=False), encoding="utf-8")

    def publish(self, overwrite: bool) -> None:
        t = self.target
        if t.exists() or t.is_symlink():
            if not overwrite:
                raise SynthError(f"{t}: appeared while generating; not replacing it")
            old = t.parent / f".{t.name}.old-{os.getpid()}"
            os.rename(t, old)
            os.rename(self.tmp, t)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(self.tmp, t)
        self._holder.rmdir()

    def abort(self) -> None:
        for fh in (self._det, self._classes, self._gt, self._scene):
            fh.close()
        shutil.rmtree(self._holder, ignore_errors=True)


def frame_json(truth: Any, det_sources: np.ndarray) -> dict[str, Any]:
    """scene.json entry of one frame (see :mod:`stmot_ros.synth.generator`)."""
    def box(b: np.ndarray) -> list[float] | None:
        return None if not np.isfinite(b[0]) else [_r(v, 3) for v in b]

    return {
        "frame": truth.frame, "stamp_ns": truth.stamp_ns, "t": _r(truth.t, 9),
        "ego": [_r(v, 9) for v in truth.ego], "speed": _r(truth.speed), "yaw_rate": _r(truth.yaw_rate),
        "ids": truth.ids.tolist(), "classes": list(truth.kinds),
        "world": [[_r(x), _r(y)] for x, y in truth.world.tolist()],
        "near": [[_r(x), _r(y)] for x, y in truth.near.tolist()],
        "distance": [_r(d, 4) for d in truth.distance.tolist()],
        "box": [box(b) for b in truth.boxes], "box_full": [box(b) for b in truth.boxes_full],
        "visibility": [_r(v, 4) for v in truth.visibility.tolist()],
        "det_sources": det_sources.tolist(),
    }
