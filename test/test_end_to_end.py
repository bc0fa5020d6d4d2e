"""End to end over real DDS, with no flags: bag -> ``stmot node`` (own process) -> replay + record -> export -> eval.

The README's pipeline, command for command, in a scratch folder::

    stmot convert SEQ -o bags            (or: stmot synth -o bags/drive)
    stmot node &
    stmot replay bags/SEQ --lockstep --record rec      (or --rate 1 --record rec)
    stmot export rec -o res/SEQ.txt
    stmot eval --gt SEQ --results res

The transport must change nothing: the exported rows equal ``stmot track SEQ`` row for row, in lockstep and
at the recorded rate, on TUD-Campus and on a generated drive (calibration from camera_info, /tf_static and
/odom). The player learns by itself how far ahead it may run when the node holds frames back
(``preset:=near-online``).
"""
from __future__ import annotations

import signal
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np
import pytest

from test.ros_env import DomainClaim, claim_domain

pytest.importorskip("vision_msgs.msg")


def stmot(*args: str, cwd: Path, env: dict[str, str] | None = None,
          timeout: float = 300) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", "stmot_ros.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)
    assert proc.returncode == 0, f"stmot {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc


@contextmanager
def stmot_node(claim: DomainClaim, log: Path, *ros_args: str) -> Iterator[subprocess.Popen]:
    """``stmot node [--ros-args ...]`` in its own process, stopped with SIGINT (it must exit 0)."""
    argv = [sys.executable, "-m", "stmot_ros.cli", "node", *(("--ros-args", *ros_args) if ros_args else ())]
    with open(log, "wb") as out:
        proc = subprocess.Popen(argv, env=claim.env(), stdout=out, stderr=subprocess.STDOUT)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, f"stmot node exited with {proc.returncode}:\n{log.read_text()}"


def _rows(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", ndmin=2)


@pytest.fixture(scope="module")
def campus(mot15: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(scratch folder with bags/TUD-Campus converted with no options, the sequence folder)."""
    root = tmp_path_factory.mktemp("e2e_campus")
    seq = mot15 / "TUD-Campus"
    stmot("convert", str(seq), "-o", "bags", cwd=root)
    stmot("track", str(seq), "-o", "offline", cwd=root)
    return root, seq


@pytest.fixture(scope="module")
def drive(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(scratch folder with a short generated drive in bags/drive, its MOT folder bags/drive_mot)."""
    root = tmp_path_factory.mktemp("e2e_drive")
    stmot("synth", "-o", "bags/drive", "--duration", "4", "--size", "480x270", "-q", cwd=root)
    stmot("track", "bags/drive_mot", "-o", "offline", cwd=root)
    return root, root / "bags" / "drive_mot"


def _pipeline(root: Path, work: Path, seq: Path, name: str, mode: str, *node_args: str) -> str:
    """Run node + replay + export + eval with no other options from ``work``; returns the eval table."""
    work.mkdir()
    bag = root / "bags" / name
    replay = ["--lockstep"] if mode == "lockstep" else ["--rate", "1"]
    with claim_domain() as claim, stmot_node(claim, work / "node.log", *node_args):
        played = stmot("replay", str(bag), *replay, "--record", "rec", cwd=work, env=claim.env())
    assert "recorded" in played.stdout
    stmot("export", "rec", "-o", f"res/{name}.txt", cwd=work)
    return stmot("eval", "--gt", str(seq), "--results", "res", cwd=work).stdout


@pytest.mark.parametrize("mode", ["lockstep", "rate1"])
def test_zero_flag_pipeline_equals_stmot_track_on_mot15(campus: tuple[Path, Path], tmp_path: Path,
                                                         mode: str) -> None:
    root, seq = campus
    table = _pipeline(root, tmp_path / "run", seq, "TUD-Campus", mode)
    online, ref = _rows(tmp_path / "run" / "res" / "TUD-Campus.txt"), _rows(root / "offline" / "TUD-Campus.txt")
    assert online.shape == ref.shape, f"{len(online)} rows through the node vs {len(ref)} offline"
    np.testing.assert_allclose(online, ref, atol=0.011)  # both written with 2 decimals
    assert table == stmot("eval", "--gt", str(seq), "--results", "offline", cwd=root).stdout


@pytest.mark.parametrize("mode", ["lockstep", "rate1"])
def test_zero_flag_pipeline_equals_stmot_track_on_a_generated_drive(drive: tuple[Path, Path], tmp_path: Path,
                                                                    mode: str) -> None:
    root, mot = drive
    _pipeline(root, tmp_path / "run", mot, "drive", mode)
    online, ref = _rows(tmp_path / "run" / "res" / "drive.txt"), _rows(root / "offline" / "drive.txt")
    assert len(ref) > 50 and online.shape == ref.shape, (online.shape, ref.shape)
    np.testing.assert_allclose(online, ref, atol=0.011)
    log = (tmp_path / "run" / "node.log").read_text()
    assert "camera mount from /tf_static" in log and "no odometry received" not in log


def test_lockstep_runs_ahead_of_a_node_that_holds_frames_back(campus: tuple[Path, Path], tmp_path: Path) -> None:
    """The near-online node reports each frame 5 frames late: the player reads its output_lag and publishes
    that far ahead, so the rows equal ``stmot track --preset near-online`` (no frame waited for a flush)."""
    root, seq = campus
    stmot("track", str(seq), "-o", str(tmp_path / "offline"), "--preset", "near-online", cwd=root)
    work = tmp_path / "run"
    work.mkdir()
    with claim_domain() as claim, stmot_node(claim, work / "node.log", "-p", "preset:=near-online"):
        played = stmot("replay", str(root / "bags" / "TUD-Campus"), "--lockstep", "--record", "rec", cwd=work,
                       env=claim.env())
    assert "reports each frame 5 frames late (output_lag): publishing up to 5 frames ahead" in played.stderr
    stmot("export", "rec", "-o", "res/TUD-Campus.txt", cwd=work)
    online, ref = _rows(work / "res" / "TUD-Campus.txt"), _rows(tmp_path / "offline" / "TUD-Campus.txt")
    assert online.shape == ref.shape
    np.testing.assert_allclose(online, ref, atol=0.011)  # a stall mid-stream would have flushed frames early
