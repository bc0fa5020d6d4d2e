"""The ``stmot`` command line end to end on the shared TUD-Campus sequence, and its error handling."""
from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from stmot_ros.cli import main
from stmot_ros.evaluation import METRICS


def test_track_then_eval_writes_mot_files_and_json(mot15: Path, tmp_path: Path, capsys) -> None:
    seq = mot15 / "TUD-Campus"
    out = tmp_path / "res"
    assert main(["track", str(seq), "-o", str(out), "-q"]) == 0
    rows = np.loadtxt(out / "TUD-Campus.txt", delimiter=",")
    assert rows.shape[1] == 10 and rows[:, 0].min() >= 1 and rows[:, 0].max() <= 71
    assert (rows[:, 7:] == -1).all()
    assert "tracker fps" in capsys.readouterr().out
    js = tmp_path / "m.json"
    assert main(["eval", "--gt", str(seq), "--results", str(out), "--json", str(js)]) == 0
    table = capsys.readouterr().out
    assert "COMBINED" in table and "HOTA" in table
    data = json.loads(js.read_text())
    assert set(data) == {"sequences", "combined"}
    assert set(data["sequences"]["TUD-Campus"]) >= set(METRICS)
    assert set(data["combined"]) >= set(METRICS)


def test_paper_preset_and_overrides_run(mot15: Path, tmp_path: Path) -> None:
    seq = mot15 / "TUD-Campus"
    assert main(["track", str(seq), "-o", str(tmp_path), "-q", "--preset", "paper"]) == 0
    assert main(["track", str(seq), "-o", str(tmp_path), "-q", "--set", "spatial=false",
                 "--set", "temporal=false"]) == 0


def test_bench_json_layout(mot15: Path, tmp_path: Path) -> None:
    js = tmp_path / "b.json"
    assert main(["bench", str(mot15 / "TUD-Campus"), "--repeats", "1", "--json", str(js)]) == 0
    data = json.loads(js.read_text())
    entry = data["TUD-Campus"]
    assert entry["fps"] > 0 and entry["fps_no_features"] > 0
    assert {"clean", "flow", "features", "assignment"} <= set(entry["stages_ms"])


def _tiny_sequence(root: Path, det_text: str) -> Path:
    seq = root / "Tiny"
    (seq / "img1").mkdir(parents=True)
    (seq / "det").mkdir()
    for k in (1, 2):
        cv2.imwrite(str(seq / "img1" / f"{k:06d}.jpg"), np.full((48, 64, 3), 100, np.uint8))
    (seq / "det" / "det.txt").write_text(det_text)
    return seq


def test_bad_detection_row_names_file_and_line(tmp_path: Path, capsys) -> None:
    seq = _tiny_sequence(tmp_path, "1,-1,1,1,10,10,5,-1,-1,-1\n2,-1,1,1,nan,10,5,-1,-1,-1\n")
    assert main(["track", str(seq), "-o", str(tmp_path / "o"), "-q"]) == 2
    err = capsys.readouterr().err
    assert "det.txt:2" in err


def test_bad_config_value_is_reported(tmp_path: Path, capsys) -> None:
    seq = _tiny_sequence(tmp_path, "1,-1,1,1,10,10,5,-1,-1,-1\n")
    cfg = tmp_path / "c.yaml"
    cfg.write_text("nms_iou: 3\n")
    assert main(["track", str(seq), "-o", str(tmp_path / "o"), "-q", "--config", str(cfg)]) == 2
    assert "c.yaml: nms_iou" in capsys.readouterr().err


def test_eval_missing_results_names_sequence(mot15: Path, tmp_path: Path, capsys) -> None:
    assert main(["eval", "--gt", str(mot15 / "TUD-Campus"), "--results", str(tmp_path)]) == 2
    assert "TUD-Campus" in capsys.readouterr().err


def test_tracking_keeps_existing_results_when_it_fails(tmp_path: Path) -> None:
    seq = _tiny_sequence(tmp_path, "1,-1,1,1,10,10,5,-1,-1,-1\n")
    out = tmp_path / "o"
    out.mkdir()
    (out / "Tiny.txt").write_text("precious\n")
    (seq / "img1" / "000002.jpg").write_bytes(b"not a jpeg")
    assert main(["track", str(seq), "-o", str(out), "-q"]) == 2
    assert (out / "Tiny.txt").read_text() == "precious\n"


def test_option_defaults_come_from_the_library_dataclasses(monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    """With no options, demo and convert build their dataclasses' defaults (the parser holds none of its own),
    and the help shows those defaults."""
    import stmot_ros.demo
    from stmot_ros.bags import ConvertOptions
    from stmot_ros.cli import build_parser
    from stmot_ros.commands.bags import _convert_options
    from stmot_ros.demo import DemoOptions

    seen: list[DemoOptions] = []
    monkeypatch.setattr(stmot_ros.demo, "run_demo", lambda opts: seen.append(opts) or {})
    assert main(["demo"]) == 0 and seen == [DemoOptions()]
    assert main(["demo", "--duration", "3", "--size", "64x48", "--no-video"]) == 0
    assert seen[1] == DemoOptions(duration=3.0, size=(64, 48), video=False)
    assert _convert_options(build_parser().parse_args(["convert", "x"])) == ConvertOptions()
    assert _convert_options(build_parser().parse_args(["convert", "x", "--hfov", "90"])).hfov_deg == 90.0
    with pytest.raises(SystemExit):
        main(["demo", "-h"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"default {DemoOptions.duration:g}" in text and "default 1280x720" in text


def test_tables_keep_text_columns_as_text(capsys) -> None:
    from stmot_ros.cli import _print_table

    _print_table(["sequence", "frames", "fps"], [("05", 7, 12.345), ("TUD-Campus", 71, 100.0)])
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["sequence", "frames", "fps"]
    assert lines[2].split() == ["05", "7", "12.3"] and lines[3].split() == ["TUD-Campus", "71", "100.0"]


# --- stmot track: failures are one line and exit code 2, nothing already written is lost --------------------

FRAMES = 8
SEQINFO = "[Sequence]\nname={name}\nimDir=img1\nframeRate=10\nseqLength={n}\nimWidth=96\nimHeight=64\nimExt=.jpg\n"


def tiny_sequence(root: Path, name: str = "Tiny", seqinfo: bool = True) -> Path:
    """``FRAMES`` noise JPEGs (96x64) with one person-sized box moving right by 2 px a frame."""
    seq = root / name
    (seq / "img1").mkdir(parents=True)
    (seq / "det").mkdir()
    rng = np.random.default_rng(3)
    rows = []
    for k in range(1, FRAMES + 1):
        img = rng.integers(0, 255, (64, 96, 3), dtype=np.uint8)
        assert cv2.imwrite(str(seq / "img1" / f"{k:06d}.jpg"), img)
        rows.append(f"{k},-1,{10 + 2 * k},12,16,40,0.9,-1,-1,-1\n")
    (seq / "det" / "det.txt").write_text("".join(rows))
    if seqinfo:
        (seq / "seqinfo.ini").write_text(SEQINFO.format(name=name, n=FRAMES))
    return seq


def damage_scan(path: Path, count: int = 16) -> None:
    """Zero ``count`` bytes in the middle of the JPEG's entropy-coded data (headers and end marker intact)."""
    data = path.read_bytes()
    sos = data.index(b"\xff\xda")
    start = sos + 2 + int.from_bytes(data[sos + 2:sos + 4], "big")
    mid = (start + len(data) - 2) // 2
    path.write_bytes(data[:mid] + bytes(count) + data[mid + count:])


def _one_error_line(err: str, command: str = "track") -> str:
    lines = [line for line in err.strip().splitlines() if line]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"stmot {command}: error: "), err
    return lines[0]


def test_track_output_that_is_a_file(tmp_path: Path, capsys) -> None:
    seq = tiny_sequence(tmp_path / "data")
    target = tmp_path / "results.txt"
    target.write_text("keep\n")
    assert main(["track", str(seq), "-o", str(target), "-q"]) == 2
    assert "results.txt: is a file, not a folder" in _one_error_line(capsys.readouterr().err)
    assert target.read_text() == "keep\n"


def test_track_result_path_that_is_a_folder_keeps_the_earlier_sequences(tmp_path: Path, capsys) -> None:
    tiny_sequence(tmp_path / "data", "A")
    tiny_sequence(tmp_path / "data", "B")
    out = tmp_path / "out"
    (out / "B.txt").mkdir(parents=True)
    assert main(["track", str(tmp_path / "data"), "-o", str(out), "-q"]) == 2
    assert "B.txt: is a folder" in _one_error_line(capsys.readouterr().err)
    assert (out / "A.txt").is_file() and len(np.loadtxt(out / "A.txt", delimiter=",", ndmin=2)) > 0
    assert (out / "B.txt").is_dir() and sorted(p.name for p in out.iterdir()) == ["A.txt", "B.txt"]


@pytest.mark.parametrize("damage", ["truncate", "zero-scan"])
def test_track_bad_jpeg_names_the_file_or_is_skipped_with_a_count(tmp_path: Path, capsys, damage: str) -> None:
    seq = tiny_sequence(tmp_path / "data")
    img = seq / "img1" / "000005.jpg"
    if damage == "truncate":
        img.write_bytes(img.read_bytes()[: len(img.read_bytes()) // 2])
    else:
        damage_scan(img)
    out = tmp_path / "out"
    assert main(["track", str(seq), "-o", str(out), "-q"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "000005.jpg: " in line and ("truncated JPEG" in line or "corrupt image data" in line)
    assert not out.exists() or list(out.iterdir()) == []
    assert main(["track", str(seq), "-o", str(out), "-q", "--skip-bad-images"]) == 0
    err = capsys.readouterr().err
    assert "stmot track: warning: frame 5: " in err and "000005.jpg" in err and "without image features" in err
    assert "1 truncated or corrupt image(s) tracked without image features" in err
    assert (out / "Tiny.txt").is_file()


def test_track_without_seqinfo_says_which_frame_rate_it_assumed(tmp_path: Path, capsys) -> None:
    seq = tiny_sequence(tmp_path / "data", seqinfo=False)
    assert main(["track", str(seq), "-o", str(tmp_path / "o"), "-q"]) == 0
    err = capsys.readouterr().err
    assert "stmot track: warning: " in err and "seqinfo.ini is missing" in err and "assumed 30 Hz" in err
    assert main(["track", str(seq), "-o", str(tmp_path / "o"), "-q", "--frame-rate", "10"]) == 0
    assert "seqinfo.ini" not in capsys.readouterr().err


def test_an_os_error_naming_a_file_is_one_line(tmp_path: Path, capsys) -> None:
    """The net in main(): ``bench --json`` naming a folder (IsADirectoryError) is one line, exit 2."""
    seq = tiny_sequence(tmp_path / "data")
    (tmp_path / "b.json").mkdir()
    assert main(["bench", str(seq), "--repeats", "1", "--json", str(tmp_path / "b.json")]) == 2
    assert "b.json: Is a directory" in _one_error_line(capsys.readouterr().err, "bench")


def test_an_os_error_that_names_nothing_is_not_hidden(monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    """Only OSErrors that name a file or are the disk's become one line; any other is a bug and keeps its
    traceback. A disk error that names no file (a write to an open file) is one line too."""
    import errno

    import stmot_ros.commands.bags as bags

    def broken(_args: object) -> int:
        raise OSError(errno.EINVAL, "Invalid argument")

    def full(_args: object) -> int:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(bags, "cmd_info", broken)
    with pytest.raises(OSError, match="Invalid argument"):
        main(["info", "x"])
    monkeypatch.setattr(bags, "cmd_info", full)
    assert main(["info", "x"]) == 2
    assert "a write failed: No space left on device" in _one_error_line(capsys.readouterr().err, "info")
