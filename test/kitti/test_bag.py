"""KITTI sequence -> bag (:mod:`stmot_ros.kitti.bag`), read back by three independent decoders (mcap +
mcap-ros2-support, rosbags, rclpy) and checked against hand-computed values on a tiny KITTI folder written
here, and against the dataset reader on the shared sequence 0000."""
from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from stmot_ros.bags import DEFAULT_START_NS
from stmot_ros.bags import topics as T
from stmot_ros.cli import main
from stmot_ros.kitti.bag import KittiBagOptions, convert_kitti, ground_truth_positions
from stmot_ros.kitti.dataset import find_kitti_sequences
from stmot_ros.kitti.geometry import odometry_from_poses
from test.kitti.conftest import CALIB_P2, label_line

mcap_reader = pytest.importorskip("mcap.reader")
mcap_ros2_decoder = pytest.importorskip("mcap_ros2.decoder")

P2 = np.array([float(v) for v in CALIB_P2.split()]).reshape(3, 4)
STEP_NS = 100_000_000  # 10 Hz
TOPICS = (T.TF_STATIC, T.ODOM, T.CAMERA_INFO, T.DETECTIONS, T.GROUND_TRUTH)


def _ry(angle: float) -> np.ndarray:
    """Rotation about the camera's y axis (which points down); a negative angle turns the camera left."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _pose_line(r: np.ndarray, t: tuple[float, float, float]) -> str:
    return " ".join(f"{v:.12g}" for v in np.column_stack([r, t]).ravel()) + "\n"


def write_drive(root: Path) -> Path:
    """Two sequences. 0000: 5 frames, the camera moving forward 1 m and right 0.5 m per frame (no rotation),
    labels of four types in frames 0..2, detections of the three classes (one of zero width). 0001: 3 frames,
    the camera turning left in place by 0.1 rad per frame, nothing labelled or detected."""
    for d in ("calib", "label_02", "poses", "det/pointrcnn/Car", "det/pointrcnn/Pedestrian",
              "det/pointrcnn/Cyclist"):
        (root / d).mkdir(parents=True, exist_ok=True)
    for seq in ("0000", "0001"):
        (root / "calib" / f"{seq}.txt").write_text(f"P0: {CALIB_P2}\nP2: {CALIB_P2}\nR0_rect: 1 0 0 0 1 0 0 0 1\n")
    (root / "poses" / "0000.txt").write_text("".join(_pose_line(np.eye(3), (0.5 * k, 0.0, float(k)))
                                                     for k in range(5)))
    (root / "poses" / "0001.txt").write_text("".join(_pose_line(_ry(-0.1 * k), (0.0, 0.0, 0.0)) for k in range(3)))
    dontcare = "0 -1 DontCare -1 -1 -10 600 100 700 200 -1000 -1000 -1000 -10 -1 -1 -1"
    sitting = label_line(1, 5, "Person_sitting", (400, 120, 430, 200)).replace(" 1.0 1.6 20.0 ", " -2.0 1.6 10.0 ")
    (root / "label_02" / "0000.txt").write_text("\n".join([
        label_line(0, 3, "Car", (100, 100, 200, 180)), dontcare, label_line(1, 4, "Van", (10.5, 20.25, 60, 70)),
        sitting, label_line(2, 3, "Car", (110, 100, 210, 180), truncated=1, occluded=2)]) + "\n")
    (root / "label_02" / "0001.txt").write_text("")
    det = root / "det" / "pointrcnn"
    (det / "Car" / "0000.txt").write_text("0,2,100.0,100.0,200.0,180.0,8.5\n0,2,300.0,50.0,310.0,90.0,-0.5\n"
                                          "3,2,50.0,60.0,50.0,90.0,1.0\n")
    (det / "Pedestrian" / "0000.txt").write_text("0,1,400,120,430,200,3.25\n")
    (det / "Cyclist" / "0000.txt").write_text("1,3,500.5,150,540,230.75,0.75\n")
    for cls in ("Car", "Pedestrian", "Cyclist"):
        (det / cls / "0001.txt").write_text("")
    return root


@pytest.fixture
def drive(tmp_path: Path) -> Path:
    return write_drive(tmp_path / "kitti")


# --- three decoders, one normal form ----------------------------------------------------------------------

def _f(values: Any) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


def _stamp(h: Any) -> int:
    return int(h.stamp.sec) * 10**9 + int(h.stamp.nanosec)


def normal(topic: str, m: Any) -> tuple:
    """The fields of a decoded message as plain Python values (same for every decoder's objects)."""
    if topic == T.TF_STATIC:
        return tuple((t.header.frame_id, _stamp(t.header), t.child_frame_id,
                      *_f((t.transform.translation.x, t.transform.translation.y, t.transform.translation.z)),
                      *_f((t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
                           t.transform.rotation.w))) for t in m.transforms)
    if topic == T.ODOM:
        p, q, v, w = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist.linear, m.twist.twist.angular
        return (m.header.frame_id, _stamp(m.header), m.child_frame_id, *_f((p.x, p.y, p.z, q.x, q.y, q.z, q.w)),
                *_f((v.x, v.y, v.z, w.x, w.y, w.z)))
    if topic == T.CAMERA_INFO:
        return (m.header.frame_id, _stamp(m.header), int(m.width), int(m.height), m.distortion_model, _f(m.d),
                _f(m.k), _f(m.r), _f(m.p))
    return (m.header.frame_id, _stamp(m.header), tuple(
        (d.header.frame_id, _stamp(d.header), d.id, len(d.results), d.results[0].hypothesis.class_id,
         float(d.results[0].hypothesis.score), *_f((d.results[0].pose.pose.position.x,
                                                    d.results[0].pose.pose.position.y,
                                                    d.results[0].pose.pose.position.z)),
         *_f((d.bbox.center.position.x, d.bbox.center.position.y, d.bbox.center.theta, d.bbox.size_x,
              d.bbox.size_y))) for d in m.detections))


def by_mcap(bag: Path) -> list[tuple[str, int, tuple]]:
    """(topic, log time, normal form) of every message in file order, decoded by mcap-ros2-support."""
    (file,) = bag.glob("*.mcap")
    with file.open("rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[mcap_ros2_decoder.DecoderFactory()])
        return [(ch.topic, m.log_time, normal(ch.topic, msg))
                for _, ch, m, msg in reader.iter_decoded_messages(log_time_order=False)]


def by_rosbags(bag: Path) -> list[tuple[str, int, tuple]]:
    """The same, read and deserialized by rosbags from the definitions embedded in the bag."""
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as r:
        return [(c.topic, t, normal(c.topic, r.deserialize(raw, c.msgtype))) for c, t, raw in r.messages()]


def by_rclpy(bag: Path) -> list[tuple[str, int, tuple]]:
    """The same, the raw bytes (read with mcap) deserialized by rclpy into the installed ROS message classes."""
    from test.ros_env import claim_domain, ros_environ
    serialization = pytest.importorskip("rclpy.serialization")
    classes = {T.TF_STATIC: pytest.importorskip("tf2_msgs.msg").TFMessage,
               T.ODOM: pytest.importorskip("nav_msgs.msg").Odometry,
               T.CAMERA_INFO: pytest.importorskip("sensor_msgs.msg").CameraInfo,
               T.DETECTIONS: pytest.importorskip("vision_msgs.msg").Detection2DArray}
    classes[T.GROUND_TRUTH] = classes[T.DETECTIONS]
    (file,) = bag.glob("*.mcap")
    with claim_domain() as claim, ros_environ(claim.domain_id), file.open("rb") as f:
        return [(ch.topic, m.log_time, normal(ch.topic, serialization.deserialize_message(m.data, classes[ch.topic])))
                for _, ch, m in mcap_reader.make_reader(f).iter_messages(log_time_order=False)]


def topic_msgs(msgs: list[tuple[str, int, tuple]], topic: str) -> list[tuple]:
    return [n for t, _, n in msgs if t == topic]


def _one_error_line(err: str) -> str:
    lines = [line for line in err.strip().splitlines() if line]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("stmot convert: error: "), err
    return lines[0]


# --- the tiny drive -----------------------------------------------------------------------------------------

def test_every_topic_decodes_the_same_with_three_decoders(drive: Path, tmp_path: Path) -> None:
    (res,) = convert_kitti(drive, tmp_path / "bags", sequences=["0000"])
    assert res.topics == {T.TF_STATIC: 1, T.ODOM: 5, T.CAMERA_INFO: 5, T.DETECTIONS: 5, T.GROUND_TRUTH: 5}
    msgs = by_mcap(res.bag)
    assert by_rosbags(res.bag) == msgs
    assert by_rclpy(res.bag) == msgs
    stamps = [DEFAULT_START_NS + k * STEP_NS for k in range(5)]
    # /tf_static first, then per frame odom, camera_info, detections, ground truth, all at the frame's stamp
    assert [(t, lt) for t, lt, _ in msgs] == [(T.TF_STATIC, stamps[0])] + [
        (t, s) for s in stamps for t in (T.ODOM, T.CAMERA_INFO, T.DETECTIONS, T.GROUND_TRUTH)]
    for t, lt, n in msgs:
        if t != T.TF_STATIC:
            assert n[1] == lt


def test_odom_is_rep103_with_velocities(drive: Path, tmp_path: Path) -> None:
    """0000: camera forward (its z) 1 m and right (its x) 0.5 m per frame at 10 Hz -> base x = k m, y = -0.5 k m
    (right is -y), vx 10 m/s, vy -5 m/s, yaw 0. 0001: camera turned by -0.1 rad per frame about its y axis
    (which points down), i.e. to its left -> yaw +0.1 k rad, wz +1 rad/s, no translation."""
    convert_kitti(drive, tmp_path / "bags")
    odom = topic_msgs(by_mcap(tmp_path / "bags" / "0000"), T.ODOM)
    for k, o in enumerate(odom):
        frame, child, (x, y, z, qx, qy, qz, qw, vx, vy, vz, ax, ay, az) = o[0], o[2], o[3:]
        assert (frame, child) == (T.FRAME_ODOM, T.FRAME_BASE)
        assert (x, y, z) == pytest.approx((k, -0.5 * k, 0.0), abs=1e-12)
        assert (qx, qy, qz, qw) == pytest.approx((0, 0, 0, 1), abs=1e-12)
        assert (vx, vy, vz, ax, ay, az) == pytest.approx((10.0, -5.0, 0, 0, 0, 0), abs=1e-9)
    odom = topic_msgs(by_mcap(tmp_path / "bags" / "0001"), T.ODOM)
    assert len(odom) == 3
    for k, o in enumerate(odom):
        x, y, z, qx, qy, qz, qw, vx, vy, vz, ax, ay, az = o[3:]
        assert (x, y, qx, qy) == pytest.approx((0, 0, 0, 0), abs=1e-12)
        assert (qz, qw) == pytest.approx((math.sin(0.05 * k), math.cos(0.05 * k)), abs=1e-12)  # yaw 0.1 k
        assert (vx, vy, az) == pytest.approx((0, 0, 1.0), abs=1e-9)


def test_tf_static_and_camera_info(drive: Path, tmp_path: Path) -> None:
    (res,) = convert_kitti(drive, tmp_path / "bags", sequences=["0001"])
    msgs = by_mcap(res.bag)
    ((tf,),) = topic_msgs(msgs, T.TF_STATIC)
    parent, stamp, child, *tq = tf
    assert (parent, stamp, child) == (T.FRAME_BASE, DEFAULT_START_NS, T.FRAME_CAMERA)
    assert tq == pytest.approx([0, 0, 1.65, -0.5, 0.5, -0.5, 0.5], abs=1e-12)
    # the rotation's columns are the optical axes in base_link: x right (-y), y down (-z), z forward (+x)
    qx, qy, qz, qw = tq[3:]
    rot = np.array([[1 - 2 * (qy**2 + qz**2), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
                    [2 * (qx * qy + qz * qw), 1 - 2 * (qx**2 + qz**2), 2 * (qy * qz - qx * qw)],
                    [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx**2 + qy**2)]])
    np.testing.assert_allclose(rot, [[0, 0, 1], [-1, 0, 0], [0, -1, 0]], atol=1e-12)
    infos = topic_msgs(msgs, T.CAMERA_INFO)
    assert [i[1] for i in infos] == [DEFAULT_START_NS + k * STEP_NS for k in range(3)]
    frame, _, w, h, model, d, k, r, p = infos[0]
    assert (frame, w, h, model) == (T.FRAME_CAMERA, 1242, 375, "plumb_bob")  # 0001: the size of P2's day
    assert k == (721.5377, 0, 609.5593, 0, 721.5377, 172.854, 0, 0, 1)
    assert p == tuple(P2.ravel()) and r == (1, 0, 0, 0, 1, 0, 0, 0, 1) and d == (0,) * 5
    (res,) = convert_kitti(drive, tmp_path / "sized", sequences=["0001"], image_size=(1280, 384))
    assert topic_msgs(by_mcap(res.bag), T.CAMERA_INFO)[0][2:4] == (1280, 384)


def test_detections_and_ground_truth(drive: Path, tmp_path: Path) -> None:
    warnings: list[str] = []
    (res,) = convert_kitti(drive, tmp_path / "bags", sequences=["0000"], on_warning=warnings.append)
    assert warnings == ["sequence 0000: 1 detection(s) with zero width or height left out"]
    msgs = by_mcap(res.bag)

    def rows(n: tuple) -> list[tuple]:
        """(id, class, score, position x, y, box x1, y1, w, h) of each detection; frame ids checked."""
        out = []
        for frame, stamp, ident, results, cls, score, px, py, pz, cx, cy, theta, sx, sy in n[2]:
            assert (frame, stamp, results, pz, theta) == (T.FRAME_CAMERA, n[1], 1, 0.0, 0.0)
            out.append((ident, cls, score, px, py, cx - sx / 2, cy - sy / 2, sx, sy))
        return out

    det = [rows(n) for n in topic_msgs(msgs, T.DETECTIONS)]
    assert det == [
        [("", "car", 8.5, 0, 0, 100, 100, 100, 80), ("", "car", -0.5, 0, 0, 300, 50, 10, 40),
         ("", "pedestrian", 3.25, 0, 0, 400, 120, 30, 80)],
        [("", "cyclist", 0.75, 0, 0, 500.5, 150, 39.5, 80.75)], [], [], []]
    gt = [rows(n) for n in topic_msgs(msgs, T.GROUND_TRUTH)]
    # positions: the labels' 3D bottom centre (x right, z forward in camera 2) carried into odom by the pose
    # of the frame, whose camera is (0.5 k, 0, k) m: (z + k, -(x + 0.5 k)); DontCare has none
    assert gt[0] == [("3", "car", 1.0, 20.0, -1.0, 100, 100, 100, 80),
                     ("-1", "dontcare", 0.0, 0.0, 0.0, 600, 100, 100, 100)]
    assert gt[1] == [("4", "van", 1.0, 21.0, -1.5, 10.5, 20.25, 49.5, 49.75),
                     ("5", "person_sitting", 1.0, 11.0, 1.5, 400, 120, 30, 80)]
    assert gt[2] == [("3", "car", 1.0, 22.0, -2.0, 110, 100, 100, 80)]
    assert gt[3:] == [[], []]


def test_ground_truth_positions_by_hand(drive: Path) -> None:
    (seq,) = find_kitti_sequences(drive, ["0000"])
    pos = ground_truth_positions(seq)
    np.testing.assert_allclose(pos[[0, 2, 3, 4]], [[20, -1], [21, -1.5], [11, 1.5], [22, -2]], atol=1e-12)
    assert np.isnan(pos[1]).all()  # DontCare


def test_metadata_and_stamps(drive: Path, tmp_path: Path) -> None:
    opts = KittiBagOptions(start_ns=1_317_000_000 * 10**9 + 5)
    (res,) = convert_kitti(drive, tmp_path / "bags", opts, sequences=["0000"])
    meta = yaml.safe_load((res.bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert sorted(p.name for p in res.bag.iterdir()) == ["0000.mcap", "metadata.yaml"]
    assert meta["starting_time"] == {"nanoseconds_since_epoch": opts.start_ns}
    assert meta["duration"] == {"nanoseconds": 4 * STEP_NS} and meta["message_count"] == 21
    custom = meta["custom_data"]
    assert custom["stmot.frame_rate"] == "10.0" and custom["stmot.start_time_ns"] == str(opts.start_ns)
    assert custom["stmot.frames"] == "5" and custom["stmot.image_topic"] == ""
    assert custom["stmot.class_id"] == "car,pedestrian,cyclist" and custom["stmot.detector"] == "pointrcnn"
    assert custom["stmot.dataset"] == "kitti" and custom["stmot.dropped_detections"] == "1"
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in meta["topics_with_message_count"]}
    assert set(topics) == set(TOPICS)
    for name, tm in topics.items():
        (qos,) = tm["offered_qos_profiles"]
        assert qos["durability"] == ("transient_local" if name == T.TF_STATIC else "volatile")
    assert [lt for _, lt, _ in by_mcap(res.bag)][1::4] == [opts.start_ns + k * STEP_NS for k in range(5)]
    (short,) = convert_kitti(drive, tmp_path / "short", KittiBagOptions(max_frames=2), sequences=["0000"])
    assert short.frames == 2 and short.topics[T.ODOM] == 2


def test_two_conversions_are_byte_identical(drive: Path, tmp_path: Path) -> None:
    a = convert_kitti(drive, tmp_path / "a")
    moved = shutil.copytree(drive, tmp_path / "elsewhere" / "kitti")  # the input's path is not recorded
    b = convert_kitti(moved, tmp_path / "b")
    assert [r.sequence for r in a] == [r.sequence for r in b] == ["0000", "0001"]
    for ra, rb in zip(a, b):
        for f in ("metadata.yaml", f"{ra.sequence}.mcap"):
            assert (ra.bag / f).read_bytes() == (rb.bag / f).read_bytes()


def test_cli_convert_then_export_and_check(drive: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "bags"
    assert main(["convert", str(drive), "-o", str(out), "--sequences", "0000", "-q",
                 "--start-time", "2011-09-26T00:00:00Z"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["0000"]
    capsys.readouterr()
    assert main(["info", "--check", str(out / "0000")]) == 0
    assert ": OK: " in capsys.readouterr().out
    assert main(["export", str(out / "0000"), "--topic", "/ground_truth", "-o", str(tmp_path / "gt.txt")]) == 0
    # MOTChallenge rows, frame = KITTI frame + 1: the labels' boxes and track ids give back
    assert (tmp_path / "gt.txt").read_text().splitlines() == [
        "1,-1,600,100,100,100,0,-1,-1,-1", "1,3,100,100,100,80,1,-1,-1,-1", "2,4,10.5,20.25,49.5,49.75,1,-1,-1,-1",
        "2,5,400,120,30,80,1,-1,-1,-1", "3,3,110,100,100,80,1,-1,-1,-1"]
    assert main(["export", str(out / "0000"), "--topic", "/detections", "-o", str(tmp_path / "det.txt")]) == 0
    assert (tmp_path / "det.txt").read_text().splitlines() == [
        "1,-1,100,100,100,80,8.5,-1,-1,-1", "1,-1,300,50,10,40,-0.5,-1,-1,-1", "1,-1,400,120,30,80,3.25,-1,-1,-1",
        "2,-1,500.5,150,39.5,80.75,0.75,-1,-1,-1"]


def test_an_interrupted_conversion_leaves_nothing(drive: Path, tmp_path: Path) -> None:
    def stop(k: int) -> None:
        if k == 2:
            raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        convert_kitti(drive, tmp_path / "bags", sequences=["0000"], on_frame=stop)
    assert list((tmp_path / "bags").iterdir()) == []  # neither the bag nor its hidden partial folder


def test_a_stale_partial_folder_is_reported(drive: Path, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    stale = tmp_path / "bags" / ".0000.partial-0123abcd"
    stale.mkdir(parents=True)
    assert main(["convert", str(drive), "-o", str(tmp_path / "bags"), "--sequences", "0000", "-q"]) == 0
    err = capsys.readouterr().err
    assert "hidden folder(s) left by an earlier write that did not finish" in err and str(stale) in err
    assert stale.is_dir()  # reported, never deleted silently


@pytest.mark.parametrize("case, expected", [
    ("no poses folder", "poses: folder not found; a bag's /odom needs the camera poses"),
    ("no poses file", "poses/0001.txt: file not found"),
    ("no calib folder", "calib: calibration folder not found"),
    ("no P2", "calib/0000.txt: no P2"),
    ("bad pose line", "poses/0000.txt:2: pose has 11 numbers, expected 12"),
    ("unknown sequence", "calib: no sequence 0042 (there: 0000, 0001)"),
    ("bag exists", "bags/0001: output bag exists (use --overwrite to replace it)"),
    ("motchallenge option", "--raw, --hfov: apply to MOTChallenge sequences only"),
])
def test_bad_input_is_one_line_and_exit_2(drive: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                          case: str, expected: str) -> None:
    out = tmp_path / "bags"
    extra: list[str] = []
    if case == "no poses folder":
        shutil.rmtree(drive / "poses")
    elif case == "no poses file":
        (drive / "poses" / "0001.txt").unlink()
    elif case == "no calib folder":
        shutil.rmtree(drive / "calib")
    elif case == "no P2":
        (drive / "calib" / "0000.txt").write_text(f"P0: {CALIB_P2}\n")
    elif case == "bad pose line":
        lines = (drive / "poses" / "0000.txt").read_text().splitlines()
        (drive / "poses" / "0000.txt").write_text("\n".join([lines[0], lines[1].rsplit(" ", 1)[0], *lines[2:]]))
    elif case == "unknown sequence":
        extra = ["--sequences", "0042"]
    elif case == "bag exists":
        (out / "0001").mkdir(parents=True)
    elif case == "motchallenge option":
        extra = ["--raw", "--hfov", "70"]
    assert main(["convert", str(drive), "-o", str(out), "-q", *extra]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert expected in line, line
    if out.exists():  # nothing written: every check runs before the first bag
        assert [p.name for p in out.iterdir()] == (["0001"] if case == "bag exists" else [])


# --- the shared sequence 0000 -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def real_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    from test.kitti.conftest import kitti_root
    root = kitti_root()
    if root is None:
        pytest.skip("KITTI data not found: set STMOT_KITTI or place it at ../shared/kitti")
    out = tmp_path_factory.mktemp("kitti_bags")
    convert_kitti(root, out, sequences=["0000"])
    return root, out / "0000"


def test_real_sequence_equals_its_source(real_bag: tuple[Path, Path]) -> None:
    root, bag = real_bag
    (seq,) = find_kitti_sequences(root, ["0000"])
    msgs = by_mcap(bag)
    assert by_rosbags(bag) == msgs
    assert by_rclpy(bag) == msgs
    n = seq.num_frames
    assert n == 154 and {t: len(topic_msgs(msgs, t)) for t in TOPICS} == {
        T.TF_STATIC: 1, T.ODOM: n, T.CAMERA_INFO: n, T.DETECTIONS: n, T.GROUND_TRUTH: n}
    assert seq.detections is not None and seq.labels is not None and seq.poses is not None
    for k, d in enumerate(topic_msgs(msgs, T.DETECTIONS)):
        src = seq.detections[k]
        got = np.array([(e[9] - e[12] / 2, e[10] - e[13] / 2, e[12], e[13], e[5]) for e in d[2]]).reshape(-1, 5)
        np.testing.assert_allclose(got[:, :4], src.boxes, atol=1e-9)
        np.testing.assert_array_equal(got[:, 4], src.scores)
        assert [e[4] for e in d[2]] == src.classes.tolist()
    labels = seq.labels
    gt = topic_msgs(msgs, T.GROUND_TRUTH)
    assert sum(len(g[2]) for g in gt) == len(labels) == 1089
    for k, g in enumerate(gt):
        rows = np.flatnonzero(labels.frames == k)
        assert [e[2] for e in g[2]] == [str(i) for i in labels.track_ids[rows].tolist()]
        assert [e[4] for e in g[2]] == [t.lower() for t in labels.types[rows].tolist()]
        box = np.array([(e[9] - e[12] / 2, e[10] - e[13] / 2, e[12], e[13]) for e in g[2]]).reshape(-1, 4)
        np.testing.assert_allclose(box, labels.boxes[rows], atol=1e-9)
    odo = odometry_from_poses(seq.poses)
    odom = np.array([o[3:] for o in topic_msgs(msgs, T.ODOM)])
    np.testing.assert_allclose(odom[:, 0], odo.x, atol=1e-12)
    np.testing.assert_allclose(odom[:, 1], odo.y, atol=1e-12)
    np.testing.assert_allclose(odom[:, [7, 8, 12]], np.column_stack([odo.vx, odo.vy, odo.wz]), atol=1e-12)
    yaw = np.arctan2(2 * odom[:, 6] * odom[:, 5], 1 - 2 * odom[:, 5] ** 2)
    np.testing.assert_allclose(yaw, odo.yaw_wrapped, atol=1e-9)
    # the car drives forward (+x in base_link) and does not slide; net yaw -13.2 deg (docs/kitti.md, a right turn)
    assert odom[:, 7].mean() > 1.0 and np.abs(odom[:, 8]).max() < 1.0
    assert math.degrees(yaw[-1] - yaw[0]) == pytest.approx(-13.2, abs=0.06)
    info = topic_msgs(msgs, T.CAMERA_INFO)[0]
    assert info[2:4] == (1242, 375) and info[6] == tuple(seq.intrinsics.ravel()) and info[8] == tuple(seq.p2.ravel())


def test_real_parked_cars_stay_put_in_odom(real_bag: tuple[Path, Path]) -> None:
    """The ground truth's odom positions undo the ego motion: the parked car 11 of 0000 (24 boxes) comes
    13.9 m closer to the camera while its odom position stays within 0.5 m (KITTI's labels and the visual
    odometry's drift); wrong axes or a wrong pose would move it by about as much as the camera."""
    root, bag = real_bag
    (seq,) = find_kitti_sequences(root, ["0000"])
    assert seq.labels is not None
    pos = np.array([(e[6], e[7]) for g in topic_msgs(by_mcap(bag), T.GROUND_TRUTH) for e in g[2] if e[2] == "11"])
    cam = seq.labels.locations[seq.labels.track_ids == 11][:, [2, 0]]  # forward, right in camera 2
    assert len(pos) == len(cam) == 24
    assert np.hypot(*np.ptp(cam, axis=0)) > 13.0
    assert np.hypot(*np.ptp(pos, axis=0)) < 0.5


def test_real_sequence_is_deterministic_and_checks(real_bag: tuple[Path, Path], tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    root, bag = real_bag
    (again,) = convert_kitti(root, tmp_path, sequences=["0000"])
    for f in ("metadata.yaml", "0000.mcap"):
        assert (again.bag / f).read_bytes() == (bag / f).read_bytes()
    assert main(["info", "--check", str(bag)]) == 0
    assert "0000.mcap: OK: " in capsys.readouterr().out
