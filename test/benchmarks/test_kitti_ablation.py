"""benchmarks/kitti_ablation.py: the settings file's parse, its one-line errors, and a run on a tiny KITTI folder
written by hand that writes one row per setting and the ego-motion table."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from benchmarks import kitti_ablation
from benchmarks.kitti_ablation import AblationError, parse_settings, sequence_motion
from stmot_ros.core.config import load_config
from stmot_ros.kitti.dataset import find_kitti_sequences
from test.kitti.conftest import write_tiny_kitti

KITTI_CONFIG = kitti_ablation.DEFAULT_CONFIG


def _write(path: Path, *lines: str) -> Path:
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_parse_builds_each_setting_on_the_base(tmp_path: Path) -> None:
    f = _write(tmp_path / "s.jsonl",
               '{"name": "full"}',
               "",
               '{"name": "no ego", "ego_motion_compensation": false}',
               '{"name": "default", "preset": "default"}',
               '{"name": "raw", "calibrate": false, "safe_distance": 50}',
               '{"name": "no ped overrides", "class_overrides": ""}')
    full, no_ego, default, raw, no_ped = parse_settings(f)
    base = load_config(KITTI_CONFIG, base="vehicle")
    assert (full.name, full.preset, full.calibrate, full.overrides, full.line) == ("full", "vehicle", True, {}, 1)
    assert full.cfg == base and (base.min_confidence, base.high_confidence) == (1.0, 2.0)  # the kitti config on vehicle
    assert no_ego.cfg == base.replace(ego_motion_compensation=False) and no_ego.line == 3  # blank line skipped
    assert default.cfg == load_config(KITTI_CONFIG, base="default") and default.preset == "default"
    assert raw.calibrate is False and raw.overrides == {"safe_distance": 50} and raw.cfg.safe_distance == 50.0
    assert no_ped.cfg.class_overrides == "" and base.class_overrides != ""
    # --config '' (None): the bare preset
    assert parse_settings(f, "default", None)[0].cfg == load_config(None, base="default")


@pytest.mark.parametrize("line, message", [
    ("{not json", "not valid JSON"),
    ("[1, 2]", "expected a JSON object of settings, got list"),
    ('{"name": "b", "nms_iou": 7}', "nms_iou"),
    ('{"name": "b", "no_such_setting": 1}', "unknown tracker setting 'no_such_setting'"),
    ('{"name": "b", "preset": "fast"}', "field 'preset' 'fast' is not one of"),
    ('{"name": "b", "calibrate": "no"}', "field 'calibrate' must be true or false"),
    ('{"name": ""}', "field 'name' must be a non-empty string"),
    ('{"name": "a"}', "field 'name' 'a' is already used on line 1"),
])
def test_a_bad_line_is_named(tmp_path: Path, line: str, message: str) -> None:
    f = _write(tmp_path / "s.jsonl", '{"name": "a"}', line)
    with pytest.raises(AblationError) as e:
        parse_settings(f)
    assert str(e.value).startswith(f"{f}:2: ") and message in str(e.value)


def test_main_exits_2_with_one_line_naming_the_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    root = write_tiny_kitti(tmp_path / "kitti")
    f = _write(tmp_path / "s.jsonl", '{"name": "a"}', '{"name": "b", "min_hits": -1}')
    md = tmp_path / "out.md"
    assert kitti_ablation.main([str(f), "--kitti", str(root), "--markdown", str(md)]) == 2
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and err.startswith(f"kitti_ablation: {f}:2: ") and "min_hits" in err
    assert "Traceback" not in err and out == "" and not md.exists()  # nothing tracked before every line is checked
    assert kitti_ablation.main([str(tmp_path / "none.jsonl"), "--kitti", str(root)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "none.jsonl: cannot read settings" in err
    assert kitti_ablation.main([str(f.with_name("e.jsonl")), "--kitti", str(tmp_path / "nope")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    good = _write(tmp_path / "g.jsonl", '{"name": "a"}')
    # a bad config file is named as itself, not as line 1; an output folder that does not exist before tracking
    assert kitti_ablation.main([str(good), "--kitti", str(root), "--config", str(tmp_path / "no.yaml")]) == 2
    no_yaml = tmp_path / "no.yaml"
    assert capsys.readouterr().err == f"kitti_ablation: {no_yaml}: cannot read: No such file or directory\n"
    assert kitti_ablation.main([str(good), "--kitti", str(root), "--json", str(tmp_path / "no" / "x.json")]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "cannot write: folder" in err


def test_sequence_motion_from_the_poses(tmp_path: Path) -> None:
    seq, = find_kitti_sequences(write_tiny_kitti(tmp_path, frames=4))
    m = sequence_motion(seq)
    # identity rotations 1 m apart along camera z (forward): 3 m driven, no turning
    assert m.distance_m == pytest.approx(3.0) and m.total_abs_yaw_deg == pytest.approx(0.0)


def _tiny_kitti_one_steady_car(root: Path) -> Path:
    """The tiny folder with a detection of the labelled Car (id 7) at its ground-truth box in all 4 frames."""
    write_tiny_kitti(root)
    (root / "det/pointrcnn/Car/0001.txt").write_text(
        "".join(f"{f},2,{100 + 10 * f}.0,100.0,{200 + 10 * f}.0,180.0,8.5\n" for f in range(4)))
    return root


def test_run_writes_one_row_per_setting_and_the_ego_table(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    root = _tiny_kitti_one_steady_car(tmp_path / "kitti")
    names = ["full", "no ego", "heading only", "no size priors", "raw"]
    f = _write(tmp_path / "s.jsonl", '{"name": "full"}', '{"name": "no ego", "ego_motion_compensation": false}',
               '{"name": "heading only", "ego_motion_translation": false}',
               '{"name": "no size priors", "size_priors": false}',
               '{"name": "raw", "calibrate": false, "size_priors": false}')
    md, js = tmp_path / "out.md", tmp_path / "out.json"
    assert kitti_ablation.main([str(f), "--kitti", str(root), "--markdown", str(md), "--json", str(js)]) == 0
    capsys.readouterr()
    settings_part, ego_part = md.read_text(encoding="utf-8").split("\n\n")
    rows = settings_part.strip().split("\n")
    assert rows[0] == ("| setting | car HOTA | car MOTA | car IDF1 | pedestrian HOTA | pedestrian MOTA | "
                       "pedestrian IDF1 | car IDS | car HOTA 0001 |")
    cells = {r.strip("| ").split(" | ")[0]: r.strip("| ").split(" | ")[1:] for r in rows[2:]}
    assert list(cells) == names
    # vehicle confirms a car at its first frame when it scores at least the 70 % quantile of the car scores so
    # far (fast_confirm_quantile 0.7 for cars; the first detection of the stream is its own quantile) and
    # reports the detection box: all 4 frames exactly (IoU 1), one id: MOTA, IDF1 and HOTA 100. Nothing of the
    # pedestrian class is labelled or confirmed: HOTA 0, MOTA 0
    steady = ["100.0", "100.0", "100.0", "0.0", "0.0", "0.0", "0", "100.0"]
    for n in ("full", "no ego", "heading only", "raw"):
        assert cells[n] == steady, n
    # without size priors the box foot (180 px, 7.15 px below cy = 172.85) puts the car at
    # 1.65 m * 721.54 / 7.15 = 167 m, beyond the safe distance (80 m): dropped, nothing reported. With them,
    # its 80 px height at 1.50 m gives 721.54 * 1.50 / 80 = 13.5 m. Uncalibrated frames ("raw", no size priors
    # either) apply no distance, so the car stays
    assert cells["no size priors"] == ["0.0", "0.0", "0.0", "0.0", "0.0", "0.0", "0", "0.0"]
    ego = ego_part.strip().split("\n")
    assert ego[0] == ("| seq | distance m | total \\|yaw\\| deg | car HOTA off | car HOTA heading only | "
                      "car HOTA full | ped HOTA off | ped HOTA heading only | ped HOTA full |")
    # identity rotations 1 m apart: 3 m driven, no turn; no pedestrian counts, so no pedestrian figure
    assert ego[2] == "| 0001 | 3.0 | 0.0 | 100.0 | 100.0 | 100.0 | – | – | – |"
    assert ego[3] == "| combined | 3.0 | 0.0 | 100.0 | 100.0 | 100.0 | 0.0 | 0.0 | 0.0 |"
    data = json.loads(js.read_text(encoding="utf-8"))
    assert [s["name"] for s in data["settings"]] == names
    assert data["settings"][4]["calibrate"] is False and data["settings"][4]["overrides"] == {"size_priors": False}
    assert data["sequences"]["0001"]["distance_m"] == pytest.approx(3.0)
    car = data["settings"][0]["classes"]["car"]["combined"]
    assert (car["FN"], car["FP"], car["IDS"]) == (0, 0, 0) and math.isclose(car["MOTA"], 100.0)


def test_without_the_three_ego_settings_there_is_no_ego_table(tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    root = write_tiny_kitti(tmp_path / "kitti")
    f = _write(tmp_path / "s.jsonl", '{"name": "full"}', '{"name": "no ego", "ego_motion_compensation": false}')
    md = tmp_path / "out.md"
    assert kitti_ablation.main([str(f), "--kitti", str(root), "--markdown", str(md)]) == 0
    capsys.readouterr()
    text = md.read_text(encoding="utf-8")
    assert "\n\n" not in text and len(text.strip().split("\n")) == 4
