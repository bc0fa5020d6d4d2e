"""stmot_ros.kitti.results: writing KITTI tracking results and reading them back."""
from __future__ import annotations

import os
import stat
from pathlib import Path

import numpy as np
import pytest

from stmot_ros.errors import OutputError
from stmot_ros.kitti.errors import KittiError
from stmot_ros.kitti.results import KittiTracks, format_results, read_kitti_results, write_kitti_results


def tracks(rows: list[tuple[int, int, str, float, float, float, float, float]]) -> KittiTracks:
    """KittiTracks from (frame, id, class, x, y, w, h, score) tuples."""
    return KittiTracks(np.array([r[0] for r in rows], np.int64), np.array([r[1] for r in rows], np.int64),
                       np.array([r[2] for r in rows], "<U10"), np.array([r[3:7] for r in rows], float).reshape(-1, 4),
                       np.array([r[7] for r in rows], float))


def test_line_format_is_kittis() -> None:
    text = format_results(tracks([(3, 1, "pedestrian", 5.5, 6, 10, 20.25, 0.75), (0, 2, "car", 10, 20, 30, 40, 0.5),
                                  (0, 1, "cyclist", 1, 2, 3, 4, 1)]))
    assert text.splitlines() == [
        "0 2 Car -1 -1 -10 10.000000 20.000000 40.000000 60.000000 -1 -1 -1 -1000 -1000 -1000 -10 0.500000",
        "0 1 Cyclist -1 -1 -10 1.000000 2.000000 4.000000 6.000000 -1 -1 -1 -1000 -1000 -1000 -10 1.000000",
        "3 1 Pedestrian -1 -1 -10 5.500000 6.000000 15.500000 26.250000 -1 -1 -1 -1000 -1000 -1000 -10 0.750000",
    ]
    assert all(len(line.split()) == 18 for line in text.splitlines())


def test_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    n = 50
    t = KittiTracks(np.sort(rng.integers(0, 20, n)), np.arange(n, dtype=np.int64),
                    rng.choice(["car", "pedestrian", "cyclist"], n).astype("<U10"),
                    np.column_stack([rng.uniform(0, 1000, (n, 2)), rng.uniform(5, 200, (n, 2))]),
                    rng.uniform(-1, 16, n))
    path = tmp_path / "out" / "0004.txt"
    write_kitti_results(path, t)
    back = read_kitti_results(path, num_frames=20)
    order = np.lexsort((t.ids, t.classes, t.frames))
    np.testing.assert_array_equal(back.frames, t.frames[order])
    np.testing.assert_array_equal(back.ids, t.ids[order])
    np.testing.assert_array_equal(back.classes, t.classes[order])
    np.testing.assert_allclose(back.boxes, t.boxes[order], atol=2e-6)
    np.testing.assert_allclose(back.scores, t.scores[order], atol=1e-6)
    assert not [p for p in path.parent.iterdir() if p.name != "0004.txt"]  # no temporary file left


def test_from_mot_rows_shifts_frames_to_zero_based() -> None:
    t = KittiTracks.from_mot_rows(np.array([[1, 5, 10, 20, 30, 40, 0.9], [3, 6, 1, 2, 3, 4, 0.1]]), "car")
    assert t.frames.tolist() == [0, 2] and t.ids.tolist() == [5, 6] and t.classes.tolist() == ["car", "car"]
    np.testing.assert_array_equal(t.boxes[0], [10, 20, 30, 40])
    assert len(KittiTracks.from_mot_rows(np.zeros((0, 7)), "pedestrian")) == 0
    both = KittiTracks.concat([t, KittiTracks.from_mot_rows(np.array([[1, 5, 1, 1, 2, 2, 1.0]]), "pedestrian")])
    assert len(both) == 3 and both.classes.tolist() == ["car", "car", "pedestrian"]
    with pytest.raises(KittiError, match="frames >= 1"):
        KittiTracks.from_mot_rows(np.array([[0, 5, 10, 20, 30, 40, 0.9]]), "car")
    with pytest.raises(KittiError, match="class 'van'"):
        KittiTracks.from_mot_rows(np.array([[1, 5, 10, 20, 30, 40, 0.9]]), "van")


@pytest.mark.parametrize("row, needle", [
    ((-1, 1, "car", 0, 0, 5, 5, 1), "frame -1"),
    ((0, -2, "car", 0, 0, 5, 5, 1), "id -2"),
    ((0, 1, "van", 0, 0, 5, 5, 1), "class 'van'"),
    ((0, 1, "car", 0, 0, 0, 5, 1), "positive w and h"),
    ((0, 1, "car", 0, 0, 5, 5, float("nan")), "finite values"),
])
def test_invalid_rows_are_refused(tmp_path: Path, row: tuple, needle: str) -> None:
    with pytest.raises(KittiError, match=needle):
        write_kitti_results(tmp_path / "r.txt", tracks([row]))
    assert not (tmp_path / "r.txt").exists()


def test_repeated_id_in_a_frame_is_refused_per_class(tmp_path: Path) -> None:
    with pytest.raises(KittiError, match="car track id 1 appears more than once in frame 0"):
        write_kitti_results(tmp_path / "r.txt", tracks([(0, 1, "car", 0, 0, 5, 5, 1), (0, 1, "car", 9, 9, 5, 5, 1)]))
    # the same id in two classes is another track for TrackEval (classes are scored apart)
    write_kitti_results(tmp_path / "r.txt", tracks([(0, 1, "car", 0, 0, 5, 5, 1), (0, 1, "pedestrian", 9, 9, 5, 5, 1)]))
    assert len(read_kitti_results(tmp_path / "r.txt")) == 2


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600)])
def test_write_honours_the_umask(tmp_path: Path, umask: int, mode: int) -> None:
    old = os.umask(umask)
    try:
        write_kitti_results(tmp_path / "r.txt", tracks([(0, 1, "car", 0, 0, 5, 5, 1)]))
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "r.txt").stat().st_mode) == mode


def test_failed_write_keeps_the_previous_file(tmp_path: Path) -> None:
    path = tmp_path / "r.txt"
    write_kitti_results(path, tracks([(0, 1, "car", 0, 0, 5, 5, 1)]))
    before = path.read_text()
    os.chmod(tmp_path, 0o500)
    try:
        if os.access(tmp_path, os.W_OK):
            pytest.skip("running as a user who can write anywhere (root)")
        with pytest.raises(OutputError, match=f"{path}: cannot write results"):
            write_kitti_results(path, tracks([(1, 1, "car", 0, 0, 5, 5, 1)]))
    finally:
        os.chmod(tmp_path, 0o700)
    assert path.read_text() == before
    with pytest.raises(OutputError, match="is a folder"):
        write_kitti_results(tmp_path, tracks([(0, 1, "car", 0, 0, 5, 5, 1)]))


@pytest.mark.parametrize("line, needle", [
    ("0 1 Car -1 -1 -10 1 2 3 4", "r.txt:2: results row has 10 columns"),
    ("0 1 Van -1 -1 -10 1 2 3 4 -1 -1 -1 -1000 -1000 -1000 -10 1", "r.txt:2: type 'Van'"),
    ("0 1 Car -1 -1 -10 1 2 x 4 -1 -1 -1 -1000 -1000 -1000 -10 1", "r.txt:2: frame, id, box and score must be"),
    ("7 1 Car -1 -1 -10 1 2 3 4 -1 -1 -1 -1000 -1000 -1000 -10 1", r"r.txt:2: frame 7 is not a frame .* 0..4"),
    ("0 1.5 Car -1 -1 -10 1 2 3 4 -1 -1 -1 -1000 -1000 -1000 -10 1", "r.txt:2: id 1.5"),
    ("0 1 Car -1 -1 -10 3 2 3 4 -1 -1 -1 -1000 -1000 -1000 -10 1", "r.txt:2: box .* needs x2 > x1"),
    ("0 0 car -1 -1 -10 1 2 3 4 -1 -1 -1 -1000 -1000 -1000 -10 1", r"r.txt:2: car id 0 appears twice .*line 1"),
])
def test_reader_names_file_and_line(tmp_path: Path, line: str, needle: str) -> None:
    path = tmp_path / "r.txt"
    path.write_text("0 0 Car -1 -1 -10 1 2 3 4 -1 -1 -1 -1000 -1000 -1000 -10 1\n" + line + "\n")
    with pytest.raises(KittiError, match=needle):
        read_kitti_results(path, num_frames=5)


def test_reader_takes_17_columns_as_score_one_and_skips_blank_lines(tmp_path: Path) -> None:
    path = tmp_path / "r.txt"
    path.write_text("\n2 4 PEDESTRIAN 0 1 0.5 1 2 3 5 1 1 1 2 3 4 0.1\n\n")
    t = read_kitti_results(path)
    assert t.frames.tolist() == [2] and t.classes.tolist() == ["pedestrian"] and t.scores.tolist() == [1.0]
    assert t.boxes.tolist() == [[1, 2, 2, 3]]
    with pytest.raises(KittiError, match="results file not found"):
        read_kitti_results(tmp_path / "none.txt")


def test_write_failing_midway_leaves_the_previous_file_and_no_temporary(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "r.txt"
    write_kitti_results(path, tracks([(0, 1, "car", 0, 0, 5, 5, 1)]))
    before = path.read_text()

    def full_disk(*_args: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full_disk)
    with pytest.raises(OutputError, match="r.txt: cannot write results: No space left on device"):
        write_kitti_results(path, tracks([(1, 1, "car", 0, 0, 5, 5, 1)]))
    assert path.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["r.txt"]
