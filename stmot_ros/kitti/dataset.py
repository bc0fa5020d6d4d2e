"""Reading a KITTI tracking folder: sequences, ground truth (``label_02``), calibration, poses, detections.

Layout of a KITTI tracking root (the ``training`` half; every folder but ``calib/`` is optional)::

    calib/<seq>.txt                       P0..P3, R0_rect/R_rect, Tr_velo_to_cam, ... (one "KEY: 12 numbers" a line)
    label_02/<seq>.txt                    ground truth, space separated, 17 columns (see :class:`KittiLabels`)
    poses/<seq>.txt                       line i = frame i: the row-major 3x4 ``T_world_cam2`` (12 numbers, metres)
    det/<detector>/<Car|Pedestrian|Cyclist>/<seq>.txt
                                          comma separated ``frame,type,x1,y1,x2,y2,score[,h,w,l,x,y,z,ry,alpha]``,
                                          type 1 Pedestrian, 2 Car, 3 Cyclist (the AB3DMOT layout)

The sequences are the ``calib/*.txt`` files; a sequence must then have its file in every one of the other
folders that exists. **Frames are 0-based**, as in KITTI (frame i is line i of the poses file). The tracker
and MOTChallenge code count frames from 1: tracker frame = KITTI frame + 1 (:meth:`KittiSequence.tracker_frame`,
:meth:`KittiSequence.kitti_frame`), and :func:`stmot_ros.kitti.results.KittiTracks.from_mot_rows` converts back.

The number of frames is the number of poses when ``poses/`` exists, else the last labelled frame + 1, else the
last detected frame + 1 (trailing frames with neither cannot be seen then). Boxes are float64 (N, 4) **tlwh**
pixels: (x1, y1, x2 - x1, y2 - y1), the same pixel convention as TrackEval's x0y0x1y1 IoU (no +1).

Image size: no KITTI file holds it. It is taken, in this order, from the ``image_size`` argument, from
:data:`IMAGE_SIZES` (the KITTI release, keyed by training sequence), from the P2 intrinsics of the calibration
days whose image size is known (:data:`_P2_IMAGE_SIZES`), or is :data:`FALLBACK_IMAGE_SIZE` (1242x375, the
size of most KITTI images); :attr:`KittiSequence.image_size_source` says which.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Mapping

import numpy as np

from stmot_ros.core.detection import Detections
from stmot_ros.kitti.errors import KittiError

FRAME_RATE = 10.0  # Hz, every KITTI sequence
KITTI_CLASSES: tuple[str, ...] = ("car", "pedestrian", "cyclist")
"""The detector classes, lowercase, as :class:`KittiDetections` names them."""
DET_TYPE_CODES: dict[int, str] = {1: "pedestrian", 2: "car", 3: "cyclist"}
"""Column 2 of a detection file (AB3DMOT's codes) -> class name."""
LABEL_TYPES: tuple[str, ...] = ("Car", "Van", "Truck", "Pedestrian", "Person_sitting", "Cyclist", "Tram", "Misc",
                                "DontCare")
"""The ``type`` values a ``label_02`` file may hold."""
FALLBACK_IMAGE_SIZE: tuple[int, int] = (1242, 375)
"""(width, height) px of a sequence whose size is neither given, nor in :data:`IMAGE_SIZES`, nor known from P2."""
IMAGE_SIZES: dict[str, tuple[int, int]] = {
    # the README's table (KITTI release), checked against P2 below
    "0000": (1242, 375), "0002": (1242, 375), "0003": (1242, 375), "0004": (1242, 375), "0005": (1242, 375),
    "0007": (1242, 375), "0009": (1242, 375), "0011": (1242, 375), "0017": (1224, 370), "0020": (1241, 376),
    # MOTChallenge 2015's KITTI-13, KITTI-16 and KITTI-19 are these training sequences, at these sizes
    "0013": (1242, 375), "0016": (1224, 370), "0019": (1238, 374),
    # 0001, 0006, 0008, 0010, 0012, 0014, 0015, 0018: not known here; P2 or the fallback decide
}
"""(width, height) px of KITTI tracking training sequences, from the KITTI release."""
# fx of P2 (px) of a KITTI recording day -> the image size of that day's rectified images. Only the days seen
# in the shared data, where the README's table confirms the size: 2011_09_26, 2011_09_28 and 2011_10_03.
_P2_IMAGE_SIZES: tuple[tuple[float, tuple[int, int]], ...] = (
    (721.5377, (1242, 375)), (707.0493, (1224, 370)), (718.856, (1241, 376)))
_DET_FOLDERS = {"car": "car", "pedestrian": "pedestrian", "cyclist": "cyclist"}

ImageSizeSource = Literal["given", "table", "calib", "fallback"]


@dataclass(frozen=True, eq=False)
class KittiDetections:
    """Detections of one frame: ``boxes`` (N, 4) float64 tlwh px, ``scores`` (N,) float64 raw detector scores
    (PointRCNN logits, about -1..16), ``classes`` (N,) str, lowercase ``car``/``pedestrian``/``cyclist``."""

    boxes: np.ndarray
    scores: np.ndarray
    classes: np.ndarray

    @staticmethod
    def empty() -> KittiDetections:
        return KittiDetections(np.zeros((0, 4)), np.zeros(0), np.zeros(0, dtype="<U10"))

    def __len__(self) -> int:
        return len(self.scores)

    def labelled(self, classes: tuple[str, ...] | None = None) -> Detections:
        """The detections of ``classes`` (default all) as the tracker's labelled
        :class:`~stmot_ros.core.detection.Detections` (class ids as labels)."""
        keep = np.ones(len(self), dtype=bool) if classes is None else np.isin(self.classes, classes)
        return Detections(self.boxes[keep], self.scores[keep], self.classes[keep].astype(object))

    def of_class(self, cls: str) -> Detections:
        """The detections of class ``cls`` as the tracker's :class:`~stmot_ros.core.detection.Detections`."""
        keep = self.classes == cls
        return Detections(self.boxes[keep], self.scores[keep])


@dataclass(frozen=True, eq=False)
class KittiLabels:
    """Every ``label_02`` row of a sequence, in file order (N rows).

    ``frames`` (N,) int64 0-based; ``track_ids`` (N,) int64 (-1 for DontCare); ``types`` (N,) str as written
    (``Car``, ``Van``, ..., ``DontCare``); ``truncated`` (N,) float64 (0, 1, 2; -1 for DontCare); ``occluded``
    (N,) int64 (0..3; -1); ``alpha`` (N,) rad; ``boxes`` (N, 4) float64 tlwh px of camera 2; ``dimensions``
    (N, 3) h, w, l m; ``locations`` (N, 3) x, y, z m in camera-2 axes (bottom centre of the 3D box);
    ``rotation_y`` (N,) rad. ``lines`` (N,) int64: the 1-based line of each row in the file.
    """

    frames: np.ndarray
    track_ids: np.ndarray
    types: np.ndarray
    truncated: np.ndarray
    occluded: np.ndarray
    alpha: np.ndarray
    boxes: np.ndarray
    dimensions: np.ndarray
    locations: np.ndarray
    rotation_y: np.ndarray
    lines: np.ndarray

    def __len__(self) -> int:
        return len(self.frames)

    def select(self, mask: np.ndarray) -> KittiLabels:
        """The rows where ``mask`` (boolean or index array) holds."""
        return KittiLabels(*(getattr(self, f)[mask] for f in self.__dataclass_fields__))

    def num_tracks(self, label_type: str) -> int:
        """Number of distinct track ids (>= 0) of ``label_type`` (case-insensitive, e.g. ``car``)."""
        keep = (np.char.lower(self.types.astype(str)) == label_type.lower()) & (self.track_ids >= 0)
        return len(np.unique(self.track_ids[keep]))


@dataclass(frozen=True, eq=False)
class KittiSequence:
    """One KITTI tracking sequence.

    ``num_frames`` frames 0..num_frames-1 at :data:`FRAME_RATE` Hz; ``width``/``height`` px and where they came
    from (``image_size_source``); ``p2`` the 3x4 projection matrix of camera 2 (rectified, no distortion);
    ``calibration`` every matrix of the calib file by key (``P0``..``P3`` 3x4, ``R0_rect`` 3x3, ...);
    ``poses`` (num_frames, 3, 4) ``T_world_cam2`` (metres, KITTI camera axes) or None without ``poses/``;
    ``detections`` one :class:`KittiDetections` per frame or None without ``det/``; ``detector`` its folder
    name; ``dropped_detections`` the number of detections with zero width or height that were left out;
    ``labels`` the ground truth or None without ``label_02/``.
    """

    name: str
    root: Path
    num_frames: int
    width: int
    height: int
    image_size_source: ImageSizeSource
    p2: np.ndarray
    calibration: dict[str, np.ndarray]
    poses: np.ndarray | None
    detections: tuple[KittiDetections, ...] | None
    detector: str | None
    dropped_detections: int
    labels: KittiLabels | None
    frame_rate: float = FRAME_RATE

    @property
    def fx(self) -> float:
        return float(self.p2[0, 0])

    @property
    def fy(self) -> float:
        return float(self.p2[1, 1])

    @property
    def cx(self) -> float:
        return float(self.p2[0, 2])

    @property
    def cy(self) -> float:
        return float(self.p2[1, 2])

    @property
    def intrinsics(self) -> np.ndarray:
        """The 3x3 camera matrix K (fx 0 cx / 0 fy cy / 0 0 1) of camera 2, px."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def label_file(self) -> Path:
        return self.root / "label_02" / f"{self.name}.txt"

    def frames(self) -> range:
        """KITTI frames 0..num_frames-1."""
        return range(self.num_frames)

    @staticmethod
    def tracker_frame(kitti_frame: int) -> int:
        """The tracker's 1-based frame of a 0-based KITTI frame."""
        return kitti_frame + 1

    @staticmethod
    def kitti_frame(tracker_frame: int) -> int:
        """The 0-based KITTI frame of the tracker's 1-based frame."""
        return tracker_frame - 1

    def detection_counts(self) -> dict[str, int]:
        """Detections per class over the sequence (after dropping degenerate boxes)."""
        if self.detections is None:
            return {c: 0 for c in KITTI_CLASSES}
        classes = np.concatenate([d.classes for d in self.detections]) if self.detections else np.zeros(0)
        return {c: int((classes == c).sum()) for c in KITTI_CLASSES}


def _read_lines(path: Path) -> list[tuple[int, str]]:
    """The non-blank lines of ``path`` with their 1-based numbers; KittiError naming the file when unreadable."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise KittiError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise KittiError(f"{path}: cannot read: {e}") from None
    return [(i + 1, s) for i, s in enumerate(line.strip() for line in text.split("\n")) if s]


def _numbers(path: Path, lineno: int, fields: list[str], what: str) -> list[float]:
    try:
        out = [float(f) for f in fields]
    except ValueError:
        bad = next(f for f in fields if not _is_float(f))
        raise KittiError(f"{path}:{lineno}: {what} value {bad!r} is not a number") from None
    if not all(map(math.isfinite, out)):
        bad = next(f for f, v in zip(fields, out) if not math.isfinite(v))
        raise KittiError(f"{path}:{lineno}: {what} value {bad!r} is not finite")
    return out


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _integer(path: Path, lineno: int, value: str, what: str) -> int:
    try:
        f = float(value)
    except ValueError:
        raise KittiError(f"{path}:{lineno}: {what} {value!r} is not a number") from None
    if not math.isfinite(f) or f != round(f):
        raise KittiError(f"{path}:{lineno}: {what} {value!r} is not an integer")
    return int(f)


def read_calibration(path: Path | str) -> dict[str, np.ndarray]:
    """Every matrix of a KITTI calib file by key (a trailing ``:`` of the key dropped): 12 numbers -> 3x4,
    9 -> 3x3, else as read. KittiError naming the file (and line) when unreadable, malformed or without P2."""
    path = Path(path)
    calib: dict[str, np.ndarray] = {}
    for lineno, line in _read_lines(path):
        key, *values = line.split()
        vals = np.array(_numbers(path, lineno, values, key.rstrip(":")), dtype=np.float64)
        shape = {12: (3, 4), 9: (3, 3)}.get(len(vals), vals.shape)
        calib[key.rstrip(":")] = vals.reshape(shape)
    p2 = calib.get("P2")
    if p2 is None:
        raise KittiError(f"{path}: no P2 (projection matrix of camera 2) in the calibration file")
    if p2.shape != (3, 4):
        raise KittiError(f"{path}: P2 has {p2.size} numbers, expected 12 (a 3x4 matrix)")
    if not (p2[0, 0] > 0 and p2[1, 1] > 0):
        raise KittiError(f"{path}: P2 has fx={p2[0, 0]:g}, fy={p2[1, 1]:g}; both must be > 0")
    return calib


def read_poses(path: Path | str) -> np.ndarray:
    """The (N, 3, 4) ``T_world_cam2`` of a poses file (line i = frame i, 12 row-major numbers, metres). KittiError
    naming ``file:line`` for a line without 12 finite numbers or whose rotation is not orthonormal (1e-3)."""
    path = Path(path)
    numbered = _read_lines(path)
    if not numbered:
        raise KittiError(f"{path}: no poses in the file")
    values = []
    for lineno, line in numbered:
        fields = line.split()
        if len(fields) != 12:
            raise KittiError(f"{path}:{lineno}: pose has {len(fields)} numbers, expected 12 (a row-major 3x4 matrix)")
        values.append(_numbers(path, lineno, fields, "pose"))
    poses = np.array(values, dtype=np.float64).reshape(-1, 3, 4)
    rot = poses[:, :, :3]
    bad = (np.abs(rot @ rot.transpose(0, 2, 1) - np.eye(3)).max(axis=(1, 2)) > 1e-3) | (np.linalg.det(rot) < 0)
    if bad.any():
        raise KittiError(f"{path}:{numbered[int(np.argmax(bad))][0]}: pose rotation is not a rotation matrix "
                         "(not orthonormal, or a reflection)")
    return poses


def read_labels(path: Path | str, num_frames: int | None = None) -> KittiLabels:
    """The rows of a ``label_02`` file (see :class:`KittiLabels`; extra columns after the 17th are ignored).

    KittiError naming ``file:line`` for fewer than 17 columns, an unknown type, non-numeric or non-finite values,
    a non-integer or negative frame (or one >= ``num_frames``), a track id < -1, x2 < x1 or y2 < y1, or a
    (frame, track id) pair that repeats (TrackEval refuses those)."""
    path = Path(path)
    cols: list[list] = [[] for _ in range(8)]
    seen: dict[tuple[int, int], int] = {}
    for lineno, line in _read_lines(path):
        f = line.split()
        if len(f) < 17:
            raise KittiError(f"{path}:{lineno}: label row has {len(f)} columns, expected 17 "
                             "(frame id type truncated occluded alpha x1 y1 x2 y2 h w l x y z ry)")
        frame = _integer(path, lineno, f[0], "frame")
        tid = _integer(path, lineno, f[1], "track id")
        if frame < 0 or (num_frames is not None and frame >= num_frames):
            raise KittiError(f"{path}:{lineno}: frame {frame} outside the sequence's frames 0..{num_frames - 1}"
                             if num_frames is not None else f"{path}:{lineno}: frame {frame} is < 0")
        if tid < -1:
            raise KittiError(f"{path}:{lineno}: track id {tid} is < -1")
        if f[2] not in LABEL_TYPES:
            raise KittiError(f"{path}:{lineno}: unknown type {f[2]!r} (expected one of {', '.join(LABEL_TYPES)})")
        v = _numbers(path, lineno, f[3:17], "label")
        if v[5] < v[3] or v[6] < v[4]:
            raise KittiError(f"{path}:{lineno}: box ({v[3]:g}, {v[4]:g}, {v[5]:g}, {v[6]:g}) has x2 < x1 or y2 < y1")
        if tid >= 0:
            if (frame, tid) in seen:
                raise KittiError(f"{path}:{lineno}: track id {tid} appears twice in frame {frame} "
                                 f"(also line {seen[frame, tid]})")
            seen[frame, tid] = lineno
        for c, x in zip(cols, (frame, tid, f[2], v[0:3], v[3:7], v[7:10], v[10:14], lineno)):
            c.append(x)
    n = len(cols[0])
    head = np.array(cols[3], dtype=np.float64).reshape(n, 3)
    box = np.array(cols[4], dtype=np.float64).reshape(n, 4)
    box[:, 2:] -= box[:, :2]
    loc = np.array(cols[6], dtype=np.float64).reshape(n, 4)
    return KittiLabels(
        frames=np.array(cols[0], dtype=np.int64), track_ids=np.array(cols[1], dtype=np.int64),
        types=np.array(cols[2], dtype="<U14"), truncated=head[:, 0], occluded=head[:, 1].astype(np.int64),
        alpha=head[:, 2], boxes=box, dimensions=np.array(cols[5], dtype=np.float64).reshape(n, 3),
        locations=loc[:, :3], rotation_y=loc[:, 3], lines=np.array(cols[7], dtype=np.int64))


def read_detection_file(path: Path | str, cls: str | None = None,
                        num_frames: int | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """One detection file: ``frames (M,) int64 0-based, boxes (M, 4) tlwh px, scores (M,) raw, classes (M,)
    str`` of its rows but those whose box has zero width or height, and the number of such rows dropped.

    KittiError naming ``file:line`` for fewer than 7 columns, non-numeric or non-finite values, a frame that is
    not an integer, < 0 or >= ``num_frames``, an unknown type code, a type other than ``cls`` (the class folder
    the file is in), or x2 < x1 or y2 < y1."""
    path = Path(path)
    numbered = _read_lines(path)
    if not numbered:
        return np.zeros(0, np.int64), np.zeros((0, 4)), np.zeros(0), np.zeros(0, "<U10"), 0
    try:  # fast path; a short row or a bad field is then found line by line, to name it
        rows = np.loadtxt([s for _, s in numbered], delimiter=",", usecols=range(7), ndmin=2, comments=None)
        if not np.isfinite(rows).all():
            raise ValueError("non-finite")
    except ValueError:
        rows = np.zeros((len(numbered), 7))
        for i, (lineno, line) in enumerate(numbered):
            f = line.split(",")
            if len(f) < 7:
                raise KittiError(f"{path}:{lineno}: detection row has {len(f)} columns, expected at least 7 "
                                 "(frame,type,x1,y1,x2,y2,score)") from None
            rows[i] = _numbers(path, lineno, f[:7], "detection")
    linenos = np.array([n for n, _ in numbered])

    def fail(bad: np.ndarray, what: str) -> None:
        if bad.any():
            i = int(np.argmax(bad))
            raise KittiError(f"{path}:{linenos[i]}: {what} (row: {', '.join(f'{v:g}' for v in rows[i])})")

    frame, code = rows[:, 0], rows[:, 1]
    fail(frame != np.round(frame), "frame is not an integer")
    fail(frame < 0, "frame is < 0 (KITTI frames are 0-based)")
    if num_frames is not None:
        fail(frame >= num_frames, f"frame is >= the sequence's {num_frames} frames")
    fail(~np.isin(code, list(DET_TYPE_CODES)), "type is not 1 (Pedestrian), 2 (Car) or 3 (Cyclist)")
    classes = np.array([DET_TYPE_CODES[int(c)] for c in code], dtype="<U10")
    if cls is not None:
        fail(classes != cls, f"type is not that of the class folder ({cls})")
    boxes = rows[:, 2:6].copy()
    boxes[:, 2:] -= boxes[:, :2]
    fail((boxes[:, 2] < 0) | (boxes[:, 3] < 0), "box has x2 < x1 or y2 < y1")
    keep = (boxes[:, 2] > 0) & (boxes[:, 3] > 0)
    return frame[keep].astype(np.int64), boxes[keep], rows[keep, 6].copy(), classes[keep], int((~keep).sum())


def _read_detections(seq: str, folder: Path, num_frames: int) -> tuple[tuple[KittiDetections, ...], int]:
    """Per-frame detections of ``seq`` from every class folder of the detector ``folder``."""
    parts, dropped = [], 0
    class_dirs = {p.name.lower(): p for p in sorted(folder.iterdir()) if p.is_dir() and p.name.lower() in _DET_FOLDERS}
    if not class_dirs:
        raise KittiError(f"{folder}: no class folder (Car/, Pedestrian/ or Cyclist/) in the detector folder")
    for cls, d in class_dirs.items():
        f = d / f"{seq}.txt"
        if not f.is_file():
            raise KittiError(f"{f}: detection file of sequence {seq} not found")
        *arrays, n = read_detection_file(f, cls, num_frames)
        parts.append(arrays)
        dropped += n
    frames = np.concatenate([p[0] for p in parts])
    boxes, scores, classes = (np.concatenate([p[k] for p in parts]) for k in (1, 2, 3))
    order = np.argsort(frames, kind="stable")
    frames, boxes, scores, classes = frames[order], boxes[order], scores[order], classes[order]
    bounds = np.searchsorted(frames, np.arange(num_frames + 1))
    return tuple(KittiDetections(boxes[a:b], scores[a:b], classes[a:b])
                 for a, b in zip(bounds[:-1], bounds[1:])), dropped


def choose_detector(root: Path | str, detector: str | None = None) -> str | None:
    """The detector folder of ``root/det/``: ``detector`` when given (KittiError when absent), else the only one
    there; None when ``det/`` does not exist; KittiError when it holds none or several and none is chosen."""
    det = Path(root) / "det"
    if not det.is_dir():
        if detector is not None:
            raise KittiError(f"{det}: no detection folder, so detector {detector!r} cannot be used")
        return None
    names = sorted(p.name for p in det.iterdir() if p.is_dir())
    if detector is not None:
        if detector not in names:
            raise KittiError(f"{det / detector}: detector folder not found (there: {', '.join(names) or 'none'})")
        return detector
    if not names:
        raise KittiError(f"{det}: no detector folder in it (expected det/<detector>/<Class>/<seq>.txt)")
    if len(names) > 1:
        raise KittiError(f"{det}: several detector folders ({', '.join(names)}); choose one")
    return names[0]


def resolve_image_size(name: str, p2: np.ndarray,
               given: tuple[int, int] | None = None) -> tuple[int, int, ImageSizeSource]:
    """(width, height, source) of sequence ``name``: ``given``, else :data:`IMAGE_SIZES`, else the size of the
    recording day whose P2 fx this is (to 1e-3 px), else :data:`FALLBACK_IMAGE_SIZE`."""
    if given is not None:
        w, h = given
        if int(w) != w or int(h) != h or w <= 0 or h <= 0:
            raise KittiError(f"sequence {name}: image size {given!r} must be two positive integers (width, height)")
        return int(w), int(h), "given"
    if name in IMAGE_SIZES:
        return (*IMAGE_SIZES[name], "table")
    for fx, size in _P2_IMAGE_SIZES:
        if abs(float(p2[0, 0]) - fx) < 1e-3:
            return (*size, "calib")
    return (*FALLBACK_IMAGE_SIZE, "fallback")


def list_sequences(root: Path | str) -> list[str]:
    """The sequence names of a KITTI root (the stems of ``calib/*.txt``), sorted. KittiError naming the folder
    when ``root`` or ``root/calib`` is not a folder or holds no calib file."""
    root = Path(root)
    if not root.is_dir():
        raise KittiError(f"{root}: KITTI tracking folder not found")
    calib = root / "calib"
    if not calib.is_dir():
        raise KittiError(f"{calib}: calibration folder not found (a KITTI tracking folder holds calib/, label_02/, "
                         "poses/, det/)")
    names = sorted(p.stem for p in calib.glob("*.txt") if p.is_file())
    if not names:
        raise KittiError(f"{calib}: no <sequence>.txt calibration file")
    return names


def is_kitti_root(path: Path | str) -> bool:
    """True when ``path`` looks like a KITTI tracking folder (``calib/`` and ``label_02/`` or ``det/``)."""
    p = Path(path)
    return (p / "calib").is_dir() and ((p / "label_02").is_dir() or (p / "det").is_dir())


def open_sequence(root: Path | str, name: str, *, detector: str | None = None, with_detections: bool = True,
                  image_size_wh: tuple[int, int] | None = None) -> KittiSequence:
    """Read sequence ``name`` of ``root`` (see the module docstring); ``detector`` as :func:`choose_detector`."""
    root = Path(root)
    calib_file = root / "calib" / f"{name}.txt"
    if not calib_file.is_file():
        raise KittiError(f"{calib_file}: calibration file of sequence {name} not found")
    calib = read_calibration(calib_file)
    poses = None
    if (root / "poses").is_dir():
        poses = read_poses(root / "poses" / f"{name}.txt")
    det_name = choose_detector(root, detector) if with_detections else None
    labels = None
    if (root / "label_02").is_dir():
        labels = read_labels(root / "label_02" / f"{name}.txt", None if poses is None else len(poses))
    if poses is not None:
        num_frames = len(poses)
    elif labels is not None and len(labels):
        num_frames = int(labels.frames.max()) + 1
    elif det_name is not None:
        last = -1
        for d in (root / "det" / det_name).iterdir():
            if d.is_dir() and d.name.lower() in _DET_FOLDERS and (d / f"{name}.txt").is_file():
                fr = read_detection_file(d / f"{name}.txt", d.name.lower())[0]
                last = max(last, int(fr.max()) if len(fr) else -1)
        num_frames = last + 1
    else:
        num_frames = 0
    if num_frames < 1:
        raise KittiError(f"sequence {name} of {root}: no frames (no poses file, no labelled or detected frame)")
    detections, dropped = (None, 0) if det_name is None else _read_detections(name, root / "det" / det_name, num_frames)
    w, h, source = resolve_image_size(name, calib["P2"], image_size_wh)
    return KittiSequence(name=name, root=root, num_frames=num_frames, width=w, height=h, image_size_source=source,
                         p2=calib["P2"], calibration=calib, poses=poses, detections=detections, detector=det_name,
                         dropped_detections=dropped, labels=labels)


def find_kitti_sequences(root: Path | str, sequences: list[str] | None = None, *, detector: str | None = None,
                         with_detections: bool = True,
                         image_size: tuple[int, int] | Mapping[str, tuple[int, int]] | None = None
                         ) -> list[KittiSequence]:
    """Every sequence of the KITTI tracking folder ``root``, or those named in ``sequences`` (in that order).

    ``detector`` names the ``det/`` subfolder (default: the only one); ``with_detections=False`` skips ``det/``
    (for scoring). ``image_size`` is a (width, height) for every sequence or a mapping sequence -> (width,
    height); sequences it does not name get theirs as :func:`resolve_image_size` says. KittiError naming the missing
    folder, file or sequence, or the ``file:line`` that is malformed."""
    available = list_sequences(root)
    if sequences is None:
        names = available
    else:
        names = list(dict.fromkeys(str(s) for s in sequences))
        missing = [s for s in names if s not in available]
        if missing:
            raise KittiError(f"{Path(root) / 'calib'}: no sequence {', '.join(missing)} "
                             f"(there: {', '.join(available)})")
    if image_size is None or isinstance(image_size, Mapping):
        sizes = dict(image_size or {})
        return [open_sequence(root, n, detector=detector, with_detections=with_detections,
                              image_size_wh=sizes.get(n)) for n in names]
    return [open_sequence(root, n, detector=detector, with_detections=with_detections,
                          image_size_wh=tuple(image_size))  # type: ignore[arg-type]
            for n in names]
