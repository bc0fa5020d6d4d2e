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
import sys
import threading
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import cv2
import numpy as np

from stmot_ros.core.detection import Detections
from stmot_ros.errors import DatasetError, ImageError
from stmot_ros.textfile import write_text_atomic

MotKind = Literal["det", "gt", "results"]
_MIN_COLUMNS = {"det": 7, "gt": 6, "results": 7}
_SEQINFO_KEYS = ("name", "imDir", "frameRate", "seqLength", "imWidth", "imHeight", "imExt")
_IMAGE_EXTS = (".jpg", ".jpeg", ".png", ".bmp")
DEFAULT_FRAME_RATE = 30.0  # Hz, assumed for a sequence folder without seqinfo.ini when no frame rate is given
# libjpeg's reports of damaged data (libjpeg-turbo's wording): it decodes on and fills in what it lost
_CORRUPT_REPORTS = ("Corrupt JPEG data", "Premature end of JPEG file")
_DECODE_LOCK = threading.Lock()  # the decode's stderr redirection is process-wide: one decode at a time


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
    frame_rate_assumed: bool = False  # no seqinfo.ini and no frame rate given: frame_rate is DEFAULT_FRAME_RATE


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
    Rows the reader would reject (non-finite, frame < 1, w/h <= 0, ...) raise DatasetError.

    The file is written to a hidden temporary sibling, flushed to disk and moved into place with
    ``os.replace``, so a failed write leaves the previous file (or none), never a truncated one. Its mode is
    0666 less the umask, as for any file a program creates. A write that fails (no folder, no permission, disk
    full, ``path`` is a folder, a device or a FIFO) raises OutputError naming ``path`` and the reason."""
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
    write_text_atomic(path, text)


def _reason(e: OSError) -> str:
    return e.strerror or str(e)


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


def _infer_info(seq: Path, frame_rate: float | None) -> SequenceInfo:
    if not (seq / "img1").is_dir():
        raise DatasetError(f"{seq}: no seqinfo.ini and no img1/ image folder to infer the sequence from")
    names = _images(seq, "img1", None, seq)
    if not names:
        raise DatasetError(f"{seq / 'img1'}: no seqinfo.ini and no images to infer the sequence from")
    ext = os.path.splitext(names[0])[1]
    img = read_image_file(seq / "img1" / names[0])
    count = sum(1 for n in names if n.endswith(ext))
    rate = DEFAULT_FRAME_RATE if frame_rate is None else float(frame_rate)
    return SequenceInfo(seq.name, seq, rate, count, img.shape[1], img.shape[0], "img1", ext,
                        frame_rate_assumed=frame_rate is None)


MOT_CLASS = "pedestrian"
"""The class of MOTChallenge detections without ``det/classes.txt`` (MOT15's 2D benchmark is of pedestrians),
as the bag conversion labels them by default."""


def _read_classes(path: Path, rows: int) -> np.ndarray:
    """The class id of every ``det.txt`` row: from ``det/classes.txt`` (one per non-blank line, in the same
    order; written by ``stmot synth``), else :data:`MOT_CLASS` for all. DatasetError when the counts differ."""
    if not path.is_file():
        return np.full(rows, MOT_CLASS, dtype=object)
    try:
        names = [line.strip() for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
    except (OSError, UnicodeDecodeError) as exc:
        raise DatasetError(f"{path}: cannot read: {exc}") from None
    if len(names) != rows:
        raise DatasetError(f"{path}: {len(names)} class ids for the {rows} rows of det.txt (one line per row)")
    return np.array(names, dtype=object)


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
    def open(cls, path: Path | str, default_frame_rate: float | None = None) -> MOTSequence:
        """Read ``seqinfo.ini``, ``det/det.txt`` and ``gt/gt.txt``.

        Without ``seqinfo.ini`` the size comes from the first image of ``img1/``, the length from the image
        count and the frame rate from ``default_frame_rate`` (Hz); when that is None too, the frame rate is
        :data:`DEFAULT_FRAME_RATE` and ``info.frame_rate_assumed`` is True, for the caller to refuse or warn."""
        seq = Path(path)
        if not seq.is_dir():
            raise DatasetError(f"{seq}: sequence folder not found")
        ini = seq / "seqinfo.ini"
        info = _read_seqinfo(seq, ini) if ini.is_file() else _infer_info(seq, default_frame_rate)
        det = gt = None
        if (seq / "det" / "det.txt").is_file():
            rows = read_mot_file(seq / "det" / "det.txt", "det", info.length)
            labels = _read_classes(seq / "det" / "classes.txt", len(rows))
            # the row index rides along as a last column, to pick each row's class after grouping
            groups = _group(np.column_stack([rows, np.arange(len(rows))]), info.length)
            det = {i + 1: Detections(g[:, 2:6].copy(), g[:, 6].copy(), labels[g[:, -1].astype(np.int64)])
                   for i, g in enumerate(groups)}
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
        return read_image_file(self.image_path(frame))


def read_image_file(path: Path) -> np.ndarray:
    """The image file ``path`` as a BGR uint8 (H, W, 3) image (:func:`decode_image`). DatasetError naming the
    file when it is missing or unreadable, ImageError when it is truncated, corrupt or undecodable."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise DatasetError(f"{path}: image file is missing") from None
    except OSError as e:
        raise DatasetError(f"{path}: cannot read image: {_reason(e)}") from None
    return decode_image(data, path)


def decode_image(data: bytes | bytearray | memoryview, source: Path | str) -> np.ndarray:
    """Decode an image file's bytes (JPEG, PNG, ... as OpenCV reads them) into BGR uint8 (H, W, 3).

    ImageError naming ``source`` when the file cannot be decoded, when a JPEG does not end with its
    end-of-image marker (truncated: libjpeg would fill the rest in grey), and when libjpeg reports damaged
    data while decoding ("Corrupt JPEG data: ...", "Premature end of JPEG file"). libjpeg reports those as
    warnings on stderr only and decodes on, and OpenCV passes nothing on, so the decode runs with stderr
    redirected to a pipe (:func:`_imdecode_reporting`). Not detected: damage that still decodes in step (a
    flipped bit in a coefficient, bytes that happen to form valid codes): a JPEG carries no checksum.
    """
    view = memoryview(data)
    if view[:2] == b"\xff\xd8" and view[-2:] != b"\xff\xd9":
        raise ImageError(f"{source}: truncated JPEG (no end-of-image marker)")
    img, printed = _imdecode_reporting(np.frombuffer(view, np.uint8))
    lines = [line.decode("utf-8", "replace").strip() for line in printed.splitlines() if line.strip()]
    if img is None:
        raise ImageError(f"{source}: cannot decode image" + (f" ({lines[0]})" if lines else ""))
    damage = [line for line in lines if line.startswith(_CORRUPT_REPORTS)]
    if damage:
        raise ImageError(f"{source}: corrupt image data ({damage[0]})")
    if printed:  # other messages of the codecs are not this function's to swallow
        os.write(2, printed)
    return img


def _imdecode_reporting(buf: np.ndarray) -> tuple[np.ndarray | None, bytes]:
    """``cv2.imdecode(buf, IMREAD_COLOR)`` and what the codecs printed on stderr meanwhile (at most 64 KiB).
    Without a usable stderr the decode runs unobserved."""
    with _DECODE_LOCK:
        sys.stderr.flush()  # text Python still buffers must not end up in the pipe
        try:
            saved = os.dup(2)
        except OSError:
            return cv2.imdecode(buf, cv2.IMREAD_COLOR), []
        r, w = os.pipe()
        try:
            os.set_blocking(r, False)
            os.set_blocking(w, False)  # a flood of messages is cut, never blocks the decoder
            os.dup2(w, 2)
            try:
                img = cv2.imdecode(buf, cv2.IMREAD_COLOR)
            finally:
                os.dup2(saved, 2)
            try:
                printed = os.read(r, 1 << 16)
            except BlockingIOError:
                printed = b""
        finally:
            for fd in (r, w, saved):
                os.close(fd)
    return img, printed
