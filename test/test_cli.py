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
    from stmot_ros.cli import _convert_options, build_parser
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
