"""KITTI tracking results files: writing them (atomically) and reading them back.

One line per track box, space separated, the 17 columns of a ``label_02`` row and a score::

    frame id type truncated occluded alpha x1 y1 x2 y2 h w l x y z ry score

``frame`` is the 0-based KITTI frame, ``id`` the track id (an integer >= 0; TrackEval drops negative ids),
``type`` ``Car``, ``Pedestrian`` or ``Cyclist``, (x1, y1, x2, y2) the 2D box in camera-2 pixels (6 decimals)
and ``score`` the track's score (6 decimals). The fields a 2D tracker does not know are written as KITTI writes
unknown values: truncated -1, occluded -1, alpha -10, h w l -1 -1 -1, x y z -1000 -1000 -1000, ry -10.
In memory (:class:`KittiTracks`) boxes are float64 tlwh pixels and classes lowercase.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stmot_ros.kitti.errors import KittiError
from stmot_ros.textfile import write_text_atomic

RESULT_TYPES: dict[str, str] = {"car": "Car", "pedestrian": "Pedestrian", "cyclist": "Cyclist"}
"""Class name (lowercase, as :mod:`stmot_ros.kitti.dataset` names them) -> the ``type`` written."""
_UNKNOWN_FIELDS = "-1 -1 -10"  # truncated occluded alpha
_UNKNOWN_3D = "-1 -1 -1 -1000 -1000 -1000 -10"  # h w l x y z ry


@dataclass(frozen=True, eq=False)
class KittiTracks:
    """Track boxes of one sequence: ``frames`` (N,) int64 0-based, ``ids`` (N,) int64 >= 0, ``classes`` (N,) str
    lowercase (``car``/``pedestrian``/``cyclist``), ``boxes`` (N, 4) float64 tlwh px, ``scores`` (N,) float64."""

    frames: np.ndarray
    ids: np.ndarray
    classes: np.ndarray
    boxes: np.ndarray
    scores: np.ndarray

    def __len__(self) -> int:
        return len(self.frames)

    @staticmethod
    def empty() -> KittiTracks:
        return KittiTracks(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, "<U10"), np.zeros((0, 4)),
                           np.zeros(0))

    @staticmethod
    def from_mot_rows(rows: np.ndarray, cls: str) -> KittiTracks:
        """Tracker rows ``(frame, id, x, y, w, h, score[, ...])`` with **1-based** frames (MOTChallenge, as
        :func:`stmot_ros.runner.track_sequence` gives them) of class ``cls`` -> KITTI tracks (frame - 1)."""
        a = np.asarray(rows, dtype=np.float64)
        if a.size == 0:
            a = a.reshape(0, 7)
        if a.ndim != 2 or a.shape[1] < 7:
            raise KittiError(f"tracker rows must be (N, 7): frame, id, x, y, w, h, score; got shape {a.shape}")
        if (a[:, :2] != np.round(a[:, :2])).any() or (a[:, 0] < 1).any():
            raise KittiError("tracker rows need integer ids and integer frames >= 1 (1-based)")
        if cls not in RESULT_TYPES:
            raise KittiError(f"class {cls!r} is not one of {', '.join(RESULT_TYPES)}")
        return KittiTracks(a[:, 0].astype(np.int64) - 1, a[:, 1].astype(np.int64),
                           np.full(len(a), cls, dtype="<U10"), a[:, 2:6].copy(), a[:, 6].copy())

    @staticmethod
    def concat(parts: list[KittiTracks]) -> KittiTracks:
        """The rows of every part, in order (e.g. one part per class; ids must then differ per frame and class)."""
        if not parts:
            return KittiTracks.empty()
        return KittiTracks(*(np.concatenate([getattr(p, f) for p in parts]) for f in
                             ("frames", "ids", "classes", "boxes", "scores")))

    def select(self, mask: np.ndarray) -> KittiTracks:
        return KittiTracks(self.frames[mask], self.ids[mask], self.classes[mask], self.boxes[mask], self.scores[mask])


def _check(tracks: KittiTracks, where: str) -> None:
    """KittiError naming ``where`` and the first bad row for shapes, non-finite values, frames < 0, ids < 0,
    unknown classes, boxes without positive width and height, or an id repeated in a frame within a class."""
    n = len(tracks.frames)
    shapes = (tracks.ids.shape == (n,) and tracks.classes.shape == (n,) and tracks.boxes.shape == (n, 4)
              and tracks.scores.shape == (n,))
    if not shapes:
        raise KittiError(f"{where}: track arrays disagree in length: frames {tracks.frames.shape}, ids "
                         f"{tracks.ids.shape}, classes {tracks.classes.shape}, boxes {tracks.boxes.shape}, "
                         f"scores {tracks.scores.shape}")
    bad = ~np.isfinite(tracks.boxes).all(axis=1) | ~np.isfinite(tracks.scores)
    bad |= (tracks.frames < 0) | (tracks.ids < 0) | (tracks.boxes[:, 2] <= 0) | (tracks.boxes[:, 3] <= 0)
    bad |= ~np.isin(tracks.classes, list(RESULT_TYPES))
    if bad.any():
        i = int(np.argmax(bad))
        raise KittiError(f"{where}: track row {i} (frame {tracks.frames[i]}, id {tracks.ids[i]}, class "
                         f"{str(tracks.classes[i])!r}, box {tracks.boxes[i].tolist()}, score "
                         f"{float(tracks.scores[i])}) needs "
                         f"frame >= 0, id >= 0, class {'/'.join(RESULT_TYPES)}, finite values, positive w and h")
    if n > 1:
        keys = np.rec.fromarrays([tracks.frames, tracks.classes, tracks.ids])
        uniq, counts = np.unique(keys, return_counts=True)
        if (counts > 1).any():
            f, c, i = uniq[int(np.argmax(counts > 1))]
            raise KittiError(f"{where}: {c} track id {i} appears more than once in frame {f}")


def format_results(tracks: KittiTracks) -> str:
    """The text of a results file: one line per row, sorted by frame, class, id (see the module docstring)."""
    order = np.lexsort((tracks.ids, tracks.classes, tracks.frames))
    x1, y1 = tracks.boxes[order, 0], tracks.boxes[order, 1]
    x2, y2 = x1 + tracks.boxes[order, 2], y1 + tracks.boxes[order, 3]
    return "".join(
        f"{f} {i} {RESULT_TYPES[c]} {_UNKNOWN_FIELDS} {a:.6f} {b:.6f} {cc:.6f} {d:.6f} {_UNKNOWN_3D} {s:.6f}\n"
        for f, i, c, a, b, cc, d, s in zip(tracks.frames[order].tolist(), tracks.ids[order].tolist(),
                                           tracks.classes[order].tolist(), x1.tolist(), y1.tolist(), x2.tolist(),
                                           y2.tolist(), tracks.scores[order].tolist()))


def write_kitti_results(path: Path | str, tracks: KittiTracks) -> None:
    """Write ``tracks`` as a KITTI tracking results file (see the module docstring), sorted by frame, class, id.

    Invalid rows raise KittiError (:func:`_check`). The text goes to a hidden temporary sibling, is flushed to
    disk and moved into place with ``os.replace``: a failed write leaves the previous file (or none), never a
    truncated one. The file's mode is 0666 less the umask. OutputError naming ``path`` and the system's reason
    when it cannot be written (no permission, disk full, ``path`` a folder)."""
    path = Path(path)
    _check(tracks, str(path))
    text = format_results(tracks)
    write_text_atomic(path, text)


def read_kitti_results(path: Path | str, num_frames: int | None = None) -> KittiTracks:
    """Read a KITTI tracking results file (17 columns and an optional 18th, the score: 1.0 when absent; other
    columns than frame, id, type, the 2D box and the score are not kept). Types are case-insensitive.

    KittiError naming ``file:line`` for fewer than 17 columns, a type other than Car/Pedestrian/Cyclist,
    non-numeric or non-finite values, a frame that is not an integer, < 0 or >= ``num_frames``, an id that is
    not an integer >= 0, x2 <= x1 or y2 <= y1, or an id repeated in a frame within a class."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise KittiError(f"{path}: results file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise KittiError(f"{path}: cannot read results: {e}") from None
    frames, ids, classes, boxes, scores = [], [], [], [], []
    seen: dict[tuple[int, str, int], int] = {}
    for lineno, line in enumerate(text.split("\n"), start=1):
        f = line.split()
        if not f:
            continue
        if len(f) < 17:
            raise KittiError(f"{path}:{lineno}: results row has {len(f)} columns, expected 17 or 18 "
                             "(frame id type truncated occluded alpha x1 y1 x2 y2 h w l x y z ry [score])")
        cls = f[2].lower()
        if cls not in RESULT_TYPES:
            raise KittiError(f"{path}:{lineno}: type {f[2]!r} is not Car, Pedestrian or Cyclist")
        try:
            nums = [float(v) for v in (f[0], f[1], *f[6:10], f[17] if len(f) > 17 else "1")]
        except ValueError:
            raise KittiError(f"{path}:{lineno}: frame, id, box and score must be numbers: {line.strip()!r}") from None
        if not np.isfinite(nums).all():
            raise KittiError(f"{path}:{lineno}: non-finite value (NaN or inf) in {line.strip()!r}")
        frame, tid, x1, y1, x2, y2, score = nums
        if frame != round(frame) or frame < 0 or (num_frames is not None and frame >= num_frames):
            span = f" 0..{num_frames - 1}" if num_frames is not None else ""
            raise KittiError(f"{path}:{lineno}: frame {f[0]} is not a frame of the sequence{span} (0-based integers)")
        if tid != round(tid) or tid < 0:
            raise KittiError(f"{path}:{lineno}: id {f[1]} is not an integer >= 0")
        if x2 <= x1 or y2 <= y1:
            raise KittiError(f"{path}:{lineno}: box ({x1:g}, {y1:g}, {x2:g}, {y2:g}) needs x2 > x1 and y2 > y1")
        key = (int(frame), cls, int(tid))
        if key in seen:
            raise KittiError(f"{path}:{lineno}: {cls} id {int(tid)} appears twice in frame {int(frame)} "
                             f"(also line {seen[key]})")
        seen[key] = lineno
        frames.append(int(frame))
        ids.append(int(tid))
        classes.append(cls)
        boxes.append((x1, y1, x2 - x1, y2 - y1))
        scores.append(score)
    return KittiTracks(np.array(frames, dtype=np.int64), np.array(ids, dtype=np.int64),
                       np.array(classes, dtype="<U10"), np.array(boxes, dtype=np.float64).reshape(-1, 4),
                       np.array(scores, dtype=np.float64))
