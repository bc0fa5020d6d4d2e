"""MOTChallenge (MOT15 layout) sequence reader and results writer; no ROS imports.

A sequence folder holds ``seqinfo.ini``, ``img1/000001.jpg ...``, ``det/det.txt`` and optionally
``gt/gt.txt``. Frames are 1-based. Boxes are float64 (N, 4) **tlwh** in pixels (x_left, y_top, w, h).

File rows (comma separated, extra columns after the 7th are ignored):

* ``det``:     ``frame,-1,x,y,w,h,score[,...]``  -- at least 7 columns.
* ``gt``:      ``frame,id,x,y,w,h[,considered,...]`` -- at least 6 columns; a missing 7th column means
  considered (1). Rows with considered == 0 are to be ignored by evaluators.
* ``results``: ``frame,id,x,y,w,h,score[,...]`` -- at least 7 columns.
"""
from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import cv2
import numpy as np

from stmot_ros.core.detection import Detections
from stmot_ros.errors import DatasetError

MotKind = Literal["det", "gt", "results"]
_MIN_COLUMNS = {"det": 7, "gt": 6, "results": 7}
_SEQINFO_KEYS = ("name", "imDir", "frameRate", "seqLength", "imWidth", "imHeight", "imExt")
_IMAGE_EXTS = (".jpg", ".jpeg", ".png", ".bmp")
DEFAULT_FRAME_RATE = 30.0  # Hz, of a sequence folder without seqinfo.ini


@dataclass(frozen=True)
class SequenceInfo:
    """Sequence metadata: ``frame_rate`` in Hz, ``length`` in frames, ``width``/``height`` in pixels."""

    name: str
    path: Path
    frame_rate: float
    length: int
    width: int
    height: int
    im_dir: str
    im_ext: str


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """Ground truth of one frame: ``ids`` (N,) int64, ``boxes`` (N, 4) float64 tlwh pixels,
    ``considered`` (N,) bool (False where column 7 is 0: evaluators ignore those rows)."""

    ids: np.ndarray
    boxes: np.ndarray
    considered: np.ndarray

    def __len__(self) -> int:
        return len(self.ids)


def read_mot_file(path: Path | str, kind: MotKind, num_frames: int | None = None) -> np.ndarray:
    """Parse a MOTChallenge text file into an (N, 7) float64 array.

    Columns: frame, id, x, y, w, h, score (det/results) or considered flag (gt, 1.0 when absent).
    Blank lines are skipped; line numbers in errors are physical 1-based lines. Raises DatasetError
    naming ``file:line`` for too few columns, non-numeric or non-finite values, non-integer frame/id,
    non-positive w/h, frame outside ``1..num_frames`` and (gt/results) a repeated (frame, id).
    """
    if kind not in _MIN_COLUMNS:
        raise ValueError(f"kind must be 'det', 'gt' or 'results', not {kind!r}")
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as e:
        raise DatasetError(f"{path}: cannot read {kind} file: {e}") from e
    numbered = [(i + 1, s) for i, s in enumerate(line.strip() for line in text.split("\n")) if s]
    if not numbered:
        return np.zeros((0, 7))
    try:  # fast path; rows with fewer than 7 columns (6-column gt) or bad fields go line by line
        arr = np.loadtxt([s for _, s in numbered], delimiter=",", usecols=range(7), ndmin=2, comments=None)
    except ValueError:
        arr = _parse_slow(path, kind, numbered)
    _validate(path, kind, arr, np.array([n for n, _ in numbered]), num_frames)
    return arr


def _parse_slow(path: Path, kind: str, numbered: list[tuple[int, str]]) -> np.ndarray:
    """Line-by-line parse that names the first offending line; only used when numpy's fast path fails."""
    need = _MIN_COLUMNS[kind]
    rows = []
    for lineno, line in numbered:
        parts = line.split(",")
        if len(parts) < need:
            raise DatasetError(f"{path}:{lineno}: {kind} row has {len(parts)} columns, expected at least {need}")
        vals = []
        for col, field in enumerate(parts[:7], start=1):
            try:
                vals.append(float(field))
            except ValueError:
                raise DatasetError(f"{path}:{lineno}: column {col} value {field.strip()!r} is not a number") from None
        rows.append(vals if len(vals) == 7 else vals + [1.0])
    return np.array(rows, dtype=np.float64).reshape(-1, 7)


def _validate(path: Path, kind: str, arr: np.ndarray, linenos: np.ndarray, num_frames: int | None) -> None:
    def fail(bad: np.ndarray, what: str) -> None:
        if bad.any():
            i = int(np.argmax(bad))
            raise DatasetError(f"{path}:{linenos[i]}: {what} (row: {', '.join(f'{v:g}' for v in arr[i])})")

    fail(~np.isfinite(arr).all(axis=1), "non-finite value (NaN or inf)")
    frame, ident = arr[:, 0], arr[:, 1]
    fail(frame != np.round(frame), "frame is not an integer")
    fail(ident != np.round(ident), "id is not an integer")
    fail(frame < 1, "frame is < 1 (frames are 1-based)")
    if num_frames is not None:
        fail(frame > num_frames, f"frame is > the sequence length {num_frames}")
    fail((arr[:, 4] <= 0) | (arr[:, 5] <= 0), "width and height must be positive")
    if kind != "det" and len(arr) > 1:
        order = np.lexsort((ident, frame))
        dup = (np.diff(frame[order]) == 0) & (np.diff(ident[order]) == 0)
        bad = np.zeros(len(arr), dtype=bool)
        bad[order[1:][dup]] = True
        fail(bad, "repeated (frame, id) pair")


def write_mot_results(path: Path | str, rows: Iterable[Iterable[float]] | np.ndarray) -> None:
    """Write tracker results ``frame,id,x,y,w,h,score,-1,-1,-1`` (boxes tlwh pixels, 2 decimals; score
    4 decimals), sorted by frame then id. ``rows`` is an (N, 7) array or an iterable of 7-tuples.
    Rows the reader would reject (non-finite, frame < 1, w/h <= 0, ...) raise DatasetError. The file is
    written to a temporary sibling and moved into place with ``os.replace``."""
    path = Path(path)
    try:
        arr = np.array(rows if isinstance(rows, np.ndarray) else [tuple(r) for r in rows], dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise DatasetError(f"{path}: results rows must be (frame, id, x, y, w, h, score) numbers: {e}") from e
    if arr.size == 0:
        arr = arr.reshape(0, 7)
    if arr.ndim != 2 or arr.shape[1] != 7:
        raise DatasetError(f"{path}: results rows must be (frame, id, x, y, w, h, score), got shape {arr.shape}")
    bad = ~np.isfinite(arr).all(axis=1)
    bad |= (arr[:, :2] != np.round(arr[:, :2])).any(axis=1) | (arr[:, 0] < 1) | (arr[:, 4] <= 0) | (arr[:, 5] <= 0)
    if bad.any():
        raise DatasetError(f"{path}: results row {int(np.argmax(bad))} {arr[bad][0].tolist()} needs finite values, "
                           "integer frame >= 1 and id, positive width and height")
    arr = arr[np.lexsort((arr[:, 1], arr[:, 0]))]
    text = "".join(
        f"{int(f)},{int(i)},{x:.2f},{y:.2f},{w:.2f},{h:.2f},{s:.4f},-1,-1,-1\n" for f, i, x, y, w, h, s in arr.tolist()
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def find_sequences(paths: Iterable[Path | str]) -> list[Path]:
    """Expand each path into sequence folders: a path holding ``img1/``, ``det/`` or ``seqinfo.ini`` is a
    sequence, otherwise its sequence subfolders are taken in sorted order. Raises DatasetError naming
    a path that is not a folder or holds no sequence."""
    def is_seq(p: Path) -> bool:
        return (p / "img1").is_dir() or (p / "det").is_dir() or (p / "seqinfo.ini").is_file()

    found: list[Path] = []
    for p in map(Path, paths):
        if not p.is_dir():
            raise DatasetError(f"{p}: not a folder")
        seqs = [p] if is_seq(p) else [c for c in sorted(p.iterdir()) if c.is_dir() and is_seq(c)]
        if not seqs:
            raise DatasetError(f"{p}: no MOTChallenge sequence (no img1/ or det/) here or in its subfolders")
        found.extend(s for s in seqs if s not in found)
    if not found:
        raise DatasetError("no sequence paths given")
    return found


def _read_seqinfo(seq: Path, ini: Path) -> SequenceInfo:
    try:
        text = ini.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as e:
        raise DatasetError(f"{ini}: cannot read: {e}") from e
    values: dict[str, tuple[str, int]] = {}
    section = None
    for lineno, raw in enumerate(text.split("\n"), start=1):
        line = raw.strip()
        if not line or line[0] in "#;":
            continue
        if line.startswith("[") and line.endswith("]"):
            section = line[1:-1].strip()
        elif "=" in line:
            key, value = (s.strip() for s in line.split("=", 1))
            if section == "Sequence":
                if key in values:
                    raise DatasetError(f"{ini}:{lineno}: duplicate key {key!r}")
                values[key] = (value, lineno)
        else:
            raise DatasetError(f"{ini}:{lineno}: expected '[section]' or 'key=value', got {line!r}")
    missing = [k for k in _SEQINFO_KEYS if k not in values]
    if missing:
        raise DatasetError(f"{ini}: missing key(s) {', '.join(missing)} in [Sequence]")

    def number(key: str, kind: type) -> float | int:
        value, lineno = values[key]
        try:
            n = kind(value)
        except ValueError:
            raise DatasetError(f"{ini}:{lineno}: {key}={value!r} is not {'an integer' if kind is int else 'a number'}") from None
        if not (np.isfinite(n) and n > 0):
            raise DatasetError(f"{ini}:{lineno}: {key}={value!r} must be positive")
        return n

    im_ext = values["imExt"][0]
    info = SequenceInfo(
        name=values["name"][0], path=seq, frame_rate=float(number("frameRate", float)),
        length=int(number("seqLength", int)), width=int(number("imWidth", int)),
        height=int(number("imHeight", int)), im_dir=values["imDir"][0],
        im_ext=im_ext if im_ext.startswith(".") else "." + im_ext,
    )
    count = len(_images(seq, info.im_dir, info.im_ext, ini))
    if count != info.length:
        raise DatasetError(f"{ini}:{values['seqLength'][1]}: seqLength={info.length} but "
                           f"{seq / info.im_dir} holds {count} '{info.im_ext}' images")
    return info


def _images(seq: Path, im_dir: str, im_ext: str | None, source: Path) -> list[str]:
    d = seq / im_dir
    if not d.is_dir():
        raise DatasetError(f"{source}: image folder {d} is missing")
    exts = (im_ext.lower(),) if im_ext else _IMAGE_EXTS
    return sorted(e.name for e in os.scandir(d) if e.is_file() and os.path.splitext(e.name)[1].lower() in exts)


def _infer_info(seq: Path, frame_rate: float) -> SequenceInfo:
    if not (seq / "img1").is_dir():
        raise DatasetError(f"{seq}: no seqinfo.ini and no img1/ image folder to infer the sequence from")
    names = _images(seq, "img1", None, seq)
    if not names:
        raise DatasetError(f"{seq / 'img1'}: no seqinfo.ini and no images to infer the sequence from")
    ext = os.path.splitext(names[0])[1]
    first = seq / "img1" / names[0]
    img = cv2.imread(str(first), cv2.IMREAD_COLOR)
    if img is None:
        raise DatasetError(f"{first}: cannot decode image")
    count = sum(1 for n in names if n.endswith(ext))
    return SequenceInfo(seq.name, seq, float(frame_rate), count, img.shape[1], img.shape[0], "img1", ext)


def _group(arr: np.ndarray, length: int) -> list[np.ndarray]:
    """Rows of ``arr`` per frame 1..length (index i holds frame i + 1)."""
    order = np.argsort(arr[:, 0], kind="stable")
    rows = arr[order]
    bounds = np.searchsorted(rows[:, 0], np.arange(1, length + 2), side="left")
    return [rows[bounds[i]:bounds[i + 1]] for i in range(length)]


class MOTSequence:
    """One MOTChallenge sequence: metadata, per-frame public detections, optional ground truth, images."""

    def __init__(self, info: SequenceInfo, detections: dict[int, Detections] | None,
                 ground_truth: dict[int, GroundTruth] | None) -> None:
        self._info, self._det, self._gt = info, detections, ground_truth

    @classmethod
    def open(cls, path: Path | str, default_frame_rate: float = DEFAULT_FRAME_RATE) -> MOTSequence:
        """Read ``seqinfo.ini`` (or infer size from the first image of ``img1/``, length from the image
        count and ``default_frame_rate`` in Hz when it is missing), ``det/det.txt`` and ``gt/gt.txt``."""
        seq = Path(path)
        if not seq.is_dir():
            raise DatasetError(f"{seq}: sequence folder not found")
        ini = seq / "seqinfo.ini"
        info = _read_seqinfo(seq, ini) if ini.is_file() else _infer_info(seq, default_frame_rate)
        det = gt = None
        if (seq / "det" / "det.txt").is_file():
            groups = _group(read_mot_file(seq / "det" / "det.txt", "det", info.length), info.length)
            det = {i + 1: Detections(g[:, 2:6].copy(), g[:, 6].copy()) for i, g in enumerate(groups)}
        if (seq / "gt" / "gt.txt").is_file():
            groups = _group(read_mot_file(seq / "gt" / "gt.txt", "gt", info.length), info.length)
            gt = {i + 1: GroundTruth(g[:, 1].astype(np.int64), g[:, 2:6].copy(), g[:, 6] != 0)
                  for i, g in enumerate(groups)}
        return cls(info, det, gt)

    @property
    def info(self) -> SequenceInfo:
        return self._info

    @property
    def detections(self) -> dict[int, Detections]:
        """Public detections for every frame 1..length (empty arrays where det.txt has no rows)."""
        if self._det is None:
            raise DatasetError(f"{self._info.path / 'det' / 'det.txt'}: detection file is missing")
        return self._det

    @property
    def ground_truth(self) -> dict[int, GroundTruth] | None:
        """Ground truth for every frame 1..length, or None when gt/gt.txt is absent."""
        return self._gt

    def frames(self) -> range:
        return range(1, self._info.length + 1)

    def image_path(self, frame: int) -> Path:
        if not 1 <= frame <= self._info.length:
            raise DatasetError(f"{self._info.path}: frame {frame} outside 1..{self._info.length}")
        return self._info.path / self._info.im_dir / f"{frame:06d}{self._info.im_ext}"

    def read_image(self, frame: int) -> np.ndarray:
        """The frame as a BGR uint8 (H, W, 3) image; DatasetError naming the file if it cannot be read."""
        p = self.image_path(frame)
        if not p.is_file():
            raise DatasetError(f"{p}: image file is missing")
        img = cv2.imread(str(p), cv2.IMREAD_COLOR)
        if img is None:
            raise DatasetError(f"{p}: cannot decode image")
        return img
