"""How far the camera motion estimated from the images moves an image corner per frame (benchmark, not a test).

    .venv/bin/python benchmarks/camera_stillness.py [SEQUENCE ...] [--width 320]

For each MOTChallenge sequence folder (default: the shared MOT15 sequences of ``STMOT_MOT15`` or
../shared/mot15), the tracker's estimator (:class:`stmot_ros.core.camera_motion.ImageMotion`, corners outside
the public detections) is run over every pair of consecutive frames, and the largest displacement of the
four image corners by each estimated transform is printed as a percentage of the image height: percentiles
1, 10, 50, 90, 99 and the maximum, and the frames without an estimate. This is the measure that
``still_camera_motion`` (a fraction of the height) thresholds; a generated drive (``stmot synth``, its
``*_mot`` folder) gives the moving camera's side.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks.outputs import exit_code  # noqa: E402
from stmot_ros.cli import default_mot15  # noqa: E402
from stmot_ros.core import camera_motion  # noqa: E402
from stmot_ros.mot15 import MOTSequence, find_sequences, read_image_file  # noqa: E402

PERCENTILES = (1, 10, 50, 90, 99, 100)


def corner_motion(seq: MOTSequence, width: int) -> tuple[np.ndarray, int]:
    """Per frame with an estimate, the largest corner displacement in % of the image height; and the number
    of frames without one (the first frame included)."""
    estimator, out, none = camera_motion.ImageMotion(width), [], 0
    for k in seq.frames():
        image = read_image_file(seq.image_path(k))
        d = seq.detections.get(k)
        transform = estimator.estimate(image, d.boxes if d is not None else np.zeros((0, 4)))
        if transform is None:
            none += 1
            continue
        h, w = image.shape[:2]
        out.append(camera_motion.corner_motion(transform, w, h) / h * 100.0)
    return np.array(out), none


def run(args: argparse.Namespace) -> int:
    paths = find_sequences(args.sequences or [default_mot15()])
    for path in paths:
        seq = MOTSequence.open(path)
        pct, none = corner_motion(seq, args.width)
        if not len(pct):
            print(f"{seq.info.name:20s} no estimate in any of {none} frames")
            continue
        cells = "  ".join(f"p{p} {v:.3f}" if p < 100 else f"max {v:.3f}"
                          for p, v in zip(PERCENTILES, np.percentile(pct, PERCENTILES)))
        print(f"{seq.info.name:20s} corner motion, % of the height: {cells}  (no estimate: {none} frames)")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sequences", nargs="*", type=Path, help="MOTChallenge sequence folders (or their parent)")
    ap.add_argument("--width", type=int, default=320, help="the estimator's image width (default 320)")
    return exit_code("camera_stillness", lambda: run(ap.parse_args(argv)))


if __name__ == "__main__":
    sys.exit(main())
