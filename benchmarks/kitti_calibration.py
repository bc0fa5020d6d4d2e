"""Eqs. 2-3 measured against real 3D ground truth (KITTI) and beside the synthetic scene's.

    .venv/bin/python benchmarks/kitti_calibration.py [--kitti DIR] [--sequences 0000 ...] [--preset default]
        [--synth-seconds 60] [--synth-seed 0] [--no-synth] [--no-tracks] [--json OUT] [--markdown OUT]

Three levels, each on KITTI (every sequence of ``--kitti``, default ``$STMOT_KITTI`` or ``../shared/kitti``)
and on a generated synthetic drive (``stmot synth``'s ``default`` preset without images, in a temporary folder):

* ``label``: every labelled Car, Pedestrian and Cyclist placed from its ground-truth 2D box: the calibration
  alone (camera_info, mount height and pitch, the ego pose);
* ``detection``: every detection matched to a label of its class by IoU >= 0.5 (Hungarian, per frame): what the
  tracker is given;
* ``track``: every reported track box matched to a label by IoU >= 0.5, with the world position the tracker
  publishes on ``/tracks`` (``TrackOutput.world_xy``: the position of the track's last associated detection)
  while the ego pose moves. Per track: the median error, the jitter (standard deviation of the error vector
  over the track's matched frames) and the step (RMS change of the error vector between successive ones).

Truth: KITTI's ``x, z`` (bottom centre of the 3D box) moved from the rectified reference camera to camera 2
(``inv(K) @ P2[:, 3]``, 6 cm) and turned to base_link (x = z, y = -x; the base is under camera 2); the synthetic
scene's footprint centres. Both are compared in base_link of the frame, so the error is the calibration's.
Errors: the distance error ``|d_est - d_true|`` (m) and relative to ``d_true``; the lateral error is the
component of the position error across the line of sight (m). A box whose foot is at or above the horizon has
no ground point: distance inf (counted in ``no gnd``, an infinite error in the medians). The safe-distance
decision at R m is "d <= R": precision and recall of the estimate's decision against the truth's.
States: ``cut at bottom`` (the box ends within 1 px of the image bottom), else ``truncated`` (KITTI's
truncated > 0; synthetic: the box is clipped by the image), else ``occluded`` (KITTI's occluded > 0; synthetic:
visibility < 0.95), else ``clean``.

Methods (:data:`METHODS`): ``foot`` is eqs. 2-3, what the tracker does; ``height`` places a box by its height
and the class's known height; ``+ footprint`` moves the point from the footprint's near side to its centre;
``size prior`` is both (:mod:`stmot_ros.core.ground_position`, priors :data:`KITTI_SIZE_PRIORS`, measured from
these labels), all through ``world_positions_and_distances(..., heights_m=, footprints_m=)``. For tracks, each
method is applied to the detection box each track was last associated with (``Track.last_box``): what
``/tracks`` would carry if the tracker called it (checked: one method, today ``foot``, reproduces
``world_xy`` exactly); the safe-distance circle and ego motion inside the tracker stay as the tracker has them.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from dataclasses import asdict, dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, Callable, Iterable  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import linear_sum_assignment  # noqa: E402
from tabulate import tabulate  # noqa: E402

_REPO = str(Path(__file__).resolve().parents[1])
if _REPO not in sys.path:  # run as a script: the repo root, for stmot_ros without an install
    sys.path.insert(0, _REPO)

from stmot_ros.core.calibration import (CameraModel, EgoPose, interpolate_pose,  # noqa: E402
                                        world_positions_and_distances)
from stmot_ros.core.config import preset  # noqa: E402
from stmot_ros.core.detection import Detections, iou_matrix  # noqa: E402
from stmot_ros.core.ground_position import KITTI_SIZE_PRIORS, cut_at_bottom  # noqa: E402
from stmot_ros.core.tracker import FrameInput, Tracker  # noqa: E402
from benchmarks.outputs import exit_code, write_outputs  # noqa: E402
from stmot_ros.errors import StmotError  # noqa: E402

BANDS: tuple[tuple[float, float], ...] = ((0.0, 10.0), (10.0, 20.0), (20.0, 40.0), (40.0, np.inf))
SAFE_DISTANCES = (20.0, 30.0, 50.0)
METHODS: dict[str, tuple[bool, bool]] = {  # name -> (use the class height, use the class footprint)
    "foot": (False, False), "foot + footprint": (False, True), "height": (True, False), "size prior": (True, True)}
MAIN_METHODS = ("foot", "size prior")
STATES = ("clean", "occluded", "truncated", "cut at bottom")
CLASS_ORDER = ("car", "pedestrian", "cyclist")
LEVELS = ("label", "detection", "track")
LABEL_CLASSES = {"Car": "car", "Pedestrian": "pedestrian", "Cyclist": "cyclist"}
MATCH_IOU = 0.5


# ---------------------------------------------------------------------------------------------- metrics

def band_names() -> list[str]:
    return [f"{lo:g}-{hi:g}" if np.isfinite(hi) else f"{lo:g}+" for lo, hi in BANDS]


def band_index(d_true: np.ndarray) -> np.ndarray:
    """Index into :data:`BANDS` of each true distance (m): lo <= d < hi."""
    edges = np.array([lo for lo, _ in BANDS[1:]])
    return np.searchsorted(edges, np.asarray(d_true, dtype=np.float64), side="right")


def position_errors(est: np.ndarray, true: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(d_true, d_est, lateral) of estimated and true base_link points (N, 2), m, seen from the origin.

    ``lateral`` is the error's component across the line of sight to the true point (left positive). A
    non-finite estimate has d_est = inf and lateral = inf.
    """
    est, true = np.asarray(est, dtype=np.float64).reshape(-1, 2), np.asarray(true, dtype=np.float64).reshape(-1, 2)
    d_true = np.hypot(true[:, 0], true[:, 1])
    ok = np.isfinite(est).all(axis=1)
    d_est = np.where(ok, np.hypot(est[:, 0], est[:, 1]), np.inf)
    e = np.where(ok[:, None], est - true, 0.0)
    lateral = (true[:, 0] * e[:, 1] - true[:, 1] * e[:, 0]) / np.where(d_true > 0, d_true, 1.0)
    return d_true, d_est, np.where(ok, lateral, np.inf)


@dataclass(frozen=True)
class ErrorSummary:
    """Medians over ``n`` objects: absolute distance error (m), relative distance error, |lateral| error (m);
    ``no_ground`` the fraction of estimates without a ground point."""

    n: int
    abs_m: float
    rel: float
    lateral_m: float
    no_ground: float


def summarise(d_true: np.ndarray, d_est: np.ndarray, lateral: np.ndarray) -> ErrorSummary:
    d_true, d_est = np.asarray(d_true, dtype=np.float64), np.asarray(d_est, dtype=np.float64)
    if not len(d_true):
        return ErrorSummary(0, np.nan, np.nan, np.nan, np.nan)
    err = np.abs(d_est - d_true)
    return ErrorSummary(len(d_true), float(np.median(err)), float(np.median(err / d_true)),
                        float(np.median(np.abs(lateral))), float(np.mean(~np.isfinite(d_est))))


def precision_recall(d_est: np.ndarray, d_true: np.ndarray, safe_distance: float) -> tuple[float, float]:
    """(precision, recall) of the decision "within ``safe_distance``" (d <= R) taken on ``d_est`` against the
    same decision on ``d_true``; NaN when nothing is predicted (precision) or nothing is inside (recall)."""
    pred = np.asarray(d_est) <= safe_distance
    real = np.asarray(d_true) <= safe_distance
    tp = int((pred & real).sum())
    return (tp / int(pred.sum()) if pred.any() else np.nan, tp / int(real.sum()) if real.any() else np.nan)


def track_stats(track_keys: np.ndarray, error_xy: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per distinct key (a track), keys sorted: (frames, median |error| m, jitter m, step m).

    Rows are a track's matched frames in time order; non-finite rows are skipped. Jitter =
    sqrt(var(e_x) + var(e_y)) (population variance; 0 for one frame); step = RMS of |e_k - e_(k-1)| over
    successive rows (NaN for one frame).
    """
    keys, e = np.asarray(track_keys), np.asarray(error_xy, dtype=np.float64).reshape(-1, 2)
    ok = np.isfinite(e).all(axis=1)
    keys, e = keys[ok], e[ok]
    out = []
    for k in np.unique(keys):
        ek = e[keys == k]
        steps = np.diff(ek, axis=0)
        out.append((len(ek), float(np.median(np.hypot(ek[:, 0], ek[:, 1]))), float(np.sqrt(ek.var(axis=0).sum())),
                    float(np.sqrt((steps ** 2).sum(axis=1).mean())) if len(steps) else np.nan))
    arr = np.array(out, dtype=np.float64).reshape(-1, 4)
    return arr[:, 0].astype(np.int64), arr[:, 1], arr[:, 2], arr[:, 3]


# ---------------------------------------------------------------------------------------------- samples

@dataclass
class Samples:
    """One row per (object, frame) of one data set and level: class, state (:data:`STATES`), the true
    base_link point (m), every method's estimate (base_link, m), a track key ("" outside the track level) and
    the sequence."""

    cls: np.ndarray
    state: np.ndarray
    true: np.ndarray
    est: dict[str, np.ndarray]
    track: np.ndarray
    seq: np.ndarray

    @property
    def clean(self) -> np.ndarray:
        return self.state == "clean"

    def select(self, m: np.ndarray) -> Samples:
        return Samples(self.cls[m], self.state[m], self.true[m], {k: v[m] for k, v in self.est.items()},
                       self.track[m], self.seq[m])

    @staticmethod
    def concat(parts: list[Samples], seq: str | None = None) -> Samples:
        """The rows of ``parts`` in order; ``seq`` names their sequence (else each part keeps its own)."""
        if not parts:
            return Samples(np.zeros(0, "<U10"), np.zeros(0, "<U14"), np.zeros((0, 2)),
                           {m: np.zeros((0, 2)) for m in METHODS}, np.zeros(0, "<U24"), np.zeros(0, "<U16"))
        track = np.concatenate([p.track for p in parts])
        return Samples(np.concatenate([p.cls for p in parts]), np.concatenate([p.state for p in parts]),
                       np.concatenate([p.true for p in parts]),
                       {m: np.concatenate([p.est[m] for p in parts]) for m in parts[0].est}, track,
                       np.full(len(track), seq, dtype="<U16") if seq is not None
                       else np.concatenate([p.seq for p in parts]))


def states(cut: np.ndarray, truncated: np.ndarray, occluded: np.ndarray) -> np.ndarray:
    """The state of each object (the first that holds of cut at bottom, truncated, occluded; else clean)."""
    return np.where(cut, "cut at bottom", np.where(truncated, "truncated", np.where(occluded, "occluded", "clean")))


def to_base(points_odom: np.ndarray, pose: EgoPose) -> np.ndarray:
    """Odom-frame points (N, 2) -> base_link of ``pose``."""
    d = np.asarray(points_odom, dtype=np.float64).reshape(-1, 2) - (pose.x, pose.y)
    c, s = np.cos(pose.yaw), np.sin(pose.yaw)
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


def estimates(boxes: np.ndarray, classes: Iterable[str], cam: CameraModel, pose: EgoPose) -> dict[str, np.ndarray]:
    """Odom-frame points (N, 2) of tlwh boxes by each method of :data:`METHODS` (classes without a prior: foot)."""
    prior = [KITTI_SIZE_PRIORS.get(str(c)) for c in classes]
    heights = np.array([p.height if p else np.nan for p in prior])
    footprints = np.array([(p.length, p.width) if p else (np.nan, np.nan) for p in prior]).reshape(-1, 2)
    return {name: world_positions_and_distances(boxes, cam, pose, heights_m=heights if h else None,
                                                footprints_m=footprints if f else None)[0]
            for name, (h, f) in METHODS.items()}


def match(a_boxes: np.ndarray, b_boxes: np.ndarray, min_iou: float = MATCH_IOU) -> list[tuple[int, int]]:
    """Hungarian one-to-one pairs (i, j) of boxes with IoU >= ``min_iou``."""
    if not len(a_boxes) or not len(b_boxes):
        return []
    iou = iou_matrix(a_boxes, b_boxes)
    rows, cols = linear_sum_assignment(-iou)
    return [(int(i), int(j)) for i, j in zip(rows, cols) if iou[i, j] >= min_iou]


@dataclass(frozen=True)
class Truth:
    """Ground truth of one frame: tlwh boxes (N, 4), classes, states, base_link points (N, 2) m."""

    boxes: np.ndarray
    cls: np.ndarray
    state: np.ndarray
    true: np.ndarray

    def subset(self, idx: np.ndarray) -> Truth:
        return Truth(self.boxes[idx], self.cls[idx], self.state[idx], self.true[idx])

    def rows(self, idx: list[int], est_odom: dict[str, np.ndarray], pose: EgoPose,
             track: Iterable[str] | None = None) -> Samples:
        """Samples of objects ``idx`` with odom-frame estimates (turned to base_link of ``pose``)."""
        ix = np.asarray(idx, dtype=np.int64)
        keys = np.array(list(track) if track is not None else [""] * len(ix), dtype="<U24")
        return Samples(self.cls[ix], self.state[ix], self.true[ix],
                       {m: to_base(v, pose) for m, v in est_odom.items()}, keys, np.full(len(ix), "", dtype="<U16"))


class TrackLevel:
    """One tracker over a stream; gathers the reported tracks matched to the truth, with the published
    ``world_xy`` and every method's position of the track's last associated detection box."""

    def __init__(self, cfg: Any, name: str) -> None:
        self.tracker, self.name = Tracker(cfg), name
        self.positions: dict[int, dict[str, np.ndarray]] = {}
        self.parts: list[Samples] = []
        self.reproduces = set(METHODS)  # the methods whose position equals the tracker's world_xy so far

    def step(self, dets: Detections, det_classes: np.ndarray, cam: CameraModel, pose: EgoPose,
             truth: Truth) -> None:
        outputs = self.tracker.step(FrameInput(dets, None, cam, pose))
        fresh = [t for t in self.tracker.live_tracks() if t.misses == 0 and t.world_xy is not None]
        if fresh:
            boxes = np.stack([t.last_box for t in fresh])
            est = estimates(boxes, [_class_of(b, dets.boxes, det_classes) for b in boxes], cam, pose)
            for k, t in enumerate(fresh):
                self.reproduces -= {m for m, v in est.items() if not np.abs(v[k] - t.world_xy).max() <= 1e-9}
                self.positions[t.track_id] = {m: v[k] for m, v in est.items()}
        out = [o for o in outputs if o.world_xy is not None]
        pairs = match(np.array([o.box for o in out]).reshape(-1, 4), truth.boxes)
        if pairs:
            est = {m: np.stack([self.positions[out[i].track_id][m] for i, _ in pairs]) for m in METHODS}
            self.parts.append(truth.rows([j for _, j in pairs], est, pose,
                                         [f"{self.name}:{out[i].track_id}" for i, _ in pairs]))

    def finish(self) -> list[Samples]:
        """The matched rows; RuntimeError when no method reproduces the tracker's ``world_xy`` (then the
        emulation of the methods on tracks does not hold)."""
        if not self.reproduces:
            raise RuntimeError(f"{self.name}: no method of {', '.join(METHODS)} applied to a track's last box "
                               "gives the tracker's world_xy; the emulation of the methods on tracks does not hold")
        return self.parts


def _class_of(box: np.ndarray, boxes: np.ndarray, classes: np.ndarray) -> str:
    hit = np.flatnonzero((boxes == box).all(axis=1))
    return str(classes[hit[0]]) if len(hit) else ""


def _medians(sizes: dict[str, list[tuple[float, float, float]]]) -> dict[str, dict[str, float]]:
    return {c: dict(zip(("n", "height", "length", "width"), [len(v), *np.median(np.array(v), axis=0).tolist()]))
            for c, v in sizes.items() if v}


# ---------------------------------------------------------------------------------------------- KITTI

def kitti_samples(root: Path, sequences: list[str] | None, cfg: Any, levels: Iterable[str],
                  log: Callable[[str], None]) -> tuple[dict[str, Samples], dict[str, dict[str, float]]]:
    """The KITTI ``levels`` (of :data:`LEVELS`), and the medians of the labels' sizes per class."""
    from stmot_ros.kitti.dataset import KITTI_CLASSES, find_kitti_sequences
    from stmot_ros.kitti.tracking import kitti_camera, kitti_ego_poses
    levels = set(levels)
    out: dict[str, list[Samples]] = {lv: [] for lv in LEVELS}
    sizes: dict[str, list[tuple[float, float, float]]] = {c: [] for c in CLASS_ORDER}
    for seq in find_kitti_sequences(root, sequences):
        part: dict[str, list[Samples]] = {lv: [] for lv in LEVELS}
        log(f"KITTI {seq.name}: {seq.num_frames} frames")
        cam, poses, lab = kitti_camera(seq), kitti_ego_poses(seq), seq.labels
        if poses is None or lab is None or seq.detections is None:
            raise StmotError(f"KITTI sequence {seq.name} of {root}: needs poses/, label_02/ and det/")
        shift = np.linalg.solve(seq.intrinsics, seq.p2[:, 3])  # reference camera -> camera 2 (m)
        lab = lab.select(np.isin(lab.types, list(LABEL_CLASSES)))
        loc = lab.locations + shift
        cls_all = np.array([LABEL_CLASSES[t] for t in lab.types], dtype="<U10")
        for c, (h, w, ln) in zip(cls_all.tolist(), lab.dimensions.tolist()):
            sizes[c].append((h, ln, w))
        state_all = states(cut_at_bottom(lab.boxes, cam), lab.truncated > 0, lab.occluded > 0)
        trackers = {c: TrackLevel(cfg, f"{seq.name}:{c}") for c in KITTI_CLASSES} if "track" in levels else {}
        for k in seq.frames():
            rows = np.flatnonzero(lab.frames == k)
            pose = poses[k]
            truth = Truth(lab.boxes[rows], cls_all[rows], state_all[rows],
                          np.stack([loc[rows, 2], -loc[rows, 0]], axis=1))
            if "label" in levels:
                part["label"].append(truth.rows(list(range(len(rows))), estimates(truth.boxes, truth.cls, cam, pose),
                                                pose))
            for c in KITTI_CLASSES:
                mine = np.flatnonzero(truth.cls == c)
                d = seq.detections[k].of_class(c)
                pairs = match(d.boxes, truth.boxes[mine]) if "detection" in levels else []
                if pairs:
                    est = estimates(d.boxes[[i for i, _ in pairs]], [c] * len(pairs), cam, pose)
                    part["detection"].append(truth.rows([int(mine[j]) for _, j in pairs], est, pose))
                if c in trackers:
                    trackers[c].step(d, np.full(len(d.scores), c), cam, pose, truth.subset(mine))
        for tr in trackers.values():
            part["track"].extend(tr.finish())
        for lv, parts in part.items():
            if parts:
                out[lv].append(Samples.concat(parts, seq.name))
    return {k: Samples.concat(v) for k, v in out.items() if v}, _medians(sizes)


# ---------------------------------------------------------------------------------------------- synthetic

def synth_samples(seconds: float, seed: int, cfg: Any, levels: Iterable[str], log: Callable[[str], None]
                  ) -> tuple[dict[str, Samples], dict[str, dict[str, float]]]:
    """The synthetic drive's ``levels`` (of :data:`LEVELS`), and the medians of its objects' sizes per class."""
    from stmot_ros.mot15 import read_mot_file
    from stmot_ros.synth import generate, preset as synth_preset
    with tempfile.TemporaryDirectory(prefix="stmot-calib-") as tmp:
        log(f"synthetic drive: {seconds:g} s, seed {seed}")
        res = generate(synth_preset("default", duration=seconds, seed=seed, images=False), Path(tmp) / "drive")
        scene = json.loads((res.mot_dir / "scene.json").read_text(encoding="utf-8"))
        det = read_mot_file(res.mot_dir / "det" / "det.txt", "det")
    c = scene["camera"]
    cam = CameraModel(c["fx"], c["fy"], c["cx"], c["cy"], c["width"], c["height"], c["mount_height"], c["pitch"],
                      c["mount_x"], c["mount_y"])
    kind = {o["id"]: o["class"] for o in scene["objects"]}
    sizes = {k: [(o["height"], o["length"], o["width"]) for o in scene["objects"] if o["class"] == k]
             for k in CLASS_ORDER}
    odom_t = (np.array(scene["odom"]["stamps_ns"], dtype=np.int64) - scene["start_ns"]) / 1e9
    odom = [EgoPose(float(t), *map(float, p)) for t, p in zip(odom_t, scene["odom"]["written"])]
    levels = set(levels)
    out: dict[str, list[Samples]] = {lv: [] for lv in LEVELS}
    level = TrackLevel(cfg, "synth") if "track" in levels else None
    for f in scene["frames"]:
        ok = [i for i, b in enumerate(f["box"]) if b is not None]
        boxes = np.array([f["box"][i] for i in ok], dtype=np.float64).reshape(-1, 4)
        full = np.array([f["box_full"][i] for i in ok], dtype=np.float64).reshape(-1, 4)
        vis = np.array([f["visibility"][i] for i in ok], dtype=np.float64)
        true_pose = EgoPose(float(f["t"]), *map(float, f["ego"]))
        truth = Truth(boxes, np.array([f["classes"][i] for i in ok], dtype="<U10"),
                      states(cut_at_bottom(boxes, cam), np.abs(boxes - full).max(axis=1) > 1e-3, vis < 0.95),
                      to_base(np.array([f["world"][i] for i in ok]).reshape(-1, 2), true_pose))
        if "label" in levels:
            out["label"].append(truth.rows(list(range(len(ok))), estimates(boxes, truth.cls, cam, true_pose),
                                           true_pose))
        rows = det[det[:, 0] == f["frame"]]
        d_boxes = rows[:, 2:6]
        d_cls = np.array([kind.get(s, "") for s in f["det_sources"]], dtype="<U10")
        pairs = [(i, j) for i, j in match(d_boxes, boxes) if d_cls[i] == truth.cls[j]] if "detection" in levels else []
        if pairs:
            est = estimates(d_boxes[[i for i, _ in pairs]], d_cls[[i for i, _ in pairs]], cam, true_pose)
            out["detection"].append(truth.rows([j for _, j in pairs], est, true_pose))
        if level is not None:
            pose = interpolate_pose(odom, float(f["t"]))  # the tracker sees the written odometry, as the node
            level.step(Detections(d_boxes, rows[:, 6]), d_cls, cam, pose, truth)
    if level is not None:
        out["track"] = level.finish()
    return {k: Samples.concat(v, "synth") for k, v in out.items() if v}, _medians(sizes)


# ---------------------------------------------------------------------------------------------- summaries

def _classes(s: Samples) -> list[str]:
    present = set(s.cls.tolist())
    return [c for c in CLASS_ORDER if c in present] + sorted(present - set(CLASS_ORDER)) + ["all"]


def _in_class(s: Samples, cls: str) -> np.ndarray:
    return np.ones(len(s.cls), bool) if cls == "all" else s.cls == cls


def error_rows(s: Samples, method: str) -> dict[str, dict[str, float]]:
    """"class|band" (class or "all", band name or "all") -> the :class:`ErrorSummary` of ``method``."""
    d_true, d_est, lat = position_errors(s.est[method], s.true)
    band = band_index(d_true)
    rows = {}
    for cls in _classes(s):
        in_cls = _in_class(s, cls)
        for b, name in [*enumerate(band_names()), (None, "all")]:
            m = in_cls & (True if b is None else band == b)
            if m.any():
                rows[f"{cls}|{name}"] = asdict(summarise(d_true[m], d_est[m], lat[m]))
    return rows


def decision_rows(s: Samples, method: str) -> dict[str, dict[str, float]]:
    """Class or "all" -> {"n", "P@R", "R@R" for R in :data:`SAFE_DISTANCES`}."""
    d_true, d_est, _ = position_errors(s.est[method], s.true)
    rows = {}
    for cls in _classes(s):
        m = _in_class(s, cls)
        row: dict[str, float] = {"n": int(m.sum())}
        for r in SAFE_DISTANCES:
            row[f"P@{r:g}"], row[f"R@{r:g}"] = precision_recall(d_est[m], d_true[m], r)
        rows[cls] = row
    return rows


def state_rows(s: Samples) -> dict[str, dict[str, float]]:
    """"class|state" -> n and every method's median relative distance error."""
    rows = {}
    errs = {m: position_errors(s.est[m], s.true) for m in METHODS}
    for cls in _classes(s):
        for st in STATES:
            sel = _in_class(s, cls) & (s.state == st)
            if sel.any():
                rows[f"{cls}|{st}"] = {"n": int(sel.sum()), **{m: summarise(*(x[sel] for x in e)).rel
                                                               for m, e in errs.items()}}
    return rows


def goal_row(s: Samples, method: str) -> dict[str, float]:
    """The issue's goal: median relative error of clean (untruncated, unoccluded) cars within 40 m, and the
    30 m decision over every object of the level."""
    d_true, d_est, lat = position_errors(s.est[method], s.true)
    m = (s.cls == "car") & s.clean & (d_true < 40.0)
    p, r = precision_recall(d_est, d_true, 30.0)
    return {"clean cars < 40 m": int(m.sum()), "median rel": summarise(d_true[m], d_est[m], lat[m]).rel,
            "P@30": p, "R@30": r}


def track_rows(s: Samples, method: str) -> dict[str, dict[str, float]]:
    """Class or "all" -> tracks, matched frames, medians over tracks of their median error, and over tracks
    of >= 5 matched frames of their jitter and step, and the 90th percentile of the jitter."""
    rows = {}
    for cls in _classes(s):
        m = _in_class(s, cls)
        n, med, jit, step = track_stats(s.track[m], s.est[method][m] - s.true[m])
        long = n >= 5
        rows[cls] = {"tracks": len(n), "frames": int(n.sum()),
                     "error m": float(np.median(med)) if len(med) else np.nan,
                     "jitter m": float(np.median(jit[long])) if long.any() else np.nan,
                     "p90 jitter m": float(np.percentile(jit[long], 90)) if long.any() else np.nan,
                     "step m": float(np.median(step[long])) if long.any() else np.nan}
    return rows


def report(results: dict[str, dict[str, Samples]], sizes: dict[str, dict[str, dict[str, float]]]) -> dict[str, Any]:
    """Every summary as plain data: ``levels[level][method][data]`` = {"errors", "clean", "decisions", "goal"
    [, "tracks"]}, ``states[level][data]``, ``sequences[level][seq][method]`` (KITTI's goal rows per
    sequence), ``sizes[data]`` and the priors used."""
    rep: dict[str, Any] = {"priors": {c: asdict(p) for c, p in KITTI_SIZE_PRIORS.items()}, "sizes": sizes,
                           "levels": {}, "states": {}}
    for data, levels in results.items():
        for level, s in levels.items():
            for method in METHODS:
                r = {"errors": error_rows(s, method), "clean": error_rows(s.select(s.clean), method),
                     "decisions": decision_rows(s, method), "goal": goal_row(s, method)}
                if level == "track":
                    r["tracks"] = track_rows(s, method)
                rep["levels"].setdefault(level, {}).setdefault(method, {})[data] = r
            rep["states"].setdefault(level, {})[data] = state_rows(s)
            if data == "kitti":
                rep.setdefault("sequences", {})[level] = {
                    seq: {m: goal_row(s.select(s.seq == seq), m) for m in MAIN_METHODS}
                    for seq in dict.fromkeys(s.seq.tolist())}
    return rep


# ---------------------------------------------------------------------------------------------- tables

_SHORT = {"abs_m": "abs m", "lateral_m": "lat m", "no_ground": "no gnd", "p90 jitter m": "p90 jit m",
          "foot + footprint": "foot+fp", "size prior": "size"}


def _side_by_side(per_data: dict[str, dict[str, Any]], cols: Iterable[str]) -> tuple[list[str], list[list[Any]]]:
    """Rows keyed "class|x" or "class" of several data sets, their ``cols`` side by side."""
    cols = list(cols)
    seen = {k for r in per_data.values() for k in r}
    two = "|" in next(iter(seen))
    seconds = list(dict.fromkeys(k.split("|")[1] for r in per_data.values() for k in r)) if two else []
    order = {b: i for i, b in enumerate([*band_names(), *STATES, "all"])}
    seconds.sort(key=lambda b: order.get(b, -1))
    classes = [*CLASS_ORDER, *sorted({k.split("|")[0] for k in seen} - {*CLASS_ORDER, "all"}), "all"]
    keys = [k for c in classes for k in ([f"{c}|{b}" for b in seconds] if two else [c]) if k in seen]
    headers = [*(["class", ""] if two else ["class"]), *(f"{d} {_SHORT.get(c, c)}" for d in per_data for c in cols)]
    rows = []
    for k in keys:
        row: list[Any] = k.split("|")
        for r in per_data.values():
            v = r.get(k)
            row += [v[c] if v else "" for c in cols]
        rows.append(row)
    return headers, rows


def tables(rep: dict[str, Any], fmt: str) -> str:
    """The report as text tables (tabulate ``fmt``), KITTI and the synthetic drive side by side."""
    def table(title: str, headers: list[str], rows: list[list[Any]]) -> None:
        parts.extend([f"\n{title}\n", tabulate(rows, headers, tablefmt=fmt, floatfmt=".3f")])

    parts: list[str] = []
    table("Class sizes: the priors used (m) and the medians of each data set's objects",
          ["class", "prior h", "prior l", "prior w",
           *(f"{d} {c}" for d in rep["sizes"] for c in ("n", "h", "l", "w"))],
          [[c, p["height"], p["length"], p["width"],
            *(v for d in rep["sizes"] for v in (lambda q: [q.get("n", ""), q.get("height", ""), q.get("length", ""),
                                                             q.get("width", "")])(rep["sizes"][d].get(c, {})))]
           for c, p in rep["priors"].items()])
    err_cols = ("n", "abs_m", "rel", "lateral_m", "no_ground")
    for level, methods in rep["levels"].items():
        for method in MAIN_METHODS:
            per_data = methods[method]
            for part, what in (("errors", "all objects"), ("clean", "untruncated, unoccluded objects")):
                table(f"{level} / {method}: distance error (median abs m, relative), lateral error (m); {what}",
                      *_side_by_side({d: r[part] for d, r in per_data.items()}, err_cols))
            dec = {d: r["decisions"] for d, r in per_data.items()}
            table(f"{level} / {method}: safe-distance decision, precision P and recall R at R m",
                  *_side_by_side(dec, next(iter(next(iter(dec.values())).values()))))
            if all("tracks" in r for r in per_data.values()):
                tr = {d: r["tracks"] for d, r in per_data.items()}
                table(f"{level} / {method}: per track (medians over tracks)",
                      *_side_by_side(tr, next(iter(next(iter(tr.values())).values()))))
        table(f"{level}: median relative distance error by object state and method",
              *_side_by_side(rep["states"][level], ["n", *METHODS]))
    for level, per_seq in rep.get("sequences", {}).items():
        table(f"{level}: the goal per KITTI sequence (clean cars < 40 m: median relative error; all objects: "
              "P and R at 30 m), foot | size prior",
              ["sequence", "clean cars", "median rel", "P@30", "R@30", "median rel", "P@30", "R@30"],
              [[seq, g["foot"]["clean cars < 40 m"], *(v for m in MAIN_METHODS for k, v in g[m].items()
                                                       if k != "clean cars < 40 m")]
               for seq, g in per_seq.items()])
    table("Goal: median relative error of clean cars within 40 m below 0.10; P and R at 30 m at least 0.9",
          ["level", "method", "data", "clean cars < 40 m", "median rel", "P@30", "R@30"],
          [[level, method, data, *r["goal"].values()] for level, methods in rep["levels"].items()
           for method, per_data in methods.items() for data, r in per_data.items()])
    return "\n".join(parts) + "\n"


def _finite(x: Any) -> Any:
    """``x`` with every non-finite float replaced by None (strict JSON)."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--kitti", type=Path, default=Path(os.environ.get("STMOT_KITTI") or
                                                       Path(_REPO).parent / "shared" / "kitti"),
                    help="KITTI tracking folder (default: $STMOT_KITTI, else ../shared/kitti)")
    ap.add_argument("--sequences", nargs="+", default=None)
    ap.add_argument("--preset", default="default", help="tracker preset of the track level on KITTI")
    ap.add_argument("--synth-preset", default="vehicle", help="tracker preset on the synthetic drive (the demo's)")
    ap.add_argument("--synth-seconds", type=float, default=60.0)
    ap.add_argument("--synth-seed", type=int, default=0)
    ap.add_argument("--no-synth", action="store_true")
    ap.add_argument("--no-tracks", action="store_true")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--markdown", type=Path)
    args = ap.parse_args(argv)
    log = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731

    def body() -> int:
        results, sizes = {}, {}
        levels = [lv for lv in LEVELS if not (args.no_tracks and lv == "track")]
        results["kitti"], sizes["kitti"] = kitti_samples(args.kitti, args.sequences, preset(args.preset), levels, log)
        if not args.no_synth:
            results["synth"], sizes["synth"] = synth_samples(args.synth_seconds, args.synth_seed,
                                                             preset(args.synth_preset), levels, log)
        rep = report(results, sizes)
        print(tables(rep, "simple"))
        write_outputs(args.markdown, tables(rep, "github"), args.json, _finite(rep), allow_nan=False)
        return 0
    return exit_code("kitti_calibration", body)


if __name__ == "__main__":
    sys.exit(main())
