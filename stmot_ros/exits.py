"""``stmot track --exits``: the tracks that left the safe-distance circle, one CSV row per exit (eq. 1).

``OUT/<sequence>.exits.csv`` beside the results, with a header row and these columns:

* ``frame``: the frame in which the track ended (the sequence's own numbering: MOTChallenge from 1, KITTI from 0);
* ``id``, ``class``: the track's id as in the results, and its class id (empty for unlabelled detections);
* ``time``: the interpolated crossing stamp, s on the sequence's clock (the frame's ego-pose stamp);
* ``x``, ``y``: the crossing point, m in the odometry frame;
* ``left``, ``top``, ``width``, ``height``: the image box at the crossing, pixels;
* ``outside_x``, ``outside_y``: the first position detected outside the circle, m;
* ``score``: the track's last detection score.

Exits need world placement: a sequence without calibration (no sidecar) writes the header alone.
"""
from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Sequence

from stmot_ros.core.track import TrackExit
from stmot_ros.errors import OutputError
from stmot_ros.textfile import write_text_atomic

COLUMNS = ("frame", "id", "class", "time", "x", "y", "left", "top", "width", "height", "outside_x", "outside_y",
           "score")


def exits_path(out_dir: Path, name: str) -> Path:
    """``out_dir/<name>.exits.csv``; OutputError when something other than a file is in its place."""
    path = out_dir / f"{name}.exits.csv"
    if path.exists() and not path.is_file():
        raise OutputError(f"{path}: is a folder (or not a regular file), not an exits file")
    return path


def write_exits(path: Path, exits: Sequence[tuple[int, TrackExit]]) -> None:
    """Write (frame, exit) pairs as ``COLUMNS`` rows (m to 3 decimals, pixels to 2, s to 6), atomically."""
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")
    out.writerow(COLUMNS)
    for frame, e in sorted(exits, key=lambda fe: (fe[0], fe[1].track_id)):
        out.writerow([frame, e.track_id, e.label or "", f"{e.time:.6f}", *(f"{v:.3f}" for v in e.world_xy),
                      *(f"{v:.2f}" for v in e.box), *(f"{v:.3f}" for v in e.outside_xy), f"{e.score:.4f}"])
    write_text_atomic(path, buf.getvalue(), what="exits")
