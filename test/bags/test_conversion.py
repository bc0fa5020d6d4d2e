"""MOT15 -> bag, checked with independent decoders (mcap + mcap-ros2-support, rclpy) against the sources."""
from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from msg_adapters.typestore import typestore
from stmot_ros.bags import DEFAULT_START_NS, ConvertOptions, convert, frame_stamp_ns
from stmot_ros.bags import topics as T
from stmot_ros.mot15 import MOTSequence, read_mot_file

mcap_reader = pytest.importorskip("mcap.reader")
mcap_ros2_decoder = pytest.importorskip("mcap_ros2.decoder")

SEQUENCES = ("ADL-Rundle-6", "TUD-Campus", "TUD-Stadtmitte")
OFFICIAL_VISION = "RIHS01_214274120007f4a683866481336b70310268cfa107aebe9d594a6acf75bda968"
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def bags(mot15: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The three MOT15 train sequences converted with the defaults, in one call (a folder of sequences)."""
    out = tmp_path_factory.mktemp("bags")
    results = convert([mot15], out)
    assert [r.sequence for r in results] == list(SEQUENCES)
    return out


def decoded(bag: Path) -> list[tuple[str, int, object]]:
    """(topic, log time, decoded message) of every message, decoded by mcap-ros2-support from the schemas."""
    files = list(bag.glob("*.mcap"))
    assert len(files) == 1
    with files[0].open("rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[mcap_ros2_decoder.DecoderFactory()])
        return [(ch.topic, m.log_time, msg) for _, ch, m, msg in reader.iter_decoded_messages(log_time_order=False)]


def stamp(msg: object) -> int:
    s = msg.header.stamp  # type: ignore[attr-defined]
    return s.sec * 10**9 + s.nanosec


def rows_of(msg: object) -> np.ndarray:
    """(N, 6) id, x, y, w, h, score of a decoded Detection2DArray (tlwh from centre/size)."""
    out = []
    for d in msg.detections:  # type: ignore[attr-defined]
        w, h = d.bbox.size_x, d.bbox.size_y
        out.append((int(d.id) if d.id else -1, d.bbox.center.position.x - w / 2, d.bbox.center.position.y - h / 2,
                    w, h, d.results[0].hypothesis.score))
        assert len(d.results) == 1 and d.results[0].hypothesis.class_id == "pedestrian"
        assert d.header.frame_id == T.FRAME_CAMERA and stamp(d) == stamp(msg)
        assert d.bbox.center.theta == 0.0
    return np.array(out, dtype=np.float64).reshape(-1, 6)


@pytest.mark.parametrize("name", SEQUENCES)
def test_every_message_decodes_and_equals_its_source(bags: Path, mot15: Path, name: str) -> None:
    seq = MOTSequence.open(mot15 / name)
    msgs = decoded(bags / name)
    fps, n = seq.info.frame_rate, seq.info.length
    stamps = [frame_stamp_ns(DEFAULT_START_NS, k, fps) for k in seq.frames()]
    by_topic: dict[str, list[tuple[int, object]]] = {}
    for topic, log_time, msg in msgs:
        by_topic.setdefault(topic, []).append((log_time, msg))
    assert {t: len(v) for t, v in by_topic.items()} == {
        T.TF_STATIC: 1, T.ODOM: n, T.CAMERA_INFO: n, T.IMAGE_COMPRESSED: n, T.DETECTIONS: n, T.GROUND_TRUTH: n}
    # per frame: odom, camera_info, image, detections, ground truth, all at the frame's stamp
    assert [t for t, _, _ in msgs[1:6]] == [T.ODOM, T.CAMERA_INFO, T.IMAGE_COMPRESSED, T.DETECTIONS, T.GROUND_TRUTH]
    for topic in (T.ODOM, T.CAMERA_INFO, T.IMAGE_COMPRESSED, T.DETECTIONS, T.GROUND_TRUTH):
        assert [lt for lt, _ in by_topic[topic]] == stamps
        assert [stamp(m) for _, m in by_topic[topic]] == stamps

    for k, (_, img) in zip(seq.frames(), by_topic[T.IMAGE_COMPRESSED]):
        assert img.format == "jpeg" and img.header.frame_id == T.FRAME_CAMERA
        assert bytes(img.data) == seq.image_path(k).read_bytes()

    det = read_mot_file(mot15 / name / "det" / "det.txt", "det")
    gt = read_mot_file(mot15 / name / "gt" / "gt.txt", "gt")
    for k, (_, d), (_, g) in zip(seq.frames(), by_topic[T.DETECTIONS], by_topic[T.GROUND_TRUTH]):
        src = det[det[:, 0] == k]
        got = rows_of(d)
        np.testing.assert_allclose(got[:, 1:], src[:, [2, 3, 4, 5, 6]], rtol=0, atol=1e-9)
        assert (got[:, 0] == -1).all()
        src = gt[gt[:, 0] == k]
        src = src[np.argsort(src[:, 1], kind="stable")]
        got = rows_of(g)
        got = got[np.argsort(got[:, 0], kind="stable")]
        np.testing.assert_allclose(got, src[:, [1, 2, 3, 4, 5, 6]], rtol=0, atol=1e-9)

    info = by_topic[T.CAMERA_INFO][0][1]
    w, h = seq.info.width, seq.info.height
    f = (w / 2) / math.tan(math.radians(60) / 2)
    assert (info.width, info.height, info.distortion_model) == (w, h, "plumb_bob")
    np.testing.assert_allclose(info.k, [f, 0, w / 2, 0, f, h / 2, 0, 0, 1])
    assert list(info.d) == [0.0] * 5 and list(info.r) == [1, 0, 0, 0, 1, 0, 0, 0, 1]
    np.testing.assert_allclose(info.p, [f, 0, w / 2, 0, 0, f, h / 2, 0, 0, 0, 1, 0])
    assert info.header.frame_id == T.FRAME_CAMERA

    for _, odom in by_topic[T.ODOM]:
        assert (odom.header.frame_id, odom.child_frame_id) == (T.FRAME_ODOM, T.FRAME_BASE)
        p, q = odom.pose.pose.position, odom.pose.pose.orientation
        assert (p.x, p.y, p.z, q.x, q.y, q.z, q.w) == (0, 0, 0, 0, 0, 0, 1)

    (_, tf), = by_topic[T.TF_STATIC]
    (tr,) = tf.transforms
    assert (tr.header.frame_id, tr.child_frame_id, stamp(tr)) == (T.FRAME_BASE, T.FRAME_CAMERA, stamps[0])
    assert (tr.transform.translation.x, tr.transform.translation.y, tr.transform.translation.z) == (0, 0, 1.5)
    q = tr.transform.rotation  # optical frame, level: rpy (-90, 0, -90) deg
    np.testing.assert_allclose([q.x, q.y, q.z, q.w], [-0.5, 0.5, -0.5, 0.5], atol=1e-12)


# The fields rosbag2 Jazzy (rosbag2_storage/yaml.hpp, metadata version 9) writes.
JAZZY_FIELDS = ["version", "storage_identifier", "duration", "starting_time", "message_count",
                "topics_with_message_count", "compression_format", "compression_mode", "relative_file_paths",
                "files", "custom_data", "ros_distro"]
QOS_FIELDS = ["history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
              "liveliness_lease_duration", "avoid_ros_namespace_conventions"]


@pytest.mark.parametrize("name", SEQUENCES)
def test_metadata_has_every_field_rosbag2_jazzy_writes(bags: Path, mot15: Path, name: str) -> None:
    doc = yaml.safe_load((bags / name / "metadata.yaml").read_text())
    meta = doc["rosbag2_bagfile_information"]
    assert list(meta) == JAZZY_FIELDS
    n = MOTSequence.open(mot15 / name).info.length
    fps = MOTSequence.open(mot15 / name).info.frame_rate
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == [f"{name}.mcap"] and (bags / name / f"{name}.mcap").is_file()
    assert sorted(p.name for p in (bags / name).iterdir()) == sorted(["metadata.yaml", f"{name}.mcap"])
    assert meta["starting_time"] == {"nanoseconds_since_epoch": DEFAULT_START_NS}
    assert meta["duration"] == {"nanoseconds": frame_stamp_ns(0, n, fps)}
    assert meta["message_count"] == 1 + 5 * n
    assert meta["compression_format"] == "" and meta["compression_mode"] == ""
    assert meta["files"] == [{"path": f"{name}.mcap", "starting_time": meta["starting_time"],
                              "duration": meta["duration"], "message_count": meta["message_count"]}]
    assert meta["ros_distro"] == "jazzy"
    assert meta["custom_data"]["stmot.frame_rate"] == repr(fps)
    assert meta["custom_data"]["stmot.start_time_ns"] == str(DEFAULT_START_NS)
    store = typestore()
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert set(topics) == {T.TF_STATIC, T.ODOM, T.CAMERA_INFO, T.IMAGE_COMPRESSED, T.DETECTIONS, T.GROUND_TRUTH}
    for name_, t in topics.items():
        tm = t["topic_metadata"]
        assert list(tm) == ["name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash"]
        assert tm["serialization_format"] == "cdr"
        assert tm["type_description_hash"] == store.hash_rihs01(tm["type"])
        assert tm["type_description_hash"].startswith("RIHS01_") and len(tm["type_description_hash"]) == 71
        (qos,) = tm["offered_qos_profiles"]
        assert list(qos) == QOS_FIELDS
        assert qos["reliability"] == "reliable" and qos["history"] == "keep_last"
        assert qos["deadline"] == {"sec": 9223372036, "nsec": 854775807}
        latched = name_ == T.TF_STATIC
        assert (qos["durability"], qos["depth"]) == (("transient_local", 1) if latched else ("volatile", 10))
        assert t["message_count"] == (1 if name_ == T.TF_STATIC else n)
    assert topics[T.DETECTIONS]["topic_metadata"]["type_description_hash"] == OFFICIAL_VISION


def official_hash(msgtype: str) -> str | None:
    """RIHS01 hash from the type description JSON an installed ROS package ships, if any."""
    pkg, _, name = msgtype.split("/")
    for f in (REPO / ".venv" / "share" / pkg / "msg" / f"{name}.json",):
        if f.is_file():
            for entry in json.loads(f.read_text())["type_hashes"]:
                if entry["type_name"] == msgtype:
                    return str(entry["hash_string"])
    return None


@pytest.mark.parametrize("msgtype", ["sensor_msgs/msg/CompressedImage", "sensor_msgs/msg/Image",
                                     "sensor_msgs/msg/CameraInfo", "nav_msgs/msg/Odometry", "tf2_msgs/msg/TFMessage"])
def test_embedded_hashes_equal_the_installed_ros_packages(msgtype: str) -> None:
    want = official_hash(msgtype)
    if want is None:
        pytest.skip(f"no installed type description for {msgtype}")
    assert typestore().hash_rihs01(msgtype) == want


def test_mcap_channels_carry_rosbag2_metadata_and_schemas(bags: Path) -> None:
    with (bags / "TUD-Campus" / "TUD-Campus.mcap").open("rb") as f:
        summary = mcap_reader.make_reader(f).get_summary()
    store = typestore()
    assert summary is not None and summary.statistics.message_count == 1 + 5 * 71
    for ch in summary.channels.values():
        schema = summary.schemas[ch.schema_id]
        assert ch.message_encoding == "cdr" and schema.encoding == "ros2msg"
        assert ch.metadata["topic_type_hash"] == store.hash_rihs01(schema.name)
        assert yaml.safe_load(ch.metadata["offered_qos_profiles"])[0]["reliability"] == "reliable"
        assert schema.data.decode() == store.generate_msgdef(schema.name, ros_version=2)[0]


def test_converting_twice_gives_identical_bytes(mot15: Path, tmp_path: Path) -> None:
    a = convert([mot15 / "TUD-Campus"], tmp_path / "a")[0].bag
    b = convert([mot15 / "TUD-Campus"], tmp_path / "b")[0].bag
    for f in ("metadata.yaml", "TUD-Campus.mcap"):
        assert (a / f).read_bytes() == (b / f).read_bytes()


def test_raw_images_are_the_decoded_jpegs(mot15: Path, tmp_path: Path) -> None:
    res = convert([mot15 / "TUD-Campus"], tmp_path, ConvertOptions(raw=True))[0]
    assert res.topics[T.IMAGE_RAW] == 71 and T.IMAGE_COMPRESSED not in res.topics
    seq = MOTSequence.open(mot15 / "TUD-Campus")
    images = [m for t, _, m in decoded(res.bag) if t == T.IMAGE_RAW]
    for k in (1, 36, 71):
        img = images[k - 1]
        assert (img.encoding, img.height, img.width, img.step, img.is_bigendian) == ("bgr8", 480, 640, 1920, 0)
        want = cv2.imread(str(seq.image_path(k)), cv2.IMREAD_COLOR)
        assert np.array_equal(np.frombuffer(bytes(img.data), np.uint8).reshape(480, 640, 3), want)


def test_rclpy_deserializes_the_same_bytes(bags: Path, mot15: Path) -> None:
    serialization = pytest.importorskip("rclpy.serialization")
    sensor_msgs = pytest.importorskip("sensor_msgs.msg")
    nav_msgs = pytest.importorskip("nav_msgs.msg")
    classes = {T.IMAGE_COMPRESSED: sensor_msgs.CompressedImage, T.CAMERA_INFO: sensor_msgs.CameraInfo,
               T.ODOM: nav_msgs.Odometry}
    try:
        classes[T.DETECTIONS] = classes[T.GROUND_TRUTH] = pytest.importorskip("vision_msgs.msg").Detection2DArray
    except pytest.skip.Exception:
        pass
    seq = MOTSequence.open(mot15 / "TUD-Stadtmitte")
    seen: dict[str, int] = {}
    with (bags / "TUD-Stadtmitte" / "TUD-Stadtmitte.mcap").open("rb") as f:
        for _, ch, m in mcap_reader.make_reader(f).iter_messages(topics=list(classes)):
            msg = serialization.deserialize_message(m.data, classes[ch.topic])
            k = seen[ch.topic] = seen.get(ch.topic, 0) + 1
            assert stamp(msg) == m.log_time == frame_stamp_ns(DEFAULT_START_NS, k, 25.0)
            if ch.topic == T.IMAGE_COMPRESSED:
                assert bytes(msg.data) == seq.image_path(k).read_bytes()
            if ch.topic == T.DETECTIONS:
                d = seq.detections[k]
                np.testing.assert_allclose(rows_of(msg)[:, 1:5], d.boxes, atol=1e-9)
    assert seen[T.IMAGE_COMPRESSED] == 179


def test_camera_file_odometry_start_time_and_mount(mot15: Path, tmp_path: Path) -> None:
    cam = tmp_path / "cam.yaml"
    cam.write_text(yaml.safe_dump({
        "image_width": 640, "image_height": 480, "camera_name": "tud",
        "camera_matrix": {"rows": 3, "cols": 3, "data": [500.0, 0, 320.5, 0, 510.0, 240.5, 0, 0, 1]},
        "distortion_model": "plumb_bob",
        "distortion_coefficients": {"rows": 1, "cols": 5, "data": [-0.1, 0.01, 0.0, 0.0, 0.0]}}))
    odom = tmp_path / "odom.csv"
    odom.write_text("t,x,y,yaw\n0,0,0,0\n1,2,0,0\n3,2,4,1.5707963267948966\n")
    opts = ConvertOptions(camera_file=cam, odom_csv=odom, start_ns=1_700_000_000 * 10**9, mount_height=1.2,
                          pitch_deg=10.0)
    res = convert([mot15 / "TUD-Campus"], tmp_path / "out", opts)[0]
    msgs = decoded(res.bag)
    info = next(m for t, _, m in msgs if t == T.CAMERA_INFO)
    assert list(info.k) == [500.0, 0, 320.5, 0, 510.0, 240.5, 0, 0, 1] and list(info.d)[:2] == [-0.1, 0.01]
    odoms = [m for t, _, m in msgs if t == T.ODOM]
    assert stamp(odoms[0]) == 1_700_000_000 * 10**9
    # frame 25 is at t = 0.96 s: (1.92, 0) heading 0, moving +x at 2 m/s (twist: forward difference)
    o = odoms[24]
    assert (o.pose.pose.position.x, o.pose.pose.position.y) == pytest.approx((1.92, 0.0))
    assert (o.twist.twist.linear.x, o.twist.twist.linear.y, o.twist.twist.angular.z) == pytest.approx((2, 0, 0))
    # frame 26 (t = 1 s) at (2, 0): from then on it moves +y (its left) at 2 m/s, turning at pi/4 rad/s
    o = odoms[25]
    assert (o.pose.pose.position.x, o.pose.pose.position.y) == pytest.approx((2.0, 0.0))
    assert (o.twist.twist.linear.x, o.twist.twist.linear.y) == pytest.approx((0, 2), abs=1e-9)
    assert o.twist.twist.angular.z == pytest.approx(math.pi / 4)
    (tr,) = next(m for t, _, m in msgs if t == T.TF_STATIC).transforms
    assert tr.transform.translation.z == 1.2
    q = tr.transform.rotation
    rot = np.array([[1 - 2 * (q.y**2 + q.z**2), 2 * (q.x * q.y - q.z * q.w), 2 * (q.x * q.z + q.y * q.w)],
                    [2 * (q.x * q.y + q.z * q.w), 1 - 2 * (q.x**2 + q.z**2), 2 * (q.y * q.z - q.x * q.w)],
                    [2 * (q.x * q.z - q.y * q.w), 2 * (q.y * q.z + q.x * q.w), 1 - 2 * (q.x**2 + q.y**2)]])
    forward = rot[:, 2]  # optical z in base_link: forward and 10 deg down
    np.testing.assert_allclose(forward, [math.cos(math.radians(10)), 0, -math.sin(math.radians(10))], atol=1e-12)
    np.testing.assert_allclose(rot[:, 0], [0, -1, 0], atol=1e-12)  # optical x = right = -y


# --- damaged images and a missing seqinfo.ini (sequences made in tmp_path) ---------------------------------

def _zero_scan(path: Path, count: int = 16) -> None:
    """Zero ``count`` bytes in the middle of the JPEG's entropy-coded data: headers and end marker intact."""
    data = path.read_bytes()
    sos = data.index(b"\xff\xda")
    start = sos + 2 + int.from_bytes(data[sos + 2:sos + 4], "big")
    mid = (start + len(data) - 2) // 2
    path.write_bytes(data[:mid] + bytes(count) + data[mid + count:])


def _one_error_line(err: str) -> str:
    lines = [line for line in err.strip().splitlines() if line]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("stmot convert: error: "), err
    return lines[0]


def test_verify_images_catches_what_the_decoder_reports(make_seq, tmp_path: Path) -> None:
    """Corrupt image data behind intact headers: passed through by the header check (by design: no decode on
    the fast path), an error naming the file with --verify-images or --raw, a skipped frame with
    skip_bad_images."""
    from stmot_ros.bags import BagError, convert_sequence

    seq = make_seq()
    _zero_scan(seq / "img1" / "000003.jpg")
    assert convert_sequence(seq, tmp_path / "pass").frames == 6
    for opts in (ConvertOptions(verify_images=True), ConvertOptions(raw=True)):
        with pytest.raises(BagError, match=r"frame 3: .*000003\.jpg: corrupt image data \(Corrupt JPEG data"):
            convert_sequence(seq, tmp_path / "out", opts)
        assert not (tmp_path / "out").exists() or list((tmp_path / "out").iterdir()) == []
    warnings: list[str] = []
    res = convert_sequence(seq, tmp_path / "out", ConvertOptions(verify_images=True, skip_bad_images=True),
                           on_warning=warnings.append)
    assert [s.frame for s in res.skipped] == [3] and res.frames == 5 and res.topics[T.DETECTIONS] == 5
    assert len(warnings) == 1 and "frame 3 skipped" in warnings[0] and "000003.jpg" in warnings[0]


def test_skip_bad_images_skips_damage_only(make_seq, tmp_path: Path) -> None:
    """A truncated image is skipped with skip_bad_images; an image of the wrong size is not damage and stays
    an error (skip_bad_frames skips any bad frame)."""
    from stmot_ros.bags import BagError, convert_sequence

    seq = make_seq()
    cut = seq / "img1" / "000002.jpg"
    cut.write_bytes(cut.read_bytes()[:-200])
    res = convert_sequence(seq, tmp_path / "a", ConvertOptions(skip_bad_images=True))
    assert [(s.frame, "truncated JPEG" in s.reason) for s in res.skipped] == [(2, True)]
    assert cv2.imwrite(str(seq / "img1" / "000005.jpg"), np.zeros((40, 64, 3), np.uint8))
    with pytest.raises(BagError, match=r"frame 5: .*000005\.jpg: image is 64x40 but seqinfo\.ini says 64x48"):
        convert_sequence(seq, tmp_path / "b", ConvertOptions(skip_bad_images=True))
    res = convert_sequence(seq, tmp_path / "c", ConvertOptions(skip_bad_frames=True))
    assert [s.frame for s in res.skipped] == [2, 5]


def test_cli_verify_images_and_skip_bad_images(make_seq, tmp_path: Path, capsys) -> None:
    from stmot_ros.cli import main

    seq = make_seq()
    _zero_scan(seq / "img1" / "000004.jpg")
    out = tmp_path / "out"
    assert main(["convert", str(seq), "-o", str(out), "-q", "--verify-images"]) == 2
    assert "000004.jpg: corrupt image data" in _one_error_line(capsys.readouterr().err)
    assert main(["convert", str(seq), "-o", str(out), "-q", "--verify-images", "--skip-bad-images"]) == 0
    err = capsys.readouterr().err
    assert "warning: frame 4 skipped" in err and "000004.jpg" in err
    assert "1 frame(s) skipped (--skip-bad-images)" in err


def test_missing_seqinfo_needs_the_frame_rate(make_seq, tmp_path: Path, capsys) -> None:
    """The bag's stamps come from the frame rate: without seqinfo.ini it must be given, never guessed."""
    from stmot_ros.bags import BagError, convert_sequence
    from stmot_ros.cli import main

    seq = make_seq(seqinfo=False)
    with pytest.raises(BagError, match=r"seqinfo\.ini: missing, and the bag's stamps need the frame rate"):
        convert_sequence(seq, tmp_path / "out")
    with pytest.raises(BagError, match=r"seqinfo\.ini: missing"):
        convert_sequence(seq, tmp_path / "out", ConvertOptions(skip_bad_frames=True))
    assert main(["convert", str(seq), "-o", str(tmp_path / "out"), "-q"]) == 2
    assert "give it (--frame-rate)" in _one_error_line(capsys.readouterr().err)
    assert not (tmp_path / "out").exists() or list((tmp_path / "out").iterdir()) == []
    assert main(["convert", str(seq), "-o", str(tmp_path / "out"), "-q", "--frame-rate", "12.5"]) == 0
    meta = yaml.safe_load((tmp_path / "out" / seq.name / "metadata.yaml").read_text())
    custom = meta["rosbag2_bagfile_information"]["custom_data"]
    assert custom["stmot.frame_rate"] == "12.5"
    assert meta["rosbag2_bagfile_information"]["duration"]["nanoseconds"] == frame_stamp_ns(0, 6, 12.5)


def test_det_classes_txt_gives_each_detection_its_class(tmp_path: Path) -> None:
    """A MOT folder with det/classes.txt (what stmot synth writes): each detection keeps its class in the bag,
    as stmot track reads it; without the file every detection is --class-id's."""
    from stmot_ros.bags.reader import BagReader
    from test.test_mot15 import make_seq

    def classes(seq: Path, options: ConvertOptions) -> list[list[str]]:
        convert([seq], tmp_path / "bags" / seq.parent.name, options)
        with BagReader(tmp_path / "bags" / seq.parent.name / seq.name) as bag:
            return [[d.results[0].hypothesis.class_id for d in m.detections] for _, m in bag.messages(T.DETECTIONS)]
    seq = make_seq(tmp_path / "a")
    (seq / "det" / "classes.txt").write_text("car\ncyclist\ncar\n")
    assert classes(seq, ConvertOptions()) == [["car", "cyclist"], [], ["car"]]
    assert classes(make_seq(tmp_path / "b"), ConvertOptions(class_id="car")) == [["car", "car"], [], ["car"]]
