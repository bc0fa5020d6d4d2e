"""Same seed -> byte-identical bag and MOT files; a different seed -> a different scene."""
from __future__ import annotations

from pathlib import Path

from stmot_ros.synth import generate, preset


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_same_seed_same_bytes_other_seed_other_scene(tmp_path: Path) -> None:
    o = preset("default", duration=2.0, width=480, height=270, seed=7, name="run")
    a = generate(o, tmp_path / "a" / "run")
    b = generate(o, tmp_path / "b" / "run")
    fa, fb = _files(a.bag), _files(b.bag)
    assert fa.keys() == {"metadata.yaml", "run.mcap"}
    assert fa == fb
    ma, mb = _files(a.mot_dir), _files(b.mot_dir)
    assert {"seqinfo.ini", "det/det.txt", "gt/gt.txt", "scene.json", "odom.csv", "camera.yaml",
            "img1/000001.jpg"} <= ma.keys()
    assert ma == mb
    c = generate(o.replace(seed=8), tmp_path / "c" / "run")
    fc, mc = _files(c.bag), _files(c.mot_dir)
    assert fc["run.mcap"] != fa["run.mcap"]
    assert mc["gt/gt.txt"] != ma["gt/gt.txt"] and mc["det/det.txt"] != ma["det/det.txt"]
    assert mc["img1/000001.jpg"] != ma["img1/000001.jpg"]


def test_rendering_does_not_change_the_detections(tmp_path: Path) -> None:
    """Visibility comes from the label image, which is drawn the same with or without colour."""
    o = preset("default", duration=1.5, width=480, height=270, seed=2, name="run")
    with_images = generate(o, tmp_path / "a" / "run")
    without = generate(o.replace(images=False), tmp_path / "b" / "run")
    for rel in ("det/det.txt", "gt/gt.txt", "odom.csv"):
        assert (with_images.mot_dir / rel).read_bytes() == (without.mot_dir / rel).read_bytes()
    assert not (without.mot_dir / "img1").exists()
