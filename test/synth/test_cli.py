"""``stmot synth`` on the command line, and ``stmot track`` / ``stmot eval`` on the MOTChallenge folder."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from stmot_ros.cli import main


def test_synth_track_eval(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "bags" / "drive"
    assert main(["synth", "-o", str(out), "--preset", "clean", "--seed", "3", "--duration", "1.5", "--fps", "10",
                 "--size", "480x270", "-q"]) == 0
    assert "frames/s" in capsys.readouterr().out
    mot = tmp_path / "bags" / "drive_mot"
    scene = json.loads((mot / "scene.json").read_text())
    assert scene["options"]["seed"] == 3 and scene["options"]["name"] == "drive" and len(scene["frames"]) == 15
    assert (out / "metadata.yaml").is_file() and len(list((mot / "img1").glob("*.jpg"))) == 15
    # the ground truth scored as results is perfect; the tracker runs on the folder
    res = tmp_path / "res"
    res.mkdir()
    (res / "drive.txt").write_text((mot / "gt" / "gt.txt").read_text())
    assert main(["eval", "--gt", str(mot), "--results", str(res), "--json", str(tmp_path / "m.json")]) == 0
    metrics = json.loads((tmp_path / "m.json").read_text())["sequences"]["drive"]
    assert metrics["MOTA"] == 100.0 and metrics["IDF1"] == 100.0
    assert main(["track", str(mot), "-o", str(tmp_path / "tracks"), "-q"]) == 0
    assert (tmp_path / "tracks" / "drive.txt").is_file()
    capsys.readouterr()
    # an existing output is refused (exit 2) unless --overwrite
    assert main(["synth", "-o", str(out), "--duration", "0.5", "--no-images", "-q"]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["synth", "-o", str(out), "--duration", "0.5", "--no-images", "--overwrite", "-q"]) == 0
    assert json.loads((mot / "scene.json").read_text())["options"]["images"] is False
    assert not any(p.name.startswith(".") for p in out.parent.iterdir())


@pytest.mark.parametrize("argv, message", [(["--preset", "nope"], "preset"), (["--set", "walkers=-3"], "walkers"),
                                           (["--set", "bogus=1"], "bogus"), (["--set", "novalue"], "KEY=VALUE")])
def test_bad_options_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str],
                            message: str) -> None:
    assert main(["synth", "-o", str(tmp_path / "x"), "-q", *argv]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_a_failure_leaves_nothing_behind(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from stmot_ros.synth import generate, preset
    from stmot_ros.synth.frame import FrameBuilder

    calls = {"n": 0}
    real = FrameBuilder.build

    def failing(self, *a, **k):  # type: ignore[no-untyped-def]
        calls["n"] += 1
        if calls["n"] == 5:
            raise KeyboardInterrupt
        return real(self, *a, **k)

    monkeypatch.setattr(FrameBuilder, "build", failing)
    with pytest.raises(KeyboardInterrupt):
        generate(preset("clean", duration=1.0, width=320, height=180), tmp_path / "run")
    assert list(tmp_path.iterdir()) == []
