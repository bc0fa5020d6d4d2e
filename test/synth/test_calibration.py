"""Eqs. 2-3: world positions from the *ground-truth* boxes of a clean run, computed by
world_positions_and_distances with the camera of the bag (camera_info + /tf_static) and the interpolated
odometry, match the true object positions.

Pedestrians are thin billboards: the box's foot point is their footprint centre, so the error is tiny.
A car is a 4 m box: the bottom centre of its image box lies on its near face, not its centre, so it is compared
with the point of its footprint nearest to base_link (the error against the centre is reported too: that
offset of up to half a car length is inherent to eqs. 2-3, not an error of the calibration)."""
from __future__ import annotations

import math

import numpy as np

from msg_adapters.common import header_ns
from msg_adapters.geometry import odometry_pose
from msg_adapters.vision import detection_array_rows
from stmot_ros.bags import BagReader, topics as T
from stmot_ros.core.calibration import CameraModel, EgoPose, interpolate_pose, world_positions_and_distances

from test.synth.conftest import Run

BINS = ((0, 10), (10, 20), (20, 30), (30, 50), (50, 100))


def _camera_from_bag(r: BagReader) -> CameraModel:
    (_, info), = list(r.messages(T.CAMERA_INFO))[:1]
    (_, tf), = list(r.messages(T.TF_STATIC))
    tr = tf.transforms[0].transform
    x, y, z, w = tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w
    forward_z = 1 - 2 * (x * x + y * y)  # z component (base_link) of the optical z axis
    pitch = math.asin(-forward_z)
    return CameraModel.from_k(info.k, info.width, info.height, tr.translation.z, pitch, tr.translation.x,
                              tr.translation.y)


def _errors(run: Run) -> list[tuple[str, float, float, float]]:
    """(class, true distance m, error vs reference point m, error vs footprint centre m) per gt box."""
    frames = {f["stamp_ns"]: f for f in run.scene["frames"]}
    out = []
    with BagReader(run.result.bag) as r:
        cam = _camera_from_bag(r)
        poses = [EgoPose(header_ns(m) / 1e9, *odometry_pose(m)) for _, m in r.messages(T.ODOM)]
        for _, msg in r.messages(T.GROUND_TRUTH):
            ns = header_ns(msg)
            rows = detection_array_rows(msg)
            pos, dist = world_positions_and_distances(rows.boxes, cam, interpolate_pose(poses, ns / 1e9))
            f = frames[ns]
            for i, (ident, cls) in enumerate(zip(rows.ids, rows.class_ids)):
                j = f["ids"].index(int(ident))
                if f["box"][j] != f["box_full"][j]:
                    continue  # truncated by the image border: the box's foot is not the object's
                centre = np.array(msg.detections[i].results[0].pose.pose.position.x), \
                    np.array(msg.detections[i].results[0].pose.pose.position.y)
                ref = np.array(f["near"][j] if cls == "car" else f["world"][j])
                out.append((cls, f["distance"][j], float(np.hypot(*(pos[i] - ref))),
                            float(np.hypot(pos[i, 0] - centre[0], pos[i, 1] - centre[1]))))
    return out


def test_world_positions_from_ground_truth_boxes(calib_run: Run) -> None:
    errs = _errors(calib_run)
    lines = ["", f"{'class':<11} {'distance m':>10} {'boxes':>6} {'median err %':>12} {'p90 err %':>9} "
             f"{'median vs centre %':>18}"]
    medians = {}
    for cls in ("pedestrian", "car"):
        for lo, hi in BINS:
            sel = [e for e in errs if e[0] == cls and lo <= e[1] < hi]
            if not sel:
                continue
            rel = np.array([e[2] / e[1] for e in sel]) * 100
            rel_c = np.array([e[3] / e[1] for e in sel]) * 100
            medians[cls, lo] = (len(sel), float(np.median(rel)))
            lines.append(f"{cls:<11} {f'{lo}-{hi}':>10} {len(sel):>6} {np.median(rel):>12.2f} "
                         f"{np.percentile(rel, 90):>9.2f} {np.median(rel_c):>18.2f}")
    print("\n".join(lines))
    for cls in ("pedestrian", "car"):
        near = [e[2] / e[1] for e in errs if e[0] == cls and e[1] < 30]
        assert len(near) >= 20, f"too few {cls} boxes within 30 m ({len(near)})"
        assert np.median(near) < 0.05, cls
    for (cls, lo), (n, med) in medians.items():
        if cls == "pedestrian" and lo < 30 and n >= 5:
            assert med < 1.0, (cls, lo, med)  # percent: pedestrians are placed almost exactly
