"""vision_msgs 4.x ``Detection2DArray`` <-> detection / track rows, for either flavour.

A detection or track is a ``vision_msgs/msg/Detection2D``:

* ``bbox.center.position`` = the box centre (x, y) and ``bbox.size_x`` / ``size_y`` = width / height, all in
  pixels of the image the array's header names; ``bbox.center.theta`` = 0 (axis-aligned boxes).
* ``results[0].hypothesis`` = (``class_id``, ``score``); ``results[0].pose`` is left at identity with zero
  covariance (no 3-D pose is known).
* ``id`` = the track id (or ground-truth id) as a decimal string, ``""`` for an untracked detection.
* its ``header`` is a copy of the array's header (the image's stamp and frame).

Rows on the project side are float64 (N, 4) **tlwh** boxes (x_left, y_top, w, h) in pixels.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from msg_adapters.common import header, header_ns
from msg_adapters.errors import AdapterError
from msg_adapters.factory import MessageFactory

DETECTION_ARRAY = "vision_msgs/msg/Detection2DArray"


@dataclass(frozen=True, eq=False)
class DetectionRows:
    """The content of one Detection2DArray: ``stamp_ns`` and ``frame_id`` of its header, ``boxes`` (N, 4)
    float64 tlwh pixels, ``scores`` (N,) float64 (NaN where a detection has no result), ``class_ids`` and
    ``ids`` (N strings each; ``""`` where absent)."""

    stamp_ns: int
    frame_id: str
    boxes: np.ndarray
    scores: np.ndarray
    class_ids: tuple[str, ...]
    ids: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.ids)


def check_rows(boxes_tlwh: np.ndarray | Sequence[Sequence[float]], scores: np.ndarray | Sequence[float],
               ids: Sequence[str | int] | None = None) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Validated float64 views (copies only when the input is not float64): boxes (N, 4) finite with w, h > 0;
    scores (N,) finite; ids as N strings (``""`` for all when ``ids`` is None). AdapterError names the
    first bad row. The inputs are never modified."""
    boxes = np.asarray(boxes_tlwh, dtype=np.float64)
    if boxes.size == 0:
        boxes = boxes.reshape(0, 4)
    if boxes.ndim != 2 or boxes.shape[1] != 4:
        raise AdapterError(f"boxes: expected shape (N, 4) tlwh, got {boxes.shape}")
    sc = np.asarray(scores, dtype=np.float64).reshape(-1)
    if len(sc) != len(boxes):
        raise AdapterError(f"scores: {len(sc)} values for {len(boxes)} boxes")
    # one cheap test first (a NaN or inf makes the sum non-finite), the row-by-row one only when it fails
    if len(boxes) and not (math.isfinite(float(boxes.sum()) + float(sc.sum())) and float(boxes[:, 2:].min()) > 0):
        bad = ~np.isfinite(boxes).all(axis=1) | ~np.isfinite(sc)
        if bad.any():
            i = int(np.argmax(bad))
            raise AdapterError(f"row {i}: non-finite box {boxes[i].tolist()} or score {sc[i]}")
        bad = (boxes[:, 2] <= 0) | (boxes[:, 3] <= 0)
        if bad.any():
            i = int(np.argmax(bad))
            raise AdapterError(f"row {i}: box {boxes[i].tolist()} has non-positive width or height")
    if ids is None:
        id_strs: tuple[str, ...] = ("",) * len(boxes)
    else:
        id_strs = tuple(i if isinstance(i, str) else str(int(i)) for i in ids)
        if len(id_strs) != len(boxes):
            raise AdapterError(f"ids: {len(id_strs)} ids for {len(boxes)} boxes")
    return boxes, sc, id_strs


def detection_array(f: MessageFactory, stamp_ns: int, frame_id: str,
                    boxes_tlwh: np.ndarray | Sequence[Sequence[float]], scores: np.ndarray | Sequence[float],
                    ids: Sequence[str | int] | None = None, class_id: str = "pedestrian") -> Any:
    """A Detection2DArray of N boxes (tlwh pixels) with one hypothesis ``(class_id, score)`` each and ``id``
    from ``ids`` (``""`` when None). Every header is stamped ``stamp_ns`` in ``frame_id``."""
    boxes, sc, id_strs = check_rows(boxes_tlwh, scores, ids)
    zeros36 = np.zeros(36)
    dets = []
    for (x, y, w, h), s, ident in zip(boxes.tolist(), sc.tolist(), id_strs):
        pose = f.new("geometry_msgs/msg/PoseWithCovariance",
                     pose=f.new("geometry_msgs/msg/Pose",
                                position=f.new("geometry_msgs/msg/Point", x=0.0, y=0.0, z=0.0),
                                orientation=f.new("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=0.0, w=1.0)),
                     covariance=f.float64_array(zeros36))
        result = f.new("vision_msgs/msg/ObjectHypothesisWithPose",
                       hypothesis=f.new("vision_msgs/msg/ObjectHypothesis", class_id=str(class_id), score=s),
                       pose=pose)
        bbox = f.new("vision_msgs/msg/BoundingBox2D",
                     center=f.new("vision_msgs/msg/Pose2D",
                                  position=f.new("vision_msgs/msg/Point2D", x=x + w / 2.0, y=y + h / 2.0),
                                  theta=0.0),
                     size_x=w, size_y=h)
        dets.append(f.new("vision_msgs/msg/Detection2D", header=header(f, stamp_ns, frame_id), results=[result],
                          bbox=bbox, id=ident))
    return f.new(DETECTION_ARRAY, header=header(f, stamp_ns, frame_id), detections=dets)


def detection_array_rows(msg: Any) -> DetectionRows:
    """Read a Detection2DArray (either flavour) into :class:`DetectionRows`; the message is not modified.
    Boxes are converted from centre/size to tlwh; a detection without results gets score NaN and class ``""``.
    AdapterError if a box is non-finite or not of positive size."""
    dets = list(msg.detections)
    n = len(dets)
    boxes = np.empty((n, 4))
    scores = np.full(n, np.nan)
    class_ids: list[str] = []
    ids: list[str] = []
    for i, d in enumerate(dets):
        b = d.bbox
        w, h = float(b.size_x), float(b.size_y)
        boxes[i] = (float(b.center.position.x) - w / 2.0, float(b.center.position.y) - h / 2.0, w, h)
        results = list(d.results)
        if results:
            scores[i] = float(results[0].hypothesis.score)
            class_ids.append(str(results[0].hypothesis.class_id))
        else:
            class_ids.append("")
        ids.append(str(d.id))
    bad = ~np.isfinite(boxes).all(axis=1) | (boxes[:, 2] <= 0) | (boxes[:, 3] <= 0)
    if bad.any():
        i = int(np.argmax(bad))
        raise AdapterError(f"detections[{i}]: bbox centre/size give tlwh {boxes[i].tolist()}: "
                           "needs finite values and positive size")
    return DetectionRows(header_ns(msg), str(msg.header.frame_id), boxes, scores, tuple(class_ids), tuple(ids))
