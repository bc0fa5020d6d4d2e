"""Tests of stmot_ros.mot15 on tiny generated sequences and on the shared MOT15 data."""
from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
import pytest

from stmot_ros.errors import DatasetError, ImageError, OutputError
from stmot_ros.mot15 import (
    DEFAULT_FRAME_RATE,
    Detections,
    GroundTruth,
    MOTSequence,
    SequenceInfo,
    decode_image,
    find_sequences,
    read_mot_file,
    write_mot_results,
)

SEQINFO = """[Sequence]
name={name}
imDir=img1
frameRate=25
seqLength={n}
imWidth=32
imHeight=24
imExt=.jpg
"""
DET = "1,-1,1,2,10,12,0.9,-1,-1,-1\n1,-1,5,6,7,8,0.5,-1,-1,-1\n3,-1,1.5,2.5,3.5,4.5,-0.25,-1,-1,-1\n"
GT = "1,1,1,2,10,12,1,-1,-1,-1\n3,1,2,3,10,12,1,-1,-1,-1\n3,2,4,4,5,5,0,-1,-1,-1\n"


def make_seq(root: Path, name: str = "SEQ", n: int = 3, seqinfo: str | None = SEQINFO,
             det: str | None = DET, gt: str | None = GT) -> Path:
    """A tiny sequence of ``n`` 32x24 JPEG frames."""
    seq = root / name
    (seq / "img1").mkdir(parents=True)
    for f in range(1, n + 1):
        img = np.full((24, 32, 3), 20 * f, np.uint8)
        assert cv2.imwrite(str(seq / "img1" / f"{f:06d}.jpg"), img)
    if seqinfo is not None:
        (seq / "seqinfo.ini").write_text(seqinfo.format(name=name, n=n))
    if det is not None:
        (seq / "det").mkdir()
        (seq / "det" / "det.txt").write_text(det)
    if gt is not None:
        (seq / "gt").mkdir()
        (seq / "gt" / "gt.txt").write_text(gt)
    return seq


# --- parsing correct files ---------------------------------------------------------------------------------

def test_open_reads_info_detections_and_ground_truth(tmp_path: Path) -> None:
    seq = MOTSequence.open(make_seq(tmp_path))
    assert seq.info == SequenceInfo("SEQ", tmp_path / "SEQ", 25.0, 3, 32, 24, "img1", ".jpg")
    assert seq.frames() == range(1, 4)
    det = seq.detections
    assert sorted(det) == [1, 2, 3]
    assert isinstance(det[1], Detections)
    np.testing.assert_array_equal(det[1].boxes, [[1, 2, 10, 12], [5, 6, 7, 8]])
    np.testing.assert_array_equal(det[1].scores, [0.9, 0.5])
    assert det[2].boxes.shape == (0, 4) and det[2].scores.shape == (0,)
    assert det[1].boxes.dtype == np.float64 and det[1].scores.dtype == np.float64
    np.testing.assert_array_equal(det[3].boxes, [[1.5, 2.5, 3.5, 4.5]])
    gt = seq.ground_truth
    assert gt is not None and sorted(gt) == [1, 2, 3]
    assert isinstance(gt[3], GroundTruth)
    assert gt[3].ids.dtype == np.int64 and gt[3].considered.dtype == bool
    np.testing.assert_array_equal(gt[3].ids, [1, 2])
    np.testing.assert_array_equal(gt[3].considered, [True, False])
    np.testing.assert_array_equal(gt[3].boxes, [[2, 3, 10, 12], [4, 4, 5, 5]])
    assert len(gt[2]) == 0 and gt[2].boxes.shape == (0, 4)


def test_detections_are_pedestrians_unless_classes_txt_names_each_row(tmp_path: Path) -> None:
    seq = MOTSequence.open(make_seq(tmp_path / "a"))
    assert seq.detections[1].labels.tolist() == ["pedestrian", "pedestrian"]
    unsorted = "3,-1,1,1,2,2,0.5,-1,-1,-1\n1,-1,1,2,10,12,0.9,-1,-1,-1\n\n1,-1,5,6,7,8,0.5,-1,-1,-1\n"
    path = make_seq(tmp_path / "b", det=unsorted)
    (path / "det" / "classes.txt").write_text("cyclist\ncar\n\npedestrian\n")  # a line per det.txt row
    det = MOTSequence.open(path).detections
    assert det[1].labels.tolist() == ["car", "pedestrian"] and det[3].labels.tolist() == ["cyclist"]
    np.testing.assert_array_equal(det[1].boxes, [[1, 2, 10, 12], [5, 6, 7, 8]])
    (path / "det" / "classes.txt").write_text("car\n")
    with pytest.raises(DatasetError, match=r"classes.txt: 1 class ids for the 3 rows of det.txt"):
        MOTSequence.open(path).detections


def test_ground_truth_absent_is_none(tmp_path: Path) -> None:
    assert MOTSequence.open(make_seq(tmp_path, gt=None)).ground_truth is None


def test_missing_det_file_errors_on_access(tmp_path: Path) -> None:
    seq = MOTSequence.open(make_seq(tmp_path, det=None))
    with pytest.raises(DatasetError, match="det.txt"):
        seq.detections


def test_unsorted_rows_blank_lines_crlf_and_six_column_gt(tmp_path: Path) -> None:
    p = tmp_path / "gt.txt"
    p.write_text("3,2,1,1,2,2\r\n\r\n1,5,1,1,2,2\r\n1,4,0,0,3,3,0,-1,-1,-1\n\n")
    arr = read_mot_file(p, "gt", num_frames=3)
    assert arr.shape == (3, 7)
    np.testing.assert_array_equal(arr[:, 6], [1, 1, 0])  # missing flag column means considered
    seq = MOTSequence.open(make_seq(tmp_path, gt="3,2,1,1,2,2\n1,5,1,1,2,2\n1,4,0,0,3,3\n"))
    np.testing.assert_array_equal(seq.ground_truth[1].ids, [5, 4])
    np.testing.assert_array_equal(seq.ground_truth[3].ids, [2])


def test_empty_file_gives_no_rows(tmp_path: Path) -> None:
    p = tmp_path / "det.txt"
    p.write_text("")
    assert read_mot_file(p, "det").shape == (0, 7)
    seq = MOTSequence.open(make_seq(tmp_path, det=""))
    assert all(len(d) == 0 for d in seq.detections.values())


# --- malformed files ---------------------------------------------------------------------------------------

GOOD = "1,-1,1,2,10,12,0.9,-1,-1,-1\n"
MALFORMED = [
    ("det", "1,-1,1,2,10,12\n", "columns"),
    ("results", "1,3,1,2,10,12\n", "columns"),
    ("gt", "1,3,1,2,10\n", "columns"),
    ("det", "1,-1,1,abc,10,12,0.9,-1,-1,-1\n", "not a number"),
    ("det", "1,-1,1,,10,12,0.9,-1,-1,-1\n", "not a number"),
    ("det", "1,-1,1,2,nan,12,0.9,-1,-1,-1\n", "non-finite"),
    ("det", "1,-1,1,2,10,12,inf,-1,-1,-1\n", "non-finite"),
    ("det", "1,-1,1,2,0,12,0.9,-1,-1,-1\n", "positive"),
    ("gt", "1,1,1,2,10,-3,1,-1,-1,-1\n", "positive"),
    ("det", "0,-1,1,2,10,12,0.9,-1,-1,-1\n", "< 1"),
    ("det", "4,-1,1,2,10,12,0.9,-1,-1,-1\n", "sequence length 3"),
    ("det", "1.5,-1,1,2,10,12,0.9,-1,-1,-1\n", "frame is not an integer"),
    ("results", "1,2.5,1,2,10,12,0.9,-1,-1,-1\n", "id is not an integer"),
    ("results", "1,2,1,2,10,12,0.9,-1,-1,-1\n", "repeated"),
]


@pytest.mark.parametrize(("kind", "bad", "message"), MALFORMED)
def test_malformed_row_names_file_and_line(tmp_path: Path, kind: str, bad: str, message: str) -> None:
    good = GOOD.replace(",-1,", ",2,", 1) if kind != "det" else GOOD
    p = tmp_path / f"{kind}_file.txt"
    p.write_text(good + "\n" + bad)  # the bad row is on physical line 3
    with pytest.raises(DatasetError, match=message) as e:
        read_mot_file(p, kind, num_frames=3)
    assert f"{kind}_file.txt:3:" in str(e.value)


def test_malformed_det_fails_open_naming_file_and_line(tmp_path: Path) -> None:
    seq = make_seq(tmp_path, det=DET + "9,-1,1,2,10,12,0.9,-1,-1,-1\n")
    with pytest.raises(DatasetError, match=r"det\.txt:4:.*sequence length 3"):
        MOTSequence.open(seq)


def test_unreadable_and_bad_kind(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="nope.txt"):
        read_mot_file(tmp_path / "nope.txt", "det")
    (tmp_path / "bin.txt").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(DatasetError, match="bin.txt"):
        read_mot_file(tmp_path / "bin.txt", "det")
    with pytest.raises(ValueError):
        read_mot_file(tmp_path / "bin.txt", "tracks")  # type: ignore[arg-type]


# --- seqinfo validation and inference ----------------------------------------------------------------------

@pytest.mark.parametrize(("seqinfo", "message"), [
    (SEQINFO.replace("frameRate=25\n", ""), "missing key.*frameRate"),
    (SEQINFO.replace("imWidth=32", "imWidth=wide"), r"seqinfo\.ini:6: imWidth='wide' is not an integer"),
    (SEQINFO.replace("frameRate=25", "frameRate=fast"), r"seqinfo\.ini:4: frameRate='fast' is not a number"),
    (SEQINFO.replace("frameRate=25", "frameRate=0"), r"seqinfo\.ini:4: frameRate='0' must be positive"),
    (SEQINFO.replace("seqLength={n}", "seqLength=5"), r"seqinfo\.ini:5: seqLength=5 but .*holds 3 '\.jpg' images"),
    (SEQINFO.replace("imDir=img1", "imDir=frames"), r"seqinfo\.ini: image folder .*frames is missing"),
    (SEQINFO + "garbage line\n", r"seqinfo\.ini:9: expected"),
    (SEQINFO + "name=again\n", r"seqinfo\.ini:9: duplicate key 'name'"),
    (SEQINFO.replace("[Sequence]", "[Other]"), "missing key"),
])
def test_bad_seqinfo(tmp_path: Path, seqinfo: str, message: str) -> None:
    with pytest.raises(DatasetError, match=message):
        MOTSequence.open(make_seq(tmp_path, seqinfo=seqinfo))


def test_missing_seqinfo_is_inferred(tmp_path: Path) -> None:
    seq = MOTSequence.open(make_seq(tmp_path, name="NOINI", n=4, seqinfo=None, det=""), default_frame_rate=12.5)
    assert seq.info == SequenceInfo("NOINI", tmp_path / "NOINI", 12.5, 4, 32, 24, "img1", ".jpg")
    assert sorted(seq.detections) == [1, 2, 3, 4]


def test_missing_seqinfo_without_a_frame_rate_is_flagged_as_assumed(tmp_path: Path) -> None:
    seq = MOTSequence.open(make_seq(tmp_path, name="NOINI", n=3, seqinfo=None))
    assert seq.info.frame_rate == DEFAULT_FRAME_RATE and seq.info.frame_rate_assumed
    assert not MOTSequence.open(make_seq(tmp_path, name="INI", n=3)).info.frame_rate_assumed


def test_missing_seqinfo_with_a_bad_first_image(tmp_path: Path) -> None:
    root = make_seq(tmp_path, name="NOINI", n=3, seqinfo=None)
    (root / "img1" / "000001.jpg").write_bytes((root / "img1" / "000001.jpg").read_bytes()[:-40])
    with pytest.raises(ImageError, match=r"000001\.jpg: truncated JPEG"):
        MOTSequence.open(root)


def test_missing_seqinfo_and_images(tmp_path: Path) -> None:
    (tmp_path / "S" / "det").mkdir(parents=True)
    with pytest.raises(DatasetError, match="no seqinfo.ini and no img1"):
        MOTSequence.open(tmp_path / "S")
    (tmp_path / "S" / "img1").mkdir()
    with pytest.raises(DatasetError, match="no images"):
        MOTSequence.open(tmp_path / "S")
    with pytest.raises(DatasetError, match="not found"):
        MOTSequence.open(tmp_path / "missing")


# --- images ------------------------------------------------------------------------------------------------

def test_read_image_and_errors(tmp_path: Path) -> None:
    root = make_seq(tmp_path)
    seq = MOTSequence.open(root)
    assert seq.image_path(2) == root / "img1" / "000002.jpg"
    img = seq.read_image(2)
    assert img.dtype == np.uint8 and img.shape == (24, 32, 3)
    assert abs(int(img.mean()) - 40) <= 2
    (root / "img1" / "000002.jpg").write_bytes(b"not a jpeg")
    with pytest.raises(DatasetError, match=r"000002\.jpg: cannot decode"):
        seq.read_image(2)
    os.remove(root / "img1" / "000003.jpg")
    with pytest.raises(DatasetError, match=r"000003\.jpg: image file is missing"):
        seq.read_image(3)
    with pytest.raises(DatasetError, match="frame 4 outside 1..3"):
        seq.read_image(4)


def _jpeg(seed: int = 5) -> bytes:
    img = np.random.default_rng(seed).integers(0, 255, (48, 64, 3), dtype=np.uint8)
    return cv2.imencode(".jpg", img)[1].tobytes()


def _zero_scan(data: bytes, count: int = 16) -> bytes:
    sos = data.index(b"\xff\xda")
    start = sos + 2 + int.from_bytes(data[sos + 2:sos + 4], "big")
    mid = (start + len(data) - 2) // 2
    return data[:mid] + bytes(count) + data[mid + count:]


def test_decode_image_finds_truncated_and_corrupt_jpegs(capfd: pytest.CaptureFixture[str]) -> None:
    data = _jpeg()
    assert decode_image(data, "good.jpg").shape == (48, 64, 3)
    assert decode_image(memoryview(bytearray(data)), "good.jpg").shape == (48, 64, 3)
    cases = {
        "cut.jpg": (data[: len(data) // 2], r"cut\.jpg: truncated JPEG \(no end-of-image marker\)"),
        # cut, then an end marker: libjpeg fills the rest in grey and says so only on stderr
        "cut-eoi.jpg": (data[: len(data) // 2] + b"\xff\xd9", r"cut-eoi\.jpg: corrupt image data \(Corrupt JPEG data"),
        "zeroed.jpg": (_zero_scan(data), r"zeroed\.jpg: corrupt image data \(Corrupt JPEG data"),
        "junk.jpg": (b"not an image at all", r"junk\.jpg: cannot decode image"),
    }
    for name, (bad, message) in cases.items():
        with pytest.raises(ImageError, match=message):
            decode_image(bad, name)
    assert "Corrupt JPEG" not in capfd.readouterr().err  # the decoder's reports are in the errors, not on stderr


def test_decode_image_png_and_what_it_cannot_see() -> None:
    png = cv2.imencode(".png", np.full((20, 30, 3), 9, np.uint8))[1].tobytes()
    assert decode_image(png, "a.png").shape == (20, 30, 3)
    with pytest.raises(ImageError, match=r"a\.png: cannot decode image"):
        decode_image(png[:-20], "a.png")
    # single flipped bits in the image data: some put the decoder out of step (reported), the others decode to
    # other pixels without a report. Those are not detected: a JPEG carries no checksum.
    data = _jpeg()
    good = decode_image(data, "good.jpg")
    reported = silent = 0
    for i in range(data.index(b"\xff\xda") + 20, len(data) - 2, 37):
        flipped = bytearray(data)
        flipped[i] ^= 0x01
        try:
            silent += int((decode_image(bytes(flipped), "flip.jpg") != good).any())
        except ImageError:
            reported += 1
    assert reported > 0 and silent > 0


def test_read_image_names_a_truncated_or_corrupt_file(tmp_path: Path) -> None:
    root = make_seq(tmp_path)
    (root / "img1" / "000001.jpg").write_bytes(_jpeg()[:-100])
    (root / "img1" / "000002.jpg").write_bytes(_zero_scan(_jpeg()))
    seq = MOTSequence.open(root)
    with pytest.raises(ImageError, match=r"000001\.jpg: truncated JPEG"):
        seq.read_image(1)
    with pytest.raises(ImageError, match=r"000002\.jpg: corrupt image data"):
        seq.read_image(2)
    assert issubclass(ImageError, DatasetError)


# --- find_sequences ----------------------------------------------------------------------------------------

def test_find_sequences(tmp_path: Path) -> None:
    b = make_seq(tmp_path / "root", "B")
    a = make_seq(tmp_path / "root", "A")
    (tmp_path / "root" / "notes").mkdir()
    assert find_sequences([tmp_path / "root"]) == [a, b]
    assert find_sequences([b, str(tmp_path / "root")]) == [b, a]
    with pytest.raises(DatasetError, match="notes"):
        find_sequences([tmp_path / "root" / "notes"])
    with pytest.raises(DatasetError, match="nowhere"):
        find_sequences([tmp_path / "nowhere"])
    with pytest.raises(DatasetError, match="no sequence paths"):
        find_sequences([])


# --- results writer ----------------------------------------------------------------------------------------

def test_write_then_read_round_trip(tmp_path: Path) -> None:
    rows = [(2, 7, 10.123, 20.0, 30.5, 40.25, 0.98766), (1, 9, 1, 2, 3, 4, 1.0), (1, 3, 5.25, 6, 7, 8, 0.5)]
    out = tmp_path / "out" / "SEQ.txt"
    write_mot_results(out, rows)
    lines = out.read_text().splitlines()
    assert lines == [
        "1,3,5.25,6.00,7.00,8.00,0.5000,-1,-1,-1",
        "1,9,1.00,2.00,3.00,4.00,1.0000,-1,-1,-1",
        "2,7,10.12,20.00,30.50,40.25,0.9877,-1,-1,-1",
    ]
    arr = read_mot_file(out, "results", num_frames=2)
    expected = np.array(sorted(rows, key=lambda r: (r[0], r[1])), dtype=float)
    np.testing.assert_allclose(arr, expected, atol=0.006)
    write_mot_results(out, np.array(rows, dtype=float))  # (N, 7) array, overwrite
    np.testing.assert_allclose(read_mot_file(out, "results"), arr)
    assert [p.name for p in out.parent.iterdir()] == ["SEQ.txt"]  # no temp file left behind
    write_mot_results(out, [])
    assert out.read_text() == ""


def test_write_rejects_bad_rows_and_keeps_old_file(tmp_path: Path) -> None:
    out = tmp_path / "r.txt"
    write_mot_results(out, [(1, 1, 0, 0, 5, 5, 1.0)])
    before = out.read_text()
    for bad in ([(1, 1, 0, 0, 5)], [(0, 1, 0, 0, 5, 5, 1)], [(1, 1, 0, 0, float("nan"), 5, 1)],
                [(1, 1.5, 0, 0, 5, 5, 1)], [(1, 1, 0, 0, 5, -5, 1)], [(1, 2, 3), (1, 2, 3, 4, 5, 6, 7)]):
        with pytest.raises(DatasetError, match="r.txt"):
            write_mot_results(out, bad)
    assert out.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["r.txt"]


def test_write_is_atomic_on_crash(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "r.txt"
    write_mot_results(out, [(1, 1, 0, 0, 5, 5, 1.0)])
    before = out.read_text()

    def boom(*_: object) -> None:
        raise OSError("disk on fire")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OutputError, match=r"r\.txt: cannot write results: disk on fire"):
        write_mot_results(out, [(1, 1, 0, 0, 5, 5, 1.0), (2, 1, 0, 0, 5, 5, 1.0)])
    assert out.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["r.txt"]


def test_write_honours_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        write_mot_results(tmp_path / "r.txt", [(1, 1, 0, 0, 5, 5, 1.0)])
    finally:
        os.umask(old)
    assert (tmp_path / "r.txt").stat().st_mode & 0o777 == 0o644


def test_write_failures_name_the_file(tmp_path: Path) -> None:
    (tmp_path / "d.txt").mkdir()
    with pytest.raises(OutputError, match=r"d\.txt: is a folder, not a results file"):
        write_mot_results(tmp_path / "d.txt", [(1, 1, 0, 0, 5, 5, 1.0)])
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError, match=r"f/r\.txt: cannot write results: "):
        write_mot_results(tmp_path / "f" / "r.txt", [(1, 1, 0, 0, 5, 5, 1.0)])
    os.mkfifo(tmp_path / "fifo.txt")  # what is not a regular file is never replaced (a device, as root)
    with pytest.raises(OutputError, match=r"fifo\.txt: is not a regular file"):
        write_mot_results(tmp_path / "fifo.txt", [(1, 1, 0, 0, 5, 5, 1.0)])
    assert not (tmp_path / "fifo.txt").is_file()


# --- real data ---------------------------------------------------------------------------------------------

REAL = {  # name: (frames, width, height, det rows, gt rows)
    "TUD-Campus": (71, 640, 480, 322, 359),
    "TUD-Stadtmitte": (179, 640, 480, 1129, 1156),
    "ADL-Rundle-6": (525, 1920, 1080, 4902, 5009),
}


def test_real_mot15_smoke(mot15: Path) -> None:
    paths = find_sequences([mot15])
    assert sorted(p.name for p in paths) == sorted(REAL)
    for path in paths:
        frames, width, height, n_det, n_gt = REAL[path.name]
        seq = MOTSequence.open(path)
        assert (seq.info.name, seq.info.length, seq.info.width, seq.info.height) == (path.name, frames, width, height)
        assert seq.frames() == range(1, frames + 1)
        assert sorted(seq.detections) == list(seq.frames())
        assert sum(len(d) for d in seq.detections.values()) == n_det
        assert seq.ground_truth is not None and sum(len(g) for g in seq.ground_truth.values()) == n_gt
        img = seq.read_image(frames)
        assert img.shape == (height, width, 3) and img.dtype == np.uint8


def test_real_mot15_files_read_every_row(mot15: Path) -> None:
    """read_mot_file on the shared det.txt and gt.txt files gives every row (its speed: benchmarks/timings.py)."""
    for name, (frames, _w, _h, n_det, n_gt) in REAL.items():
        assert len(read_mot_file(mot15 / name / "det" / "det.txt", "det", frames)) == n_det
        assert len(read_mot_file(mot15 / name / "gt" / "gt.txt", "gt", frames)) == n_gt
