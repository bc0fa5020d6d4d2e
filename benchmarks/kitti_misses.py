"""Where a tracker's KITTI misses are: labelled objects no reported box covers, by what the detector gave there
(benchmark, not a test).

    .venv/bin/stmot track ../shared/kitti -o r -q --preset vehicle --config config/kitti_pointrcnn.yaml
    .venv/bin/python benchmarks/kitti_misses.py r [--kitti DIR] [--class car] [--low 1.0] [--high 2.0]

Counted: the labels of the class (``Car`` for car) that are not heavily occluded (occluded 0-2) nor truncated
beyond half (truncated <= 0.5), frame by frame. A label is found when a reported box of the class overlaps it
at IoU >= 0.5 (not one-to-one: this counts misses, it does not score). A missed label is put in one band by the
best score of the class's detections overlapping it at IoU >= 0.5: none from ``--low`` on (the detector missed
it, for the tracker), only from ``--low`` to ``--high`` (such a detection may only extend a confirmed track), or
``--high`` and more; the last band is split by whether the same object had such a detection in the frame before
(a miss in the first frame with one after a frame without is a track's first frame held back by ``min_hits``,
or its return after a gap). Printed per sequence and combined; the misses without a detection also by occlusion.
"""
from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks.outputs import exit_code  # noqa: E402
from benchmarks.peers_kitti import default_kitti  # noqa: E402
from stmot_ros.core.detection import iou_matrix  # noqa: E402
from stmot_ros.kitti.dataset import KittiSequence, find_kitti_sequences  # noqa: E402
from stmot_ros.kitti.results import RESULT_TYPES, KittiTracks, read_kitti_results  # noqa: E402

BANDS = ("found", "missed, no detection", "missed, low detection only", "missed, high detection after none",
         "missed, high detection after one")
MIN_IOU = 0.5


def misses(seq: KittiSequence, tracks: KittiTracks, cls: str, low: float, high: float) -> Counter[str]:
    """Counts of :data:`BANDS` for ``seq``'s labels of ``cls``, and ``no detection, occluded K`` for K = 0..2."""
    assert seq.labels is not None and seq.detections is not None
    lab = seq.labels
    counted = (lab.types == RESULT_TYPES[cls]) & (lab.occluded <= 2) & (lab.truncated <= 0.5)
    out: Counter[str] = Counter()
    detected_before: set[int] = set()  # objects with a detection from ``high`` on in the previous frame
    for frame, dets in enumerate(seq.detections):
        rows = np.flatnonzero(counted & (lab.frames == frame))
        reported = tracks.boxes[(tracks.frames == frame) & (tracks.classes == cls)]
        d = dets.of_class(cls)
        cover = iou_matrix(lab.boxes[rows], reported).max(axis=1, initial=0.0) >= MIN_IOU
        over = iou_matrix(lab.boxes[rows], d.boxes) >= MIN_IOU
        best = np.where(over, d.scores[None, :], -np.inf).max(axis=1, initial=-np.inf)
        detected_now = set()
        for k, row in enumerate(rows):
            oid = int(lab.track_ids[row])
            if best[k] >= high:
                detected_now.add(oid)
            if cover[k]:
                out["found"] += 1
            elif best[k] < low:
                out["missed, no detection"] += 1
                out[f"no detection, occluded {int(lab.occluded[row])}"] += 1
            elif best[k] < high:
                out["missed, low detection only"] += 1
            else:
                out["missed, high detection after one" if oid in detected_before
                    else "missed, high detection after none"] += 1
        detected_before = detected_now
    return out


def run(args: argparse.Namespace) -> int:
    seqs = find_kitti_sequences(args.kitti or default_kitti())
    total: Counter[str] = Counter()
    for s in seqs:
        c = misses(s, read_kitti_results(args.results / f"{s.name}.txt", s.num_frames), args.cls, args.low,
                   args.high)
        total += c
        print(f"{s.name}: " + ", ".join(f"{b} {c[b]}" for b in BANDS))
    print("combined: " + ", ".join(f"{b} {total[b]}" for b in BANDS))
    print("no detection by occlusion: " + ", ".join(f"occluded {k} {total[f'no detection, occluded {k}']}"
                                                    for k in range(3)))
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", type=Path, help="folder of KITTI results files <seq>.txt (stmot track -o)")
    ap.add_argument("--kitti", type=Path, default=None, help="KITTI tracking folder (default: STMOT_KITTI or "
                                                              "../shared/kitti)")
    ap.add_argument("--class", dest="cls", choices=sorted(RESULT_TYPES), default="car",
                    help="the class counted (default car)")
    ap.add_argument("--low", type=float, default=1.0, help="detections from this logit on count (default 1.0)")
    ap.add_argument("--high", type=float, default=2.0, help="detections from this logit on may start tracks "
                                                             "(default 2.0)")
    args = ap.parse_args(argv)
    return exit_code("kitti_misses", lambda: run(args))


if __name__ == "__main__":
    sys.exit(main())
