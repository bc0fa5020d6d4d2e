"""export: Detection2DArray topic -> MOTChallenge rows; gt.txt -> bag -> /ground_truth gives the same rows."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from msg_adapters.camera import CameraCalibration, camera_info
from msg_adapters.factory import RosbagsFactory
from msg_adapters.vision import detection_array
from stmot_ros.bags import BagError, BagWriter, convert, convert_sequence, export_topic, read_topic_rows
from stmot_ros.bags import topics as T
from stmot_ros.cli import main
from stmot_ros.mot15 import read_mot_file

from .conftest import SeqFactory

SEQUENCES = ("ADL-Rundle-6", "TUD-Campus", "TUD-Stadtmitte")


@pytest.fixture(scope="module")
def gt_bags(mot15: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("bags")
    convert([mot15], out)
    return out


@pytest.mark.parametrize("name", SEQUENCES)
def test_ground_truth_round_trip(gt_bags: Path, mot15: Path, tmp_path: Path, name: str) -> None:
    out = tmp_path / f"{name}.txt"
    res = export_topic(gt_bags / name, T.GROUND_TRUTH, out)
    src = read_mot_file(mot15 / name / "gt" / "gt.txt", "gt")
    src = src[np.lexsort((src[:, 1], src[:, 0]))]
    got = read_mot_file(out, "gt")
    assert res.rows == len(src) == len(got) and res.clock.source == "custom_data"
    np.testing.assert_allclose(got, src, rtol=0, atol=1e-6)  # frame, id, x, y, w, h, considered
    # the text of the first seven columns is the source's, for MOT15's integer and 2-3 decimal values
    lines = sorted((l.split(",")[:7] for l in (mot15 / name / "gt" / "gt.txt").read_text().split()),
                   key=lambda r: (int(r[0]), int(r[1])))
    assert [l.split(",")[:7] for l in out.read_text().split()] == lines


def test_detections_round_trip(gt_bags: Path, mot15: Path, tmp_path: Path) -> None:
    out = tmp_path / "det.txt"
    export_topic(gt_bags / "ADL-Rundle-6", T.DETECTIONS, out)
    src = read_mot_file(mot15 / "ADL-Rundle-6" / "det" / "det.txt", "det")
    got = read_mot_file(out, "det")
    order = np.argsort(src[:, 0], kind="stable")
    np.testing.assert_allclose(got, src[order], rtol=0, atol=1e-6)


def test_exported_ground_truth_scores_perfectly(gt_bags: Path, mot15: Path, tmp_path: Path,
                                                capsys: pytest.CaptureFixture) -> None:
    results = tmp_path / "results"
    assert main(["export", str(gt_bags / "TUD-Campus"), "--topic", T.GROUND_TRUTH, "-o",
                 str(results / "TUD-Campus.txt")]) == 0
    assert "71 messages -> 359 rows" in capsys.readouterr().out
    from stmot_ros.evaluation import evaluate_folders
    report = evaluate_folders([mot15 / "TUD-Campus"], results)
    m = report.sequences["TUD-Campus"]
    assert (m["MOTA"], m["IDF1"], m["IDS"], m["FP"], m["FN"]) == (100.0, 100.0, 0, 0, 0)


def tracks_bag(path: Path, stamps: list[int], tracks: list[list[tuple[str, tuple[float, ...]]]],
               camera_stamps: list[int] | None = None) -> Path:
    """A bag as a recorder would write it: /tracks (+ /camera/camera_info), no stmot custom_data."""
    f = RosbagsFactory()
    with BagWriter(path) as w:
        c = w.add_topic("/tracks", "vision_msgs/msg/Detection2DArray", T.STREAM_QOS)
        ci = w.add_topic(T.CAMERA_INFO, "sensor_msgs/msg/CameraInfo", T.STREAM_QOS)
        calib = CameraCalibration.from_fov(64, 48)
        for s in camera_stamps if camera_stamps is not None else stamps:
            w.write_message(ci, s + 1000, camera_info(f, s, T.FRAME_CAMERA, calib))
        for s, rows in zip(stamps, tracks):
            boxes = [b for _, b in rows]
            msg = detection_array(f, s, T.FRAME_CAMERA, boxes, [0.5 + i / 10 for i in range(len(rows))],
                                  [i for i, _ in rows])
            w.write_message(c, s + 5_000_000, msg)  # received a little after the image stamp
    return path


T0 = 1_700_000_000_000_000_000
STEP = 100_000_000  # 10 Hz


def test_recorded_tracks_with_frames_from_camera_info(tmp_path: Path) -> None:
    bag = tracks_bag(tmp_path / "rec", [T0, T0 + 2 * STEP, T0 + 3 * STEP],
                     [[("7", (1, 2, 3, 4)), ("3", (5, 6, 7, 8.5))], [("track-a", (1, 1, 2, 2))],
                      [("7", (0.123456789, 2, 3, 4)), ("track-b", (9, 9, 1, 1)), ("track-a", (2, 2, 2, 2))]],
                     camera_stamps=[T0 + k * STEP for k in range(4)])
    out = tmp_path / "tracks.txt"
    res = export_topic(bag, "/tracks", out)
    assert res.clock.source == "camera_info" and res.clock.frame_rate == pytest.approx(10.0)
    assert res.remapped_ids == {"track-a": 8, "track-b": 9}
    assert out.read_text().splitlines() == [
        "1,3,5,6,7,8.5,0.6,-1,-1,-1",
        "1,7,1,2,3,4,0.5,-1,-1,-1",
        "3,8,1,1,2,2,0.5,-1,-1,-1",
        "4,7,0.123457,2,3,4,0.5,-1,-1,-1",
        "4,8,2,2,2,2,0.7,-1,-1,-1",
        "4,9,9,9,1,1,0.6,-1,-1,-1",
    ]


def test_given_rate_and_start_win(tmp_path: Path) -> None:
    bag = tracks_bag(tmp_path / "rec", [T0, T0 + STEP], [[("1", (1, 1, 1, 1))], [("1", (2, 2, 1, 1))]])
    rows, _, clock, _ = read_topic_rows(bag, "/tracks", frame_rate=10.0, start_ns=T0 - 2 * STEP)
    assert clock.source == "given" and rows[:, 0].tolist() == [3.0, 4.0]
    rows, _, clock, _ = read_topic_rows(bag, "/tracks", frame_rate=20.0)  # start from camera_info
    assert clock.source == "given+camera_info" and rows[:, 0].tolist() == [1.0, 3.0]
    with pytest.raises(BagError, match="not on the frame grid"):
        read_topic_rows(bag, "/tracks", frame_rate=20.0, start_ns=T0 + 25_000_000)
    with pytest.raises(BagError, match="before frame 1"):
        read_topic_rows(bag, "/tracks", frame_rate=10.0, start_ns=T0 + STEP)


def test_export_errors(tmp_path: Path, make_seq: SeqFactory, capsys: pytest.CaptureFixture) -> None:
    bag = tracks_bag(tmp_path / "rec", [T0, T0 + STEP], [[("1", (1, 1, 1, 1))], [("1", (1, 1, 1, 1))]])
    with pytest.raises(BagError, match="no topic /nope"):
        export_topic(bag, "/nope", tmp_path / "x.txt")
    with pytest.raises(BagError, match="/camera/camera_info is sensor_msgs/msg/CameraInfo, not vision_msgs"):
        export_topic(bag, T.CAMERA_INFO, tmp_path / "x.txt")
    with pytest.raises(BagError, match="not a rosbag2 bag"):
        export_topic(tmp_path, "/tracks", tmp_path / "x.txt")
    dup = tracks_bag(tmp_path / "dup", [T0, T0 + STEP, T0 + STEP + 10_000_000],
                     [[], [("1", (1, 1, 1, 1))], [("2", (1, 1, 1, 1))]], camera_stamps=[T0, T0 + STEP])
    with pytest.raises(BagError, match="messages 2 and 3 both fall on frame 2"):
        export_topic(dup, "/tracks", tmp_path / "x.txt")
    twice = tracks_bag(tmp_path / "twice", [T0, T0 + STEP], [[], [("4", (1, 1, 1, 1)), ("4", (2, 2, 1, 1))]])
    with pytest.raises(BagError, match="id 4 appears twice in frame 2"):
        export_topic(twice, "/tracks", tmp_path / "x.txt")
    assert not (tmp_path / "x.txt").exists()
    assert main(["export", str(bag), "--topic", "/nope", "-o", str(tmp_path / "x.txt")]) == 2
    assert "no topic /nope" in capsys.readouterr().err


def test_bag_without_clock(tmp_path: Path) -> None:
    f = RosbagsFactory()
    with BagWriter(tmp_path / "b") as w:
        c = w.add_topic("/tracks", "vision_msgs/msg/Detection2DArray", T.STREAM_QOS)
        w.write_message(c, T0, detection_array(f, T0, "camera", [(1, 1, 1, 1)], [1.0], ["1"]))
    with pytest.raises(BagError, match="cannot tell the frame rate"):
        export_topic(tmp_path / "b", "/tracks", tmp_path / "x.txt")
    res = export_topic(tmp_path / "b", "/tracks", tmp_path / "x.txt", frame_rate=30.0, start_ns=T0)
    assert (tmp_path / "x.txt").read_text() == "1,1,1,1,1,1,1,-1,-1,-1\n" and res.rows == 1


def test_export_of_a_sequence_with_skipped_frames(make_seq: SeqFactory, tmp_path: Path) -> None:
    seq = make_seq(frames=5)
    (seq / "img1" / "000001.jpg").write_bytes(b"junk")  # frame 1 skipped: its stamp is still the start
    from stmot_ros.bags import ConvertOptions
    res = convert_sequence(seq, tmp_path / "out", ConvertOptions(skip_bad_frames=True))
    rows, _, clock, _ = read_topic_rows(res.bag, T.GROUND_TRUTH)
    assert sorted(set(rows[:, 0].tolist())) == [2, 3, 4, 5] and clock.source == "custom_data"
    assert rows[0].tolist() == [2, 1, 3, 2, 12, 22, 1]


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_a_damaged_bag_is_one_line_and_exit_2(make_seq: SeqFactory, tmp_path: Path,
                                              capsys: pytest.CaptureFixture) -> None:
    from .formats import corrupt_summary_length, flip_bytes, truncate

    bag = convert_sequence(make_seq(frames=6), tmp_path / "out").bag
    file = bag / "SEQ-01.mcap"
    original = file.read_bytes()
    out = tmp_path / "gt.txt"
    args = ["export", str(bag), "--topic", T.GROUND_TRUTH, "-o", str(out)]
    flip_bytes(file)  # was: 12 rows written, exit 0
    assert main(args) == 2
    line = one_line(capsys.readouterr().err)
    assert str(file) in line and "chunk CRC mismatch" in line and "at byte offset" in line
    file.write_bytes(original)
    corrupt_summary_length(file)  # was: a MemoryError traceback
    assert main(args) == 2
    assert "summary section CRC mismatch" in one_line(capsys.readouterr().err)
    file.write_bytes(original)
    truncate(file, 0.5)
    assert main(args) == 2
    assert "without a footer" in one_line(capsys.readouterr().err)
    assert not out.exists()
    file.write_bytes(original)
    assert main(args) == 0 and len(out.read_text().splitlines()) == 12


def incomplete_bag(path: Path, frames: int, expected: int | None, reason: str = "the node went away") -> Path:
    """A recording of ``frames`` /tracks frames (10 Hz) marked incomplete, as the recorder marks it."""
    bag = tracks_bag(path, [T0 + k * STEP for k in range(frames)], [[("1", (1, 1, 2, 2))]] * frames,
                     camera_stamps=[T0 + k * STEP for k in range(max(frames, 2))])
    meta = bag / "metadata.yaml"
    marks = {"stmot.complete": "false", "stmot.incomplete_reason": reason,
             **({"stmot.frames_expected": str(expected)} if expected is not None else {})}
    text = meta.read_text().replace("  custom_data: {}\n", "  custom_data:\n" + "".join(
        f"    {k}: '{v}'\n" for k, v in marks.items()))
    assert "stmot.complete" in text
    meta.write_text(text)
    return bag


def test_an_incomplete_recording_is_refused_unless_allowed(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    import json

    bag = incomplete_bag(tmp_path / "rec", 108, 179)
    out = tmp_path / "res" / "SEQ.txt"
    assert main(["export", str(bag), "-o", str(out)]) == 2  # was: exit 0 on 108 of 179 frames
    line = one_line(capsys.readouterr().err)
    assert "an incomplete recording (the node went away): 108 of 179 frames (71 missing) on /tracks" in line
    assert "--allow-incomplete" in line and not out.exists()
    assert main(["export", str(bag), "-o", str(out), "--allow-incomplete"]) == 0
    cap = capsys.readouterr()
    assert "108 messages -> 108 rows" in cap.out and "108 of 179 frames (71 missing)" in cap.err
    side = json.loads((tmp_path / "res" / "SEQ.txt.incomplete").read_text())
    assert side["frames_missing"] == 71 and side["reason"] == "the node went away"
    res = export_topic(incomplete_bag(tmp_path / "unknown", 3, None), "/tracks", tmp_path / "u.txt",
                       allow_incomplete=True)
    assert res.incomplete is not None and res.incomplete.counts() == "3 frames (how many were expected is unknown)"
    complete = tracks_bag(tmp_path / "ok", [T0, T0 + STEP], [[("1", (1, 1, 1, 1))], [("1", (2, 2, 1, 1))]])
    assert export_topic(complete, "/tracks", out).incomplete is None
    assert not (tmp_path / "res" / "SEQ.txt.incomplete").exists()  # a stale sidecar is removed
