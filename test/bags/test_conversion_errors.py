"""Bad input: a clear error naming the file (and line) with no bag written, or with --skip-bad-frames a
warning per skipped frame and a count; existing bags are never overwritten without --overwrite."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from stmot_ros.bags import BagError, ConvertOptions, convert, convert_sequence
from stmot_ros.bags import topics as T
from stmot_ros.cli import main

from .conftest import SeqFactory

SKIP = ConvertOptions(skip_bad_frames=True)


def no_bag_left(out: Path) -> None:
    assert not out.exists() or list(out.iterdir()) == [], list(out.iterdir())


def convert_skipping(seq: Path, out: Path) -> tuple[object, list[str]]:
    warnings: list[str] = []
    res = convert_sequence(seq, out, SKIP, on_warning=warnings.append)
    return res, warnings


def test_good_sequence_converts(make_seq: SeqFactory, tmp_path: Path) -> None:
    res = convert_sequence(make_seq(), tmp_path / "out")
    assert res.frames == 6 and res.skipped == () and res.topics[T.DETECTIONS] == 6
    assert sorted(p.name for p in res.bag.iterdir()) == ["SEQ-01.mcap", "metadata.yaml"]


def test_missing_frame(make_seq: SeqFactory, tmp_path: Path) -> None:
    seq = make_seq()
    (seq / "img1" / "000003.jpg").unlink()
    with pytest.raises(BagError, match=r"seqLength=6 but .*img1 holds 5"):
        convert_sequence(seq, tmp_path / "out")
    no_bag_left(tmp_path / "out")
    res, warnings = convert_skipping(seq, tmp_path / "out")
    assert [s.frame for s in res.skipped] == [3] and res.frames == 5
    assert any("000003.jpg: image file is missing" in w and "frame 3 skipped" in w for w in warnings)
    assert res.topics[T.IMAGE_COMPRESSED] == res.topics[T.DETECTIONS] == res.topics[T.ODOM] == 5


def test_missing_frame_without_seqinfo(make_seq: SeqFactory, tmp_path: Path) -> None:
    seq = make_seq(seqinfo=False)
    (seq / "img1" / "000002.jpg").unlink()
    # without seqinfo.ini the length is the image count (5), so frame 6's rows are out of range
    with pytest.raises(BagError, match=r"det\.txt:11: frame is > the sequence length 5"):
        convert_sequence(seq, tmp_path / "out", ConvertOptions(default_frame_rate=25.0))
    warnings: list[str] = []  # tolerant: frames 1..6 (the largest number)
    res = convert_sequence(seq, tmp_path / "out", ConvertOptions(skip_bad_frames=True, default_frame_rate=25.0),
                           on_warning=warnings.append)
    assert [s.frame for s in res.skipped] == [2] and res.frames == 5
    assert any("000002.jpg: image file is missing" in w for w in warnings)


def test_unreadable_frame(make_seq: SeqFactory, tmp_path: Path) -> None:
    seq = make_seq()
    img = seq / "img1" / "000004.jpg"
    if os.geteuid() == 0:  # root reads files whatever their mode: use one that opens but fails to read
        img.unlink()
        img.symlink_to("/proc/self/mem")
    else:
        img.chmod(0)
    with pytest.raises(BagError, match=r"frame 4: .*000004\.jpg: cannot read image"):
        convert_sequence(seq, tmp_path / "out")
    no_bag_left(tmp_path / "out")
    res, warnings = convert_skipping(seq, tmp_path / "out")
    assert [s.frame for s in res.skipped] == [4] and len(warnings) == 1


@pytest.mark.parametrize("damage, reason", [
    (lambda b: b"not a jpeg at all" * 10, "not a JPEG file"),
    (lambda b: b[: len(b) // 2], "truncated JPEG"),
    (lambda b: b[:2] + b"\x00" * 50 + b[52:], "corrupt JPEG"),
])
def test_jpeg_that_does_not_decode(make_seq: SeqFactory, tmp_path: Path, damage, reason: str) -> None:
    seq = make_seq()
    img = seq / "img1" / "000002.jpg"
    img.write_bytes(damage(img.read_bytes()))
    for opts in (ConvertOptions(), ConvertOptions(raw=True), ConvertOptions(verify_images=True)):
        with pytest.raises(BagError, match=rf"frame 2: .*000002\.jpg: {reason}"):
            convert_sequence(seq, tmp_path / "out", opts)
        no_bag_left(tmp_path / "out")
    res, _ = convert_skipping(seq, tmp_path / "out")
    assert [s.frame for s in res.skipped] == [2]


def test_corrupt_pixels_are_caught_when_decoding(make_seq: SeqFactory, tmp_path: Path) -> None:
    """Passthrough checks headers and the end marker only; --verify-images / --raw decode every image."""
    seq = make_seq()
    img = seq / "img1" / "000005.jpg"
    data = img.read_bytes()
    sos = data.index(b"\xff\xda")
    img.write_bytes(data[:sos] + b"\xff\xd9")  # headers intact, no image data
    convert_sequence(seq, tmp_path / "pass")  # headers are fine: passed through
    with pytest.raises(BagError, match=r"frame 5: .*000005\.jpg: cannot decode image"):
        convert_sequence(seq, tmp_path / "out", ConvertOptions(verify_images=True))


def test_image_that_changes_size_while_read(make_seq: SeqFactory, tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """The file holds more than fstat said (it grew, or is not a regular file): the frame is bad."""
    seq = make_seq()
    real = os.fstat
    target = os.stat(seq / "img1" / "000003.jpg")

    def stale(fd: int) -> os.stat_result:
        st = real(fd)
        if (st.st_dev, st.st_ino) != (target.st_dev, target.st_ino):
            return st
        return os.stat_result((*st[:6], st.st_size - 10, *st[7:]))

    monkeypatch.setattr(os, "fstat", stale)
    with pytest.raises(BagError, match=r"frame 3: .*000003\.jpg: image file changed size while being read"):
        convert_sequence(seq, tmp_path / "out")
    no_bag_left(tmp_path / "out")


@pytest.mark.parametrize("kind", ["det", "gt"])
@pytest.mark.parametrize("row, message", [
    ("3,-1,1,2,abc,4,0.5", r"column 5 value 'abc' is not a number"),
    ("3,-1,1,2", r"row has 4 columns"),
    ("3,-1,1,2,0,4,0.5", r"width and height must be positive"),
    ("3,-1,1,2,-5,4,0.5", r"width and height must be positive"),
    ("3,-1,1,2,3,nan,0.5", r"non-finite"),
])
def test_malformed_rows_name_file_and_line(make_seq: SeqFactory, tmp_path: Path, kind: str, row: str,
                                           message: str) -> None:
    seq = make_seq()
    f = seq / kind / f"{kind}.txt"
    lines = f.read_text().splitlines()
    lines.insert(4, row.replace("-1", "9") if kind == "gt" else row)  # line 5
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(BagError, match=rf"{kind}\.txt:5: .*{message}"):
        convert_sequence(seq, tmp_path / "out")
    no_bag_left(tmp_path / "out")
    res, warnings = convert_skipping(seq, tmp_path / "out")
    assert [s.frame for s in res.skipped] == [3]
    assert len(warnings) == 1 and f"{kind}.txt:5" in warnings[0]


def test_row_of_an_unknown_frame_is_dropped_with_a_warning(make_seq: SeqFactory, tmp_path: Path) -> None:
    seq = make_seq()
    with (seq / "det" / "det.txt").open("a") as f:
        f.write("99,-1,1,2,3,4,0.5,-1,-1,-1\n")
    with pytest.raises(BagError, match=r"det\.txt:13: frame is > the sequence length 6"):
        convert_sequence(seq, tmp_path / "out")
    res, warnings = convert_skipping(seq, tmp_path / "out")
    assert res.skipped == () and res.frames == 6
    assert any("det.txt:13" in w and "row dropped" in w for w in warnings)


def test_seqinfo_that_disagrees_with_the_images(make_seq: SeqFactory, tmp_path: Path) -> None:
    seq = make_seq()
    ini = seq / "seqinfo.ini"
    ini.write_text(ini.read_text().replace("imWidth=64", "imWidth=80"))
    with pytest.raises(BagError, match=r"frame 1: .*000001\.jpg: image is 64x48 but seqinfo\.ini says 80x48"):
        convert_sequence(seq, tmp_path / "out")
    no_bag_left(tmp_path / "out")
    ini.write_text(ini.read_text().replace("imWidth=80", "imWidth=64").replace("seqLength=6", "seqLength=7"))
    with pytest.raises(BagError, match=r"seqinfo\.ini:\d+: seqLength=7 but .* holds 6"):
        convert_sequence(seq, tmp_path / "out")
    res, warnings = convert_skipping(seq, tmp_path / "out")  # frame 7 has no image
    assert [s.frame for s in res.skipped] == [7] and res.frames == 6


def test_one_frame_of_another_size(make_seq: SeqFactory, tmp_path: Path) -> None:
    import cv2
    import numpy as np
    seq = make_seq()
    cv2.imwrite(str(seq / "img1" / "000006.jpg"), np.zeros((40, 64, 3), np.uint8))
    with pytest.raises(BagError, match=r"frame 6: .*image is 64x40 but seqinfo\.ini says 64x48"):
        convert_sequence(seq, tmp_path / "out")
    res, _ = convert_skipping(seq, tmp_path / "out")
    assert [s.frame for s in res.skipped] == [6]


def test_every_frame_bad_writes_nothing(make_seq: SeqFactory, tmp_path: Path) -> None:
    seq = make_seq(frames=2)
    for p in (seq / "img1").iterdir():
        p.write_bytes(b"junk")
    with pytest.raises(BagError, match="every frame is bad"):
        convert_sequence(seq, tmp_path / "out", SKIP)
    no_bag_left(tmp_path / "out")


def test_existing_bag_is_not_overwritten(make_seq: SeqFactory, tmp_path: Path) -> None:
    seq = make_seq()
    out = tmp_path / "out"
    bag = convert_sequence(seq, out).bag
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    with pytest.raises(BagError, match="output bag exists .*--overwrite"):
        convert_sequence(seq, out, ConvertOptions(class_id="person"))
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before
    res = convert_sequence(seq, out, ConvertOptions(class_id="person", overwrite=True))
    assert res.bag == bag and (bag / "SEQ-01.mcap").read_bytes() != before["SEQ-01.mcap"]
    assert sorted(p.name for p in out.iterdir()) == ["SEQ-01"]  # no temporary or old folder left


def test_overwrite_refuses_what_is_not_a_bag(make_seq: SeqFactory, tmp_path: Path) -> None:
    seq = make_seq()
    out = tmp_path / "out"
    (out / "SEQ-01").mkdir(parents=True)
    (out / "SEQ-01" / "precious.txt").write_text("keep me")
    with pytest.raises(BagError, match="not a rosbag2 bag"):
        convert_sequence(seq, out, ConvertOptions(overwrite=True))
    assert (out / "SEQ-01" / "precious.txt").read_text() == "keep me"


def test_existing_outputs_are_checked_before_anything_is_written(make_seq: SeqFactory, tmp_path: Path) -> None:
    a, b = make_seq(name="A"), make_seq(name="B")
    out = tmp_path / "out"
    convert_sequence(b, out)
    with pytest.raises(BagError, match=r"B: output bag exists"):
        convert([a.parent], out)
    assert sorted(p.name for p in out.iterdir()) == ["B"]  # A was not converted either


def test_two_sequences_with_one_name(make_seq: SeqFactory, tmp_path: Path) -> None:
    a = make_seq(name="S")
    other = tmp_path / "other"
    other.mkdir()
    b = __import__("test.bags.conftest", fromlist=["write_sequence"]).write_sequence(other, name="S")
    with pytest.raises(BagError, match="two sequences named 'S'"):
        convert([a, b], tmp_path / "out")


def test_cli_reports_errors_and_skips(make_seq: SeqFactory, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    seq = make_seq()
    (seq / "img1" / "000002.jpg").write_bytes(b"junk")
    out = tmp_path / "out"
    assert main(["convert", str(seq), "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "stmot convert: error: frame 2:" in err and "000002.jpg: not a JPEG file" in err
    no_bag_left(out)
    assert main(["convert", str(seq), "-o", str(out), "-q", "--skip-bad-frames"]) == 0
    cap = capsys.readouterr()
    assert "warning: frame 2 skipped" in cap.err and "1 frame(s) skipped" in cap.err
    assert "SEQ-01" in cap.out and "MB/s" in cap.out
    assert main(["convert", str(seq), "-o", str(out), "-q"]) == 2
    assert "output bag exists" in capsys.readouterr().err
    assert main(["convert", str(seq), "-o", str(out), "-q", "--skip-bad-frames", "--overwrite"]) == 0


def test_bad_options(make_seq: SeqFactory, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    seq = make_seq()
    for extra, message in ((["--start-time", "yesterday"], "start time 'yesterday'"),
                           (["--hfov", "200"], "hfov_deg=200"),
                           (["--pitch", "95"], "pitch_deg=95"),
                           (["--camera", str(tmp_path / "none.yaml")], "cannot read camera file"),
                           (["--odom", str(tmp_path / "none.csv")], "cannot read odometry CSV")):
        assert main(["convert", str(seq), "-o", str(tmp_path / "out"), "-q", *extra]) == 2
        assert message in capsys.readouterr().err
    no_bag_left(tmp_path / "out")
    assert main(["convert", str(seq), "-q"]) == 2
    assert "-o/--output is required" in capsys.readouterr().err


def test_camera_file_of_another_size(make_seq: SeqFactory, tmp_path: Path) -> None:
    cam = tmp_path / "cam.yaml"
    cam.write_text("image_width: 640\nimage_height: 480\n"
                   "camera_matrix: {rows: 3, cols: 3, data: [1, 0, 2, 0, 1, 2, 0, 0, 1]}\n")
    with pytest.raises(BagError, match=r"cam\.yaml: image_width x image_height = 640x480 but the images .* are 64x48"):
        convert_sequence(make_seq(), tmp_path / "out", ConvertOptions(camera_file=cam))
    cam.write_text("image_width: 64\nimage_height: 48\ncamera_matrix: {rows: 3, cols: 3, data: [1, 0, 2]}\n")
    with pytest.raises(BagError, match=r"cam\.yaml: camera_matrix\.data: 3 values, expected 9"):
        convert_sequence(make_seq(name="B"), tmp_path / "out", ConvertOptions(camera_file=cam))


def test_odometry_csv_errors(make_seq: SeqFactory, tmp_path: Path) -> None:
    csv = tmp_path / "odom.csv"
    for text, message in (("t,x,y,yaw\n0,0,0,0\n0.1,1,1\n", r"odom\.csv:3: expected 4 columns"),
                          ("0,0,0,0\n0,1,0,0\n", r"odom\.csv:2: t=0 s is not after"),
                          ("0,0,0,0\n0.1,1,0,x\n", r"odom\.csv:2: values must be numbers"),
                          ("0,0,0,0\n0.1,1,0,0\n", r"outside the pose span")):  # 6 frames at 25 Hz need 0.2 s
        csv.write_text(text)
        with pytest.raises(BagError, match=message):
            convert_sequence(make_seq(name=f"S{len(text)}{os.urandom(2).hex()}"), tmp_path / "out",
                             ConvertOptions(odom_csv=csv))
