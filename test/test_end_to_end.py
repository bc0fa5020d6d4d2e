"""End to end over real DDS, with no flags: bag -> ``stmot node`` (own process) -> replay + record -> export -> eval.

The README's pipeline, command for command, in a scratch folder::

    stmot convert SEQ -o bags            (or: stmot synth -o bags/drive)
    stmot node &
    stmot replay bags/SEQ --lockstep --record rec      (or --rate 1 --record rec)
    stmot export rec -o res/SEQ.txt
    stmot eval --gt SEQ --results res

The transport must change nothing: the exported rows equal ``stmot track SEQ`` row for row, in lockstep and
at the recorded rate, on TUD-Campus and on a generated drive (calibration from camera_info, /tf_static and
/odom). At the recorded rate the node runs with ``reliable:=true``: the player starts once its publishers have
matched the node's subscriptions, and a best-effort subscription (the node's default, the sensor-data profile)
that has not yet matched the player's publishers in turn drops the first frames; a reliable one gets them
again from the publishers' history. In lockstep a frame waits for its output, so nothing is lost unseen. The player learns by itself how far ahead it may run when the node holds frames back
(``preset:=near-online``).
"""
from __future__ import annotations

import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np
import pytest

from stmot_ros.bags.info import bag_info
from test.node.harness import node_process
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
    with node_process(claim, ros_args, log, command=[sys.executable, "-m", "stmot_ros.cli", "node"]) as proc:
        yield proc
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
    if mode == "rate1":
        node_args = ("-p", "reliable:=true", *node_args)
    with claim_domain() as claim, stmot_node(claim, work / "node.log", *node_args):
        played = stmot("replay", str(bag), *replay, "--record", "rec", cwd=work, env=claim.env())
    assert "recorded" in played.stdout
    custom = bag_info(work / "rec").custom_data  # what export needs, from the played bag
    assert custom["stmot.sequence"] == name and float(custom["stmot.frame_rate"]) > 0, custom
    assert "images on /camera/image_raw/compressed (compressed)" in (work / "node.log").read_text()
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


def _replay_fails(bag: Path, claim: DomainClaim, cwd: Path, *args: str) -> str:
    """``stmot replay BAG --lockstep ARGS`` must fail with exit code 2 and one error line; returns stderr."""
    proc = subprocess.run([sys.executable, "-m", "stmot_ros.cli", "replay", str(bag), "--lockstep", *args],
                          cwd=cwd, env=claim.env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1, proc.stderr
    return proc.stderr


def _wait_for_log(log: Path, text: str, timeout: float = 30.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        content = log.read_text(errors="replace")
        if text in content:
            return content
        time.sleep(0.05)
    raise AssertionError(f"{log}: no {text!r} within {timeout} s:\n{log.read_text(errors='replace')}")


def test_replay_with_no_node_says_nothing_subscribes(campus: tuple[Path, Path], tmp_path: Path) -> None:
    root, _ = campus
    with claim_domain() as claim:
        line = _replay_fails(root / "bags" / "TUD-Campus", claim, tmp_path, "--wait-timeout", "2")
    assert "stmot replay: waiting for a node publishing /tracks" in line  # after a second, once
    assert "within 2.0 s nothing subscribes to" in line and "nothing publishes the output topic /tracks" in line
    assert "/camera/image_raw/compressed" in line and "/detections" in line and "ROS_DOMAIN_ID" in line


def test_replay_names_the_bag_topics_a_node_does_not_subscribe_to(campus: tuple[Path, Path],
                                                                   tmp_path: Path) -> None:
    root, _ = campus
    with claim_domain() as claim, stmot_node(claim, tmp_path / "node.log", "-r", "camera/image_raw:=/front/image",
                                             "-r", "detections:=/front/detections"):
        line = _replay_fails(root / "bags" / "TUD-Campus", claim, tmp_path)
    assert "/stmot_node (publishing /tracks) does not subscribe to" in line
    assert "/camera/image_raw/compressed" in line.split("it subscribes to")[0]
    assert "/front/image/compressed" in line.split("it subscribes to")[1] and "/front/detections" in line


def test_a_node_started_twice_on_one_domain_is_named(campus: tuple[Path, Path], tmp_path: Path) -> None:
    """Both nodes say that /tracks has two publishers (one ERROR line each, and ERROR diagnostics); the node
    waiting without input says for what; lockstep refuses to run against two producers."""
    root, _ = campus
    logs = [tmp_path / "node1.log", tmp_path / "node2.log"]
    with claim_domain() as claim, stmot_node(claim, logs[0]), stmot_node(claim, logs[1]):
        for log in logs:
            content = _wait_for_log(log, "/tracks has 2 publishers (/stmot_node, /stmot_node)")
            assert content.count("has 2 publishers") == 1 and "is the node running twice" in content
            assert "waiting for input on /camera/image_raw/compressed (compressed) or /camera/image_raw (raw) " \
                   "and /detections" in content
        line = _replay_fails(root / "bags" / "TUD-Campus", claim, tmp_path)
    assert "/tracks has 2 publishers (/stmot_node, /stmot_node); lockstep needs exactly one" in line


@pytest.mark.parametrize("fmt", ["sqlite3", "ros1"])
def test_a_bag_rewritten_as_sqlite3_or_ros1_replays_like_the_mcap_original(campus: tuple[Path, Path],
                                                                            tmp_path: Path, fmt: str) -> None:
    """``rosbags-convert`` of the converted bag into rosbag2 SQLite 3 and into a ROS 1 .bag: the zero-flag
    pipeline gives the rows of the MCAP original (which equal ``stmot track``, shown above)."""
    from test.bags.formats import rewrite_bag

    root, seq = campus
    bag = rewrite_bag(root / "bags" / "TUD-Campus",
                      tmp_path / ("TUD-Campus.bag" if fmt == "ros1" else "TUD-Campus"), fmt)
    work = tmp_path / "run"
    work.mkdir()
    with claim_domain() as claim, stmot_node(claim, work / "node.log"):
        stmot("replay", str(bag), "--lockstep", "--record", "rec", cwd=work, env=claim.env())
    assert bag_info(work / "rec").custom_data["stmot.sequence"] == "TUD-Campus"
    stmot("export", "rec", "-o", "res/TUD-Campus.txt", cwd=work)
    online, ref = _rows(work / "res" / "TUD-Campus.txt"), _rows(root / "offline" / "TUD-Campus.txt")
    assert online.shape == ref.shape
    np.testing.assert_allclose(online, ref, atol=0.011)
