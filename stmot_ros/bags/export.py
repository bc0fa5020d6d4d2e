"""``stmot export``: a Detection2DArray topic of a bag -> MOTChallenge rows, for ``stmot eval`` or any
MOTChallenge tool.

Each message's ``header.stamp`` gives its frame (:meth:`FrameClock.frame`: ``round((stamp - start) * fps)
+ 1``, start and rate from the bag; see :meth:`BagReader.frame_clock`), each Detection2D one row::

    frame,id,x,y,w,h,score,-1,-1,-1

with the box in tlwh pixels (from ``bbox`` centre and size), ``id`` the Detection2D ``id`` as an integer
(``""`` -> -1; ids that are not integers are numbered after the largest integer id, in order of first
appearance, and reported), ``score`` = ``results[0].hypothesis.score`` (1 when there are no results).
Numbers are written with up to 6 decimals, trailing zeros dropped, so integer MOT15 boxes come back as
written. Rows are sorted by frame, then id. The file is written atomically.

The bag may be of any format :class:`BagReader` reads (rosbag2 folder, lone ``.mcap`` / ``.db3`` file, ROS 1
``.bag``); without stmot's ``custom_data`` (a lone file, a ROS 1 bag, a bag rewritten by rosbags-convert), the
clock comes from the ``/camera/camera_info`` stamps, which gives the same frames for a bag of ``stmot convert``.

An incomplete recording (``custom_data`` ``stmot.complete: "false"``: a replay that did not finish, a bag
recovered by ``stmot reindex``; see :mod:`stmot_ros.bags.completeness`) is refused with its reason and how
many of the expected frames it holds, unless ``allow_incomplete``: then the rows are written, the result says
how many frames are missing, and the sidecar ``OUT.incomplete`` marks the file for ``stmot eval``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from msg_adapters.errors import AdapterError
from msg_adapters.vision import DETECTION_ARRAY, detection_array_rows
from stmot_ros.bags.completeness import Incomplete, incomplete_from, remove_sidecar, write_sidecar
from stmot_ros.bags.errors import BagError
from stmot_ros.bags.reader import BagReader, FrameClock
from stmot_ros.textfile import write_text_atomic


@dataclass(frozen=True)
class ExportResult:
    topic: str
    path: Path
    messages: int
    rows: int
    clock: FrameClock
    remapped_ids: dict[str, int] = field(default_factory=dict)
    incomplete: Incomplete | None = None  # set when an incomplete recording was exported (allow_incomplete)


def _fmt(v: float) -> str:
    s = f"{v:.6f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def read_topic_rows(bag: Path | str, topic: str, *, frame_rate: float | None = None, start_ns: int | None = None,
                    tolerance: float = 0.25) -> tuple[np.ndarray, int, FrameClock, dict[str, int]]:
    """(rows (N, 7) float64 frame, id, x, y, w, h, score sorted by frame then id; messages read; the clock;
    non-integer ids -> the numbers given to them). BagError names the topic and stamp of a bad message."""
    rows, count, clock, remap, _custom = _read_topic(bag, topic, frame_rate=frame_rate, start_ns=start_ns,
                                                     tolerance=tolerance)
    return rows, count, clock, remap


def read_recording_rows(bag: Path | str, topic: str, *, allow_incomplete: bool = False,
                        frame_rate: float | None = None, start_ns: int | None = None,
                        tolerance: float = 0.25) -> tuple[np.ndarray, int, FrameClock, dict[str, int],
                                                          Incomplete | None]:
    """:func:`read_topic_rows` plus the recording's completeness: BagError naming the bag, the reason and the
    frames present when it is incomplete and not ``allow_incomplete``."""
    rows, count, clock, remap, custom = _read_topic(bag, topic, frame_rate=frame_rate, start_ns=start_ns,
                                                    tolerance=tolerance)
    info = incomplete_from(custom, bag=bag, topic=topic, frames_present=count)
    if info is not None and not allow_incomplete:
        raise BagError(f"{bag}: an incomplete recording ({info.reason}): {info.counts()} on {topic}; pass "
                       f"--allow-incomplete to use it anyway")
    return rows, count, clock, remap, info


def _read_topic(bag: Path | str, topic: str, *, frame_rate: float | None, start_ns: int | None,
                tolerance: float) -> tuple[np.ndarray, int, FrameClock, dict[str, int], dict[str, str]]:
    with BagReader(bag) as reader:
        custom = reader.custom_data
        topics = reader.topics
        if topic not in topics:
            raise BagError(f"{bag}: no topic {topic} (topics: {', '.join(sorted(topics)) or 'none'})")
        if topics[topic][0] != DETECTION_ARRAY:
            raise BagError(f"{bag}: {topic} is {topics[topic][0]}, not {DETECTION_ARRAY}")
        clock = reader.frame_clock(frame_rate=frame_rate, start_ns=start_ns)
        frames_seen: dict[int, int] = {}
        parsed: list[tuple[int, list[str], np.ndarray, np.ndarray]] = []
        count = 0
        for _, msg in reader.messages(topic):
            count += 1
            try:
                rows = detection_array_rows(msg)
            except AdapterError as e:
                raise BagError(f"{bag}: {topic} message {count}: {e}") from e
            except AttributeError as e:  # another layout, e.g. ROS 1's vision_msgs 1.x (results[].score, no class_id)
                raise BagError(f"{bag}: {topic} message {count}: not a vision_msgs 4.x Detection2DArray: {e}") from e
            try:
                frame = clock.frame(rows.stamp_ns, tolerance)
            except ValueError as e:
                raise BagError(f"{bag}: {topic} message {count}: {e}") from e
            if frame in frames_seen:
                raise BagError(f"{bag}: {topic}: messages {frames_seen[frame]} and {count} both fall on frame "
                               f"{frame} (stamp {rows.stamp_ns} ns)")
            frames_seen[frame] = count
            scores = np.where(np.isnan(rows.scores), 1.0, rows.scores)
            parsed.append((frame, list(rows.ids), rows.boxes, scores))
    ints = [int(i) for _, ids, _, _ in parsed for i in ids if _is_int(i)]
    next_id = max(ints, default=0) + 1
    remap: dict[str, int] = {}
    out = []
    for frame, ids, boxes, scores in parsed:
        for ident, box, score in zip(ids, boxes.tolist(), scores.tolist()):
            if ident == "":
                num = -1
            elif _is_int(ident):
                num = int(ident)
            else:
                if ident not in remap:
                    remap[ident] = next_id
                    next_id += 1
                num = remap[ident]
            out.append((frame, num, *box, score))
    arr = np.array(out, dtype=np.float64).reshape(-1, 7)
    arr = arr[np.lexsort((arr[:, 1], arr[:, 0]))]
    tracked = arr[arr[:, 1] >= 0]
    if len(tracked) > 1:
        dup = (np.diff(tracked[:, 0]) == 0) & (np.diff(tracked[:, 1]) == 0)
        if dup.any():
            i = int(np.argmax(dup))
            raise BagError(f"{bag}: {topic}: id {int(tracked[i, 1])} appears twice in frame {int(tracked[i, 0])}")
    return arr, count, clock, remap, custom


def _is_int(s: str) -> bool:
    t = s[1:] if s[:1] in "+-" else s
    return t.isdigit() and t.isascii()


def write_rows(path: Path | str, rows: np.ndarray) -> None:
    """Write (N, 7) rows as ``frame,id,x,y,w,h,score,-1,-1,-1`` lines, atomically (temp file + rename)."""
    path = Path(path)
    text = "".join(f"{int(f)},{int(i)},{_fmt(x)},{_fmt(y)},{_fmt(w)},{_fmt(h)},{_fmt(s)},-1,-1,-1\n"
                   for f, i, x, y, w, h, s in rows.tolist())
    write_text_atomic(path, text)


def export_topic(bag: Path | str, topic: str, out: Path | str, *, frame_rate: float | None = None,
                 start_ns: int | None = None, tolerance: float = 0.25,
                 allow_incomplete: bool = False) -> ExportResult:
    """Export ``topic`` of ``bag`` to the MOTChallenge file ``out`` (see the module docstring)."""
    rows, count, clock, remap, info = read_recording_rows(bag, topic, allow_incomplete=allow_incomplete,
                                                          frame_rate=frame_rate, start_ns=start_ns,
                                                          tolerance=tolerance)
    # the marker before the rows, its removal after them: a failure in between leaves results taken as incomplete
    if info is not None:
        write_sidecar(out, info)
    write_rows(out, rows)
    if info is None:
        remove_sidecar(out)
    return ExportResult(topic, Path(out), count, len(rows), clock, remap, info)
