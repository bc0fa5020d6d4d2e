"""How PointRCNN's 2D boxes differ from KITTI's labelled boxes, per class (benchmark, not a test).

    .venv/bin/python benchmarks/kitti_box_widths.py [--kitti DIR] [--min-score 1.0] [--scale pedestrian=0.64]

Per frame and class, the detections scoring at least ``--min-score`` (raw logits) are matched one-to-one to the
labelled boxes of unoccluded (occluded 0 or 1), untruncated (truncated < 0.3) objects of the class (Hungarian on
IoU, pairs of IoU >= 0.3 kept). Printed per class: the pairs, their median IoU, the median ratio of detection to
label width and height (exp of the median log ratio), and the median offsets of the centre (in label widths) and
of the top and bottom (in label heights); for pedestrians also the width ratio per distance band (the label's
forward distance z) and per sequence. Then, with no tracking (every detection scoring above 2 its own track of
one box, as docs/kitti.md's "Detections only" table), Kitti2DBox's pedestrian DetA and LocA with the boxes as
detected and with the widths of ``--scale``'s class scaled about their centres
(:func:`stmot_ros.core.detection.scale_widths`). The sequences are the ones ``config/kitti_pointrcnn.yaml``'s
``box_width_scale`` was read from (the inverse of the median pedestrian width ratio).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks.outputs import exit_code  # noqa: E402
from benchmarks.peers_kitti import default_kitti  # noqa: E402
from stmot_ros.core.detection import iou_matrix, scale_widths  # noqa: E402
from stmot_ros.kitti.dataset import KittiSequence, find_kitti_sequences  # noqa: E402
from stmot_ros.kitti.evaluate import evaluate_kitti  # noqa: E402
from stmot_ros.kitti.results import RESULT_TYPES, KittiTracks  # noqa: E402

BANDS = ((0.0, 15.0), (15.0, 30.0), (30.0, np.inf))
MIN_IOU = 0.3


def matched_pairs(seq: KittiSequence, cls: str, min_score: float) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """(detection box, label box, label's forward distance z) of each one-to-one match in ``seq`` (tlwh px)."""
    assert seq.labels is not None and seq.detections is not None
    lab = seq.labels
    clean = (lab.types == RESULT_TYPES[cls]) & (lab.occluded <= 1) & (lab.truncated < 0.3)
    pairs = []
    for frame, dets in enumerate(seq.detections):
        rows = np.flatnonzero(clean & (lab.frames == frame))
        d = dets.of_class(cls)
        boxes = d.boxes[d.scores >= min_score]
        if not len(rows) or not len(boxes):
            continue
        iou = iou_matrix(boxes, lab.boxes[rows])
        for i, j in zip(*linear_sum_assignment(-iou)):
            if iou[i, j] >= MIN_IOU:
                pairs.append((boxes[i], lab.boxes[rows[j]], float(lab.locations[rows[j], 2])))
    return pairs


def ratio(values: list[float]) -> float:
    """exp of the median of log ratios."""
    return float(np.exp(np.median(np.log(values))))


def detections_only(seqs: list[KittiSequence], scales: dict[str, float]) -> dict[str, float]:
    """Pedestrian Kitti2DBox figures of every detection scoring above 2 as its own one-box track."""
    results = {}
    for s in seqs:
        assert s.detections is not None
        frames, classes, boxes, scores = [], [], [], []
        for f, d in enumerate(s.detections):
            keep = d.scores > 2.0
            b, c = d.boxes[keep].copy(), d.classes[keep]
            for cls, scale in scales.items():
                b[c == cls] = scale_widths(b[c == cls], scale)
            frames.append(np.full(int(keep.sum()), f, np.int64))
            classes.append(c)
            boxes.append(b)
            scores.append(d.scores[keep])
        fr = np.concatenate(frames)
        results[s.name] = KittiTracks(fr, np.arange(len(fr), dtype=np.int64), np.concatenate(classes),
                                      np.concatenate(boxes), np.concatenate(scores))
    report = evaluate_kitti({s.name: (s.label_file, s.num_frames) for s in seqs}, results)
    return dict(report.classes["pedestrian"].combined)


def run(args: argparse.Namespace) -> int:
    seqs = find_kitti_sequences(args.kitti or default_kitti())
    for cls in RESULT_TYPES:
        pairs = [p for s in seqs for p in matched_pairs(s, cls, args.min_score)]
        if not pairs:
            print(f"{cls}: no matched pairs")
            continue
        det, lab, z = (np.array([p[k] for p in pairs]) for k in range(3))
        iou = [float(iou_matrix(d[None], g[None])[0, 0]) for d, g in zip(det, lab)]
        centre = (det[:, 0] + det[:, 2] / 2 - lab[:, 0] - lab[:, 2] / 2) / lab[:, 2]
        top = (det[:, 1] - lab[:, 1]) / lab[:, 3]
        bottom = (det[:, 1] + det[:, 3] - lab[:, 1] - lab[:, 3]) / lab[:, 3]
        print(f"{cls}: {len(pairs)} pairs, median IoU {np.median(iou):.3f}, width ratio "
              f"{ratio(list(det[:, 2] / lab[:, 2])):.3f}, height ratio {ratio(list(det[:, 3] / lab[:, 3])):.3f}, "
              f"centre offset {np.median(centre):+.3f} widths, top {np.median(top):+.3f} and bottom "
              f"{np.median(bottom):+.3f} heights")
        if cls == "pedestrian":
            for lo, hi in BANDS:
                band = (z >= lo) & (z < hi)
                if band.any():
                    print(f"  z {lo:.0f}-{hi:.0f} m: {int(band.sum())} pairs, width ratio "
                          f"{ratio(list(det[band, 2] / lab[band, 2])):.3f}")
            for s in seqs:
                own = matched_pairs(s, cls, args.min_score)
                if own:
                    print(f"  {s.name}: {len(own)} pairs, width ratio {ratio([d[2] / g[2] for d, g, _ in own]):.3f}")
    for name, scales in (("as detected", {}), (f"widths scaled {args.scale}", args.scale)):
        c = detections_only(seqs, scales)
        print(f"detections only (score > 2), pedestrian, {name}: HOTA {c['HOTA']:.1f} DetA {c['DetA']:.1f} "
              f"LocA {c['LocA']:.1f} FP {c['FP']} FN {c['FN']}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kitti", type=Path, default=None, help="KITTI tracking folder (default: STMOT_KITTI or "
                                                              "../shared/kitti)")
    ap.add_argument("--min-score", type=float, default=1.0, help="detections from this logit on (default 1.0)")
    ap.add_argument("--scale", nargs="+", default=["pedestrian=0.64"], metavar="CLASS=SCALE",
                    help="width scales of the detections-only figures (default pedestrian=0.64)")
    args = ap.parse_args(argv)
    from benchmarks.peers_kitti import width_scales
    args.scale = width_scales(ap, args.scale)
    return exit_code("kitti_box_widths", lambda: run(args))


if __name__ == "__main__":
    sys.exit(main())
