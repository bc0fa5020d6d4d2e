"""Timings of single parts, printed and never asserted (tests assert no timings: the machine is shared).

    .venv/bin/python benchmarks/timings.py [flow] [camera] [synth] [parse] [eval] [--mot15 DIR] [--repeats N]

With no part named, all five run. Each prints one table; figures are medians (or the best, for ``parse``)
of ``--repeats`` runs:

* ``flow``: the temporal feature's work per frame on frames 1 -> 2 of TUD-Campus and ADL-Rundle-6: grey +
  downscale to 160 px width, 20 Horn-Schunck iterations warm-started from the previous flow, the HOF
  integral tables and the histograms of 20 random boxes (ms per frame, median of 30 frames per repeat);
* ``camera``: the camera motion from the images per frame (``image_motion_compensation``: grey + downscale to
  320 px width, corners, Lucas-Kanade flow, the RANSAC fit) on the first 60 frames of TUD-Stadtmitte and
  ADL-Rundle-6, no detections masked (ms per frame, median over the frames, then over the repeats);
* ``synth``: ``stmot synth`` throughput for 3 s of the default preset at 1280x720 and 640x360 with images and
  at 1280x720 without (frames/s of wall time, start-up included);
* ``parse``: reading det.txt and gt.txt of the three shared MOT15 sequences (ms, best of the repeats);
* ``eval``: scoring ADL-Rundle-6's ground truth against itself with TrackEval's metrics (ms).
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from tabulate import tabulate

from stmot_ros.cli import default_mot15

SEQUENCES = ("TUD-Campus", "TUD-Stadtmitte", "ADL-Rundle-6")


def _frame(mot15: Path, seq: str, index: int) -> np.ndarray:
    import cv2

    path = mot15 / seq / "img1" / f"{index:06d}.jpg"
    img = cv2.imread(str(path))
    if img is None:
        raise SystemExit(f"timings: cannot read {path}")
    return img


def flow(mot15: Path, repeats: int) -> list[list[object]]:
    """Rows (sequence, size, median ms per frame) of the temporal feature's per-frame work."""
    from stmot_ros.core.optical_flow import FlowField, grid_scale, horn_schunck, to_flow_grey

    rows: list[list[object]] = []
    rng = np.random.default_rng(7)
    for seq in ("TUD-Campus", "ADL-Rundle-6"):
        a, b = _frame(mot15, seq, 1), _frame(mot15, seq, 2)
        h, w = a.shape[:2]
        boxes = np.column_stack([rng.uniform(0, w - 100, 20), rng.uniform(0, h - 200, 20),
                                 rng.uniform(20, 100, 20), rng.uniform(50, 200, 20)])
        prev_grey = to_flow_grey(a, 160)
        medians = []
        for _ in range(repeats):
            prev_flow = None
            times = []
            for _ in range(30):
                t0 = time.perf_counter()
                grey = to_flow_grey(b, 160)
                prev_flow = horn_schunck(prev_grey, grey, 0.1, 20, init=prev_flow)
                FlowField.from_flow(prev_flow, grid_scale(b.shape, grey.shape), 8).hof(boxes)
                times.append(time.perf_counter() - t0)
            medians.append(statistics.median(times))
        rows.append([seq, f"{w}x{h}", 1000.0 * statistics.median(medians)])
    return rows


def camera(mot15: Path, repeats: int) -> list[list[object]]:
    """Rows (sequence, size, median ms per frame) of the camera-motion estimate."""
    from stmot_ros.core.camera_motion import ImageMotion
    from stmot_ros.core.config import TrackerConfig

    rows: list[list[object]] = []
    for seq in ("TUD-Stadtmitte", "ADL-Rundle-6"):
        frames = [_frame(mot15, seq, k) for k in range(1, 61)]
        medians = []
        for _ in range(repeats):
            motion, times = ImageMotion(TrackerConfig().image_motion_width), []
            for img in frames:
                t0 = time.perf_counter()
                motion.estimate(img, np.zeros((0, 4)))
                times.append(time.perf_counter() - t0)
            medians.append(statistics.median(times[1:]))  # the first frame has nothing to compare with
        h, w = frames[0].shape[:2]
        rows.append([seq, f"{w}x{h}", 1000.0 * statistics.median(medians)])
    return rows


def synth(repeats: int) -> list[list[object]]:
    """Rows (size, images, median frames/s) of the generator on 3 s of the default preset."""
    from stmot_ros.synth import generate, preset

    rows: list[list[object]] = []
    for (width, height), images in (((1280, 720), True), ((640, 360), True), ((1280, 720), False)):
        fps = []
        for _ in range(repeats):
            with tempfile.TemporaryDirectory() as tmp:
                res = generate(preset("default", duration=3.0, width=width, height=height, images=images),
                               Path(tmp) / "run")
            fps.append(res.fps)
        rows.append([f"{width}x{height}", "yes" if images else "no", statistics.median(fps)])
    return rows


def parse(mot15: Path, repeats: int) -> list[list[object]]:
    """One row (rows read, best ms) for reading det and gt of the three shared sequences."""
    from stmot_ros.mot15 import MOTSequence, read_mot_file

    files = []
    for name in SEQUENCES:
        n = MOTSequence.open(mot15 / name).info.length
        files += [(mot15 / name / "det" / "det.txt", "det", n), (mot15 / name / "gt" / "gt.txt", "gt", n)]
    best, total = float("inf"), 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        total = sum(len(read_mot_file(p, kind, n)) for p, kind, n in files)  # type: ignore[arg-type]
        best = min(best, time.perf_counter() - t0)
    return [[f"det + gt of {len(SEQUENCES)} sequences", total, 1000.0 * best]]


def evaluation(mot15: Path, repeats: int) -> list[list[object]]:
    """One row (gt rows, median ms) for scoring ADL-Rundle-6's ground truth against itself."""
    from stmot_ros.evaluation import evaluate_sequence
    from stmot_ros.mot15 import MOTSequence, read_mot_file

    n = MOTSequence.open(mot15 / "ADL-Rundle-6").info.length
    gt = read_mot_file(mot15 / "ADL-Rundle-6" / "gt" / "gt.txt", "gt", n)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        evaluate_sequence(gt, gt, n)
        times.append(time.perf_counter() - t0)
    return [["ADL-Rundle-6 gt against itself", len(gt), 1000.0 * statistics.median(times)]]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("parts", nargs="*", metavar="PART", help="flow, camera, synth, parse, eval (default: all)")
    ap.add_argument("--mot15", type=Path, help="MOT15 folder (default: STMOT_MOT15 or ../shared/mot15)")
    ap.add_argument("--repeats", type=int, default=3, help="runs per figure")
    args = ap.parse_args(argv)
    mot15 = args.mot15 or default_mot15()
    reports: dict[str, tuple[list[str], Callable[[], list[list[object]]]]] = {
        "flow": (["sequence", "size", "ms/frame"], lambda: flow(mot15, args.repeats)),
        "camera": (["sequence", "size", "ms/frame"], lambda: camera(mot15, args.repeats)),
        "synth": (["size", "images", "frames/s"], lambda: synth(args.repeats)),
        "parse": (["files", "rows", "ms (best)"], lambda: parse(mot15, args.repeats)),
        "eval": (["scored", "gt rows", "ms"], lambda: evaluation(mot15, args.repeats)),
    }
    unknown = [p for p in args.parts if p not in reports]
    if unknown:
        ap.error(f"unknown part(s) {', '.join(unknown)}: choose from {', '.join(reports)}")
    for part in args.parts or list(reports):
        headers, run = reports[part]
        print(f"\n{part}:\n" + tabulate(run(), headers=headers, floatfmt=".1f"), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
