"""stmot_ros.runner on tiny sequences made in tmp_path: tracking, atomic results with normal permissions, and
the failures a user causes (a bad output folder, a full disk, a folder in the place of a results file, a
truncated or corrupt image, a frame rate that has to be guessed)."""
from __future__ import annotations

import errno
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stmot_ros.core.config import preset
from stmot_ros.errors import DatasetError, ImageError, OutputError
from stmot_ros.mot15 import MOTSequence
from stmot_ros.runner import TrackRun, prepare_output, results_path, save_run, track_sequence
from test.test_cli import FRAMES, damage_scan, tiny_sequence

REPO = Path(__file__).resolve().parents[1]


def run_of(rows: list[tuple[float, ...]], name: str = "Tiny") -> TrackRun:
    return TrackRun(name, np.array(rows, dtype=np.float64).reshape(-1, 7), 2, 1.0, 1.0)


# --- tracking ----------------------------------------------------------------------------------------------

def test_track_sequence_tracks_the_moving_box(tmp_path: Path) -> None:
    seq = MOTSequence.open(tiny_sequence(tmp_path))
    frames: list[int] = []
    run = track_sequence(seq, preset("default"), on_frame=frames.append)
    assert frames == list(range(1, FRAMES + 1)) and run.frames == FRAMES and run.name == "Tiny"
    assert run.rows.shape[1] == 7 and len(run.rows) > 0 and run.bad_images == ()
    assert set(run.rows[:, 1]) == {run.rows[0, 1]}  # one box, one identity
    assert np.allclose(run.rows[-1, 2:6], [10 + 2 * run.rows[-1, 0], 12, 16, 40], atol=2.0)


@pytest.mark.parametrize("damage", ["truncate", "zero-scan"])
def test_a_bad_image_is_an_error_naming_the_file_or_a_counted_skip(tmp_path: Path, damage: str) -> None:
    root = tiny_sequence(tmp_path)
    img = root / "img1" / "000004.jpg"
    if damage == "truncate":
        img.write_bytes(img.read_bytes()[:-300])
    else:
        damage_scan(img)
    seq = MOTSequence.open(root)
    with pytest.raises(ImageError, match=r"000004\.jpg: (truncated JPEG|corrupt image data)"):
        track_sequence(seq, preset("default"))
    seen: list[tuple[int, str]] = []
    run = track_sequence(seq, preset("default"), skip_bad_images=True, on_bad_image=lambda f, r: seen.append((f, r)))
    assert [f for f, _ in run.bad_images] == [f for f, _ in seen] == [4]
    assert "000004.jpg" in seen[0][1] and len(run.rows) > 0
    # without image features the image is never read, so it cannot fail
    motion = preset("default").replace(spatial=False, temporal=False)
    assert track_sequence(seq, motion).bad_images == ()


def test_a_missing_image_stays_an_error_with_skip_bad_images(tmp_path: Path) -> None:
    root = tiny_sequence(tmp_path)
    seq = MOTSequence.open(root)
    (root / "img1" / "000003.jpg").unlink()
    with pytest.raises(DatasetError, match=r"000003\.jpg: image file is missing"):
        track_sequence(seq, preset("default"), skip_bad_images=True)


def test_an_assumed_frame_rate_is_refused_when_a_sidecar_needs_it(tmp_path: Path) -> None:
    root = tiny_sequence(tmp_path, seqinfo=False)
    camera = {"fx": 80.0, "fy": 80.0, "cx": 48.0, "cy": 32.0, "width": 96, "height": 64, "mount_height": 1.5,
              "pitch": 0.0}
    (root / "scene.json").write_text(json.dumps({"camera": camera}))
    (root / "odom.csv").write_text("t,x,y,yaw\n0,0,0,0\n10,5,0,0\n")
    seq = MOTSequence.open(root)
    assert seq.info.frame_rate_assumed
    with pytest.raises(DatasetError, match=r"seqinfo\.ini: missing, and the frame rate places the odometry"):
        track_sequence(seq, preset("default"))
    assert track_sequence(seq, preset("default"), calibrate=False).frames == FRAMES
    given = MOTSequence.open(root, default_frame_rate=10.0)
    assert not given.info.frame_rate_assumed and given.info.frame_rate == 10.0
    assert track_sequence(given, preset("default")).frames == FRAMES


# --- writing results ---------------------------------------------------------------------------------------

def test_save_run_writes_atomically_with_the_umask(tmp_path: Path) -> None:
    out = tmp_path / "a" / "b"
    old = os.umask(0o027)
    try:
        path = save_run(run_of([(1, 1, 0, 0, 5, 5, 1.0)]), out)
    finally:
        os.umask(old)
    assert path == out / "Tiny.txt" and path.read_text() == "1,1,0.00,0.00,5.00,5.00,1.0000,-1,-1,-1\n"
    assert stat.S_IMODE(path.stat().st_mode) == 0o640  # 0666 less the umask, not mkstemp's 0600
    old = os.umask(0o022)
    try:
        save_run(run_of([(2, 1, 0, 0, 5, 5, 1.0)]), out)
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644 and path.read_text().startswith("2,1,")
    assert sorted(p.name for p in out.iterdir()) == ["Tiny.txt"]  # no temporary file left


def test_save_run_removes_an_incomplete_marker_of_earlier_results(tmp_path: Path) -> None:
    """``export --allow-incomplete`` left ``Tiny.txt.incomplete``; whole results written over it drop it, so that
    ``stmot eval`` does not refuse them."""
    (tmp_path / "Tiny.txt.incomplete").write_text("{}\n")
    save_run(run_of([(1, 1, 0, 0, 5, 5, 1.0)]), tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["Tiny.txt"]


def test_output_that_is_a_file(tmp_path: Path) -> None:
    target = tmp_path / "results.txt"
    target.write_text("keep\n")
    with pytest.raises(OutputError, match=r"results\.txt: is a file, not a folder"):
        prepare_output(target)
    with pytest.raises(OutputError, match=r"results\.txt: is a file"):
        save_run(run_of([(1, 1, 0, 0, 5, 5, 1.0)]), target)
    with pytest.raises(OutputError, match=r"results\.txt/sub: cannot create the results folder: Not a directory"):
        prepare_output(target / "sub")
    assert target.read_text() == "keep\n"


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into any folder whatever its mode")
def test_output_folder_without_write_permission(tmp_path: Path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        with pytest.raises(OutputError, match=r"locked: no permission to write"):
            prepare_output(locked)
        with pytest.raises(OutputError, match=r"locked/new: cannot create the results folder: Permission denied"):
            prepare_output(locked / "new")
    finally:
        locked.chmod(0o755)


def test_a_refused_file_creation_is_an_output_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """What a folder without write permission gives a user who is not root (EACCES from open), injected."""
    real = os.open

    def refuse(path: object, *args: object, **kwargs: object) -> int:
        if str(path).endswith(".tmp"):
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(path))
        return real(path, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(os, "open", refuse)
    with pytest.raises(OutputError, match=r"Tiny\.txt: cannot write results: Permission denied"):
        save_run(run_of([(1, 1, 0, 0, 5, 5, 1.0)]), tmp_path)


def test_results_path_that_is_a_folder(tmp_path: Path) -> None:
    (tmp_path / "Tiny.txt").mkdir()
    with pytest.raises(OutputError, match=r"Tiny\.txt: is a folder"):
        results_path(tmp_path, "Tiny")
    with pytest.raises(OutputError, match=r"Tiny\.txt: is a folder"):
        save_run(run_of([(1, 1, 0, 0, 5, 5, 1.0)]), tmp_path)
    assert results_path(tmp_path, "Other") == tmp_path / "Other.txt"


def test_disk_full_keeps_the_previous_results(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """ENOSPC where a full disk reports it (fsync of delayed writes), injected: the old file stays, no temp."""
    path = save_run(run_of([(1, 1, 0, 0, 5, 5, 1.0)]), tmp_path)
    before = path.read_bytes()

    def full(_fd: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OutputError, match=r"Tiny\.txt: cannot write results: No space left on device"):
        save_run(run_of([(1, 1, 0, 0, 5, 5, 1.0), (2, 1, 0, 0, 5, 5, 1.0)]), tmp_path)
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["Tiny.txt"]


SIZE_LIMITED = """
import resource, signal, sys
from stmot_ros.cli import main
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # a write past the limit fails with EFBIG instead of killing
resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[1]), int(sys.argv[1])))
sys.exit(main(["track", *sys.argv[2:], "-q"]))
"""


def test_a_write_the_system_refuses_is_one_line_and_exit_2(tmp_path: Path) -> None:
    """A real failed write from the kernel (EFBIG past RLIMIT_FSIZE, the closest to a full disk a test can
    make without mounting one): one line naming the results file, exit 2, the earlier results untouched."""
    root = tiny_sequence(tmp_path / "data")
    out = tmp_path / "out"
    out.mkdir()
    (out / "Tiny.txt").write_text("earlier\n")
    proc = subprocess.run([sys.executable, "-c", SIZE_LIMITED, "64", str(root), "-o", str(out)], cwd=REPO,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0].startswith("stmot track: error: ") and "Tiny.txt: cannot write results: File too large" in lines[0]
    assert (out / "Tiny.txt").read_text() == "earlier\n" and sorted(p.name for p in out.iterdir()) == ["Tiny.txt"]
