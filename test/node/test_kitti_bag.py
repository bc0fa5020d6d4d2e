"""The node over real DDS equals ``stmot track`` on a KITTI bag: a real drive, no images, three classes.

As the MOT15 pipeline (test/test_end_to_end.py), command for command in a scratch folder, on the first 60 frames
of KITTI sequence 0000 (a copy of them in the scratch folder; the shared data is read in place)::

    stmot convert k60 -o bags          (/detections with car / pedestrian / cyclist, /odom, /tf_static, camera_info)
    stmot track k60 -o offline         (KITTI results)
    stmot node --ros-args -p use_images:=false &
    stmot replay bags/0000 --lockstep --lockstep-topic /detections --record rec   (or --rate 1 --record rec)
    stmot export rec -o res/0000.txt

The node pairs each detection array with odometry and camera_info alone (the camera mount from /tf_static) and
tracks each class apart; every track it publishes - frame, id, class and box - is one of ``stmot track``'s
rows, and none is missing. With a 30 m safe distance (so that a car of these 60 frames leaves the circle), each
``tracks/exits`` message equals a row of ``stmot track --exits``.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from test.kitti.conftest import kitti_root
from test.node.harness import node_process
from test.ros_env import claim_domain

pytest.importorskip("vision_msgs.msg")

FRAMES = 60
SEQ = "0000"
EXIT_DISTANCE = 30.0


def stmot(*args: str, cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", "stmot_ros.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, f"stmot {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc


def _first_frames(src: Path, dst: Path, n: int) -> Path:
    """A KITTI folder with the first ``n`` frames of sequence SEQ of ``src`` (labels, poses, detections)."""
    def keep(path: Path, frame_of) -> str:  # type: ignore[no-untyped-def]
        return "".join(line for line in path.read_text().splitlines(True) if line.strip() and frame_of(line) < n)
    for sub in ("calib", "label_02", "poses"):
        (dst / sub).mkdir(parents=True)
    (dst / "calib" / f"{SEQ}.txt").write_text((src / "calib" / f"{SEQ}.txt").read_text())
    (dst / "poses" / f"{SEQ}.txt").write_text("".join((src / "poses" / f"{SEQ}.txt").read_text().splitlines(True)[:n]))
    (dst / "label_02" / f"{SEQ}.txt").write_text(keep(src / "label_02" / f"{SEQ}.txt", lambda s: int(s.split()[0])))
    for cls_dir in sorted((src / "det").glob("*/*")):
        out = dst / cls_dir.relative_to(src)
        out.mkdir(parents=True)
        (out / f"{SEQ}.txt").write_text(keep(cls_dir / f"{SEQ}.txt", lambda s: int(s.split(",")[0])))
    return dst


@pytest.fixture(scope="module")
def kitti60(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Scratch folder with k60/ (the first 60 frames of 0000), bags/0000, offline/0000.txt and, at a 30 m safe
    distance, exits/0000.txt and exits/0000.exits.csv."""
    src = kitti_root()
    if src is None or not (src / "poses" / f"{SEQ}.txt").is_file():
        pytest.skip("KITTI data not found: set STMOT_KITTI or place it at ../shared/kitti")
    root = tmp_path_factory.mktemp("kitti_node")
    _first_frames(src, root / "k60", FRAMES)
    stmot("convert", "k60", "-o", "bags", cwd=root)
    stmot("track", "k60", "-o", "offline", cwd=root)
    stmot("track", "k60", "-o", "exits", "--exits", "--set", f"safe_distance={EXIT_DISTANCE}", cwd=root)
    return root


def _offline(path: Path) -> list[tuple[int, int, str, float, float, float, float]]:
    """(KITTI frame, id, class lowercased, tlwh box) of each row of a KITTI results file."""
    rows = []
    for line in path.read_text().splitlines():
        p = line.split()
        x1, y1, x2, y2 = map(float, p[6:10])
        rows.append((int(p[0]), int(p[1]), p[2].lower(), x1, y1, x2 - x1, y2 - y1))
    return sorted(rows)


def _recorded(rec: Path) -> list[tuple[int, int, str, float, float, float, float]]:
    """(KITTI frame, id, class id, tlwh box) of each track the recording's /tracks holds."""
    from msg_adapters.vision import detection_array_rows
    from stmot_ros.bags.reader import BagReader
    rows = []
    with BagReader(rec) as reader:
        clock = reader.frame_clock()
        for _, msg in reader.messages("/tracks"):
            tracks = detection_array_rows(msg)
            frame = clock.frame(tracks.stamp_ns) - 1  # the bag numbers KITTI frame k as k + 1
            rows += [(frame, int(i), c, *map(float, b)) for b, i, c in zip(tracks.boxes, tracks.ids, tracks.class_ids)]
    return sorted(rows)


@pytest.mark.parametrize("mode", ["lockstep", "rate1"])
def test_the_node_without_images_equals_stmot_track_on_a_kitti_bag(kitti60: Path, tmp_path: Path, mode: str) -> None:
    work = tmp_path / "run"
    work.mkdir()
    replay = ["--lockstep", "--lockstep-topic", "/detections"] if mode == "lockstep" else ["--rate", "1"]
    node_args = ["-p", "use_images:=false", *(["-p", "reliable:=true"] if mode == "rate1" else [])]
    log = work / "node.log"
    with claim_domain() as claim:
        with node_process(claim, node_args, log, command=[sys.executable, "-m", "stmot_ros.cli", "node"]) as proc:
            played = stmot("replay", str(kitti60 / "bags" / SEQ), *replay, "--record", "rec", cwd=work,
                           env=claim.env())
        assert proc.returncode == 0, log.read_text()
    assert f"recorded {FRAMES} messages" in played.stdout, played.stdout
    text = log.read_text()
    assert "tracking /detections without images (use_images false)" in text
    assert "camera mount from /tf_static (base_link -> camera): height 1.650 m" in text
    assert "no odometry received" not in text and "no camera_info received" not in text
    want, got = _offline(kitti60 / "offline" / f"{SEQ}.txt"), _recorded(work / "rec")
    assert len(want) > 200 and {r[2] for r in want} == {"car", "pedestrian", "cyclist"}
    assert [r[:3] for r in got] == [r[:3] for r in want], "frames, ids or classes differ"
    np.testing.assert_allclose([r[3:] for r in got], [r[3:] for r in want], atol=1e-5)  # KITTI: 6 decimals
    stmot("export", "rec", "-o", f"res/{SEQ}.txt", cwd=work)  # and the MOT rows stmot eval reads: the same boxes
    exported = np.loadtxt(work / "res" / f"{SEQ}.txt", delimiter=",", ndmin=2)
    assert len(exported) == len(want)
    np.testing.assert_allclose(exported[:, 2:6], [r[3:] for r in got], atol=1e-5)


def test_the_node_publishes_each_exit_as_stmot_track_writes_it(kitti60: Path, tmp_path: Path) -> None:
    import csv

    from msg_adapters.vision import detection_array_rows
    from stmot_ros.bags.reader import BagReader
    work = tmp_path / "run"
    work.mkdir()
    with claim_domain() as claim:
        with node_process(claim, ["-p", "use_images:=false", "-p", f"safe_distance:={EXIT_DISTANCE}"],
                          work / "node.log", command=[sys.executable, "-m", "stmot_ros.cli", "node"]) as proc:
            stmot("replay", str(kitti60 / "bags" / SEQ), "--lockstep", "--lockstep-topic", "/detections",
                  "--record", "rec", "--record-topics", "/tracks", "/tracks/exits", cwd=work, env=claim.env())
        assert proc.returncode == 0, (work / "node.log").read_text()
    with (kitti60 / "exits" / f"{SEQ}.exits.csv").open() as f:
        want = list(csv.DictReader(f))
    assert want, "no car of the first 60 frames leaves the 30 m circle"
    got = []
    with BagReader(work / "rec") as reader:
        clock = reader.frame_clock()
        for _, msg in reader.messages("/tracks/exits"):
            rows = detection_array_rows(msg)
            assert len(rows.ids) == 1  # one message per exit
            where = msg.detections[0].results[0].pose.pose.position  # the crossing point, odometry frame
            got.append((rows.stamp_ns, int(rows.ids[0]), rows.class_ids[0], *rows.boxes[0], where.x, where.y))
    assert len(got) == len(want)
    t0 = clock.start_ns  # KITTI frame 0 is the bag's frame 1, at t = 0 s on the sequence's clock
    for g, w in zip(got, want):
        assert (g[1], g[2]) == (int(w["id"]), w["class"])
        assert abs((g[0] - t0) / 1e9 - float(w["time"])) < 1e-6
        np.testing.assert_allclose(g[3:7], [float(w[k]) for k in ("left", "top", "width", "height")], atol=0.006)
        np.testing.assert_allclose(g[7:], [float(w["x"]), float(w["y"])], atol=0.0006)
