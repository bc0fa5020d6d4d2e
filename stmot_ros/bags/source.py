"""Opening a MOTChallenge sequence for conversion: strict (any problem is an error) or tolerant (problems
that belong to one frame mark that frame bad, to be skipped), and cheap checks of encoded images.

Strict opening is ``stmot_ros.mot15.MOTSequence.open`` as it is. Tolerant opening is used only when that
fails and ``skip_bad_frames`` is set: it reads ``seqinfo.ini`` without requiring the image count to match
``seqLength`` (a missing image then marks its frame bad), and re-runs ``read_mot_file`` with each rejected row
blanked out (line numbers stay those of the original file), marking that row's frame bad.

A sequence without ``seqinfo.ini`` is converted only with a frame rate given: the bag's stamps are made from
it, and a guessed rate would give a bag whose clock is silently wrong.
"""
from __future__ import annotations

import configparser
import os
import re
import struct
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stmot_ros.bags.errors import BagError
from stmot_ros.core.detection import Detections
from stmot_ros.errors import DatasetError
from stmot_ros.mot15 import GroundTruth, MOTSequence, SequenceInfo, read_image_file, read_mot_file

_IMAGE_EXTS = (".jpg", ".jpeg", ".png", ".bmp")
_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}
_PNG_SIG = b"\x89PNG\r\n\x1a\n"


@dataclass
class Source:
    """A sequence ready to convert: ``seq`` plus frames already known to be bad (frame -> reason naming
    file and line) and warnings that belong to no frame (``notes``)."""

    seq: MOTSequence
    bad_frames: dict[int, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def compressed_format(ext: str) -> str | None:
    """``"jpeg"`` / ``"png"`` for an image extension that can be passed through, else None."""
    e = ext.lower()
    return "jpeg" if e in (".jpg", ".jpeg") else "png" if e == ".png" else None


def image_size(data: bytes | bytearray | memoryview, fmt: str) -> tuple[int, int]:
    """(width, height) of the encoded image file ``data`` (all of it), from a JPEG's frame header or a PNG's
    IHDR, checking that the file is complete: it ends with the JPEG end-of-image marker / the PNG IEND chunk.
    Does not decode pixels. ValueError says what is wrong.

    Hand-made: the JPEG's marker segments are walked here, 2-3 us per MOT15 file. OpenCV reads a size only by
    decoding the whole image (1-3 ms at 640x480); Pillow's lazy ``Image.open``, the cheapest library reading
    of the header, takes 36-58 us per file, and a passthrough conversion took 21-29 % longer with it
    (TUD-Stadtmitte, ADL-Rundle-6, interleaved runs; docs/performance.md, Bag conversion)."""
    n = len(data)
    if fmt == "png":
        if data[:8] != _PNG_SIG or data[12:16] != b"IHDR" or n < 24:
            raise ValueError("not a PNG file (bad signature or IHDR)")
        if data[n - 8:n - 4] != b"IEND":
            raise ValueError("truncated PNG (no IEND chunk at the end)")
        return struct.unpack(">II", data[16:24])
    if data[:2] != b"\xff\xd8":
        raise ValueError("not a JPEG file (no start-of-image marker)")
    i = 2
    while True:
        while i + 1 < n and data[i] == 0xFF and data[i + 1] == 0xFF:
            i += 1  # fill bytes
        if i + 4 > n:
            raise ValueError("truncated JPEG (ends inside its headers)")
        if data[i] != 0xFF:
            raise ValueError(f"corrupt JPEG (bad marker at byte {i})")
        marker = data[i + 1]
        if marker == 0x01 or 0xD0 <= marker <= 0xD7:
            i += 2
            continue
        if marker in (0xD9, 0xDA):
            raise ValueError("corrupt JPEG (no frame header before the image data)")
        if marker in _SOF:
            if i + 9 > n:
                raise ValueError("truncated JPEG (ends inside its frame header)")
            height, width = struct.unpack(">HH", data[i + 5:i + 9])
            if data[n - 2:] != b"\xff\xd9":
                raise ValueError("truncated JPEG (no end-of-image marker)")
            return width, height
        i += 2 + ((data[i + 2] << 8) | data[i + 3])


def open_source(path: Path | str, *, skip_bad_frames: bool = False,
                default_frame_rate: float | None = None) -> Source:
    """Open a sequence folder; BagError (naming file and line) for anything wrong in strict mode, and for a
    folder without ``seqinfo.ini`` when ``default_frame_rate`` (Hz) is None."""
    path = Path(path)
    if default_frame_rate is None and path.is_dir() and not (path / "seqinfo.ini").is_file():
        raise BagError(f"{path / 'seqinfo.ini'}: missing, and the bag's stamps need the frame rate: "
                       "give it (--frame-rate)")
    try:
        seq = MOTSequence.open(path, default_frame_rate=default_frame_rate)
        seq.detections  # noqa: B018 - raises when det/det.txt is missing
        return Source(seq)
    except DatasetError as e:
        if not skip_bad_frames:
            raise BagError(str(e)) from e
        strict_error = e
    return _open_tolerant(path, default_frame_rate, strict_error)


def _open_tolerant(path: Path, default_frame_rate: float | None, strict_error: DatasetError) -> Source:
    info = _read_info(path, default_frame_rate)
    src = Source(MOTSequence(info, None, None))
    det_file, gt_file = path / "det" / "det.txt", path / "gt" / "gt.txt"
    if not det_file.is_file():
        raise BagError(str(strict_error)) from strict_error
    det_rows = _rows_tolerant(det_file, "det", info.length, src)
    gt_rows = _rows_tolerant(gt_file, "gt", info.length, src) if gt_file.is_file() else None
    det = {k: Detections(g[:, 2:6].copy(), g[:, 6].copy()) for k, g in _by_frame(det_rows, info.length).items()}
    gt = None if gt_rows is None else {
        k: GroundTruth(g[:, 1].astype(np.int64), g[:, 2:6].copy(), g[:, 6] != 0)
        for k, g in _by_frame(gt_rows, info.length).items()}
    src.seq = MOTSequence(info, det, gt)
    names = {e.name for e in os.scandir(path / info.im_dir)} if (path / info.im_dir).is_dir() else set()
    expected = {f"{k:06d}{info.im_ext}" for k in range(1, info.length + 1)}
    extra = sorted(n for n in names - expected if os.path.splitext(n)[1].lower() in _IMAGE_EXTS)
    if extra:
        src.notes.append(f"{path / info.im_dir}: {len(extra)} image(s) beyond seqLength={info.length} "
                         f"ignored (first: {extra[0]})")
    return src


def _read_info(path: Path, default_frame_rate: float | None) -> SequenceInfo:
    ini = path / "seqinfo.ini"
    if not ini.is_file():
        d = path / "img1"
        names = sorted(n for n in os.listdir(d) if os.path.splitext(n)[1].lower() in _IMAGE_EXTS) \
            if d.is_dir() else []
        if not names:
            raise BagError(f"{path}: no seqinfo.ini and no images in img1/ to infer the sequence from")
        ext = os.path.splitext(names[0])[1]
        try:
            img = read_image_file(d / names[0])
        except DatasetError as e:
            raise BagError(str(e)) from e
        nums = [int(n[:-len(ext)]) for n in names if n.endswith(ext) and n[:-len(ext)].isdigit()]
        length = max(nums) if nums else len(names)
        assert default_frame_rate is not None  # open_source refuses a folder without seqinfo.ini and rate
        return SequenceInfo(path.name, path, float(default_frame_rate), length, img.shape[1], img.shape[0],
                            "img1", ext)
    parser = configparser.ConfigParser(interpolation=None)
    parser.optionxform = str  # type: ignore[assignment,method-assign]
    try:
        parser.read_string(ini.read_text(encoding="utf-8-sig"), source=str(ini))
        s = parser["Sequence"]
        ext = s["imExt"]
        info = SequenceInfo(s["name"], path, float(s["frameRate"]), int(s["seqLength"]), int(s["imWidth"]),
                            int(s["imHeight"]), s["imDir"], ext if ext.startswith(".") else "." + ext)
    except (OSError, UnicodeDecodeError, configparser.Error, KeyError, ValueError) as e:
        raise BagError(f"{ini}: cannot read sequence info: {e}") from e
    if not (info.frame_rate > 0 and info.length > 0 and info.width > 0 and info.height > 0):
        raise BagError(f"{ini}: frameRate, seqLength, imWidth and imHeight must be positive")
    return info


def _rows_tolerant(path: Path, kind: str, length: int, src: Source) -> np.ndarray:
    """``read_mot_file`` that blanks each rejected line (marking its frame bad) and retries."""
    try:
        lines = path.read_text(encoding="utf-8-sig").split("\n")
    except (OSError, UnicodeDecodeError) as e:
        raise BagError(f"{path}: cannot read {kind} file: {e}") from e
    with tempfile.TemporaryDirectory(prefix="stmot-rows-") as tmp:
        shadow = Path(tmp) / path.name
        pattern = re.compile(rf"^{re.escape(str(shadow))}:(\d+): (.*)$", re.S)
        for _ in range(len(lines) + 1):
            shadow.write_text("\n".join(lines), encoding="utf-8")
            try:
                return read_mot_file(shadow, kind, length)  # type: ignore[arg-type]
            except DatasetError as e:
                m = pattern.match(str(e))
                if m is None:
                    raise BagError(str(e).replace(str(shadow), str(path))) from e
                lineno, reason = int(m.group(1)), m.group(2)
                where = f"{path}:{lineno}: {reason}"
                frame = _frame_of(lines[lineno - 1], length)
                if frame is None:
                    src.notes.append(f"{where}; row dropped (its frame is unknown or outside 1..{length})")
                else:
                    src.bad_frames.setdefault(frame, where)
                lines[lineno - 1] = ""
    raise BagError(f"{path}: too many bad rows")  # pragma: no cover - every retry blanks one line


def _frame_of(line: str, length: int) -> int | None:
    try:
        v = float(line.split(",", 1)[0])
    except ValueError:
        return None
    return int(v) if v == int(v) and 1 <= v <= length else None


def _by_frame(rows: np.ndarray, length: int) -> dict[int, np.ndarray]:
    order = np.argsort(rows[:, 0], kind="stable")
    rows = rows[order]
    bounds = np.searchsorted(rows[:, 0], np.arange(1, length + 2), side="left")
    return {k: rows[bounds[k - 1]:bounds[k]] for k in range(1, length + 1)}
