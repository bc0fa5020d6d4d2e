"""The player reads every bag format (:func:`stmot_ros.replay.bag.open_reader`): TUD-Campus converted to MCAP and
rewritten by rosbags-convert into SQLite 3 and ROS 1 (:mod:`test.bags.formats`) play the same topics, types, QoS
and byte-identical CDR payloads (ROS 1 messages converted back to CDR); a ROS 1 bag with ROS 1 Noetic's own
definitions (as kitti2bag writes them) plays the ROS 2 types they map to; bad files give one error line."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from rosbags.rosbag1 import Writer as Writer1
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from msg_adapters.typestore import typestore
from stmot_ros.cli import main
from stmot_ros.replay import ReplayError
from stmot_ros.replay.bag import open_reader, played_topics
from test.bags.formats import bad_bag_files, campus_bags
from test.replay.helpers import counter_args, node, replay
from test.ros_env import DomainClaim

OTHERS = ("mcap-file", "sqlite3", "sqlite3-file", "ros1")


@pytest.fixture(scope="module")
def bags(mot15: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return campus_bags(mot15, tmp_path_factory.mktemp("formats"))


def _played(path: Path, **kwargs: Any) -> dict[str, Any]:
    """topic -> (type, count, header, (reliability, durability, history, depth), [(log time, bytes), ...])."""
    reader = open_reader(path)
    try:
        out = {}
        for t in played_topics(reader, path, [], {}, **kwargs):
            msgs = [(ns, bytes(raw)) for _, ns, raw in reader.messages(connections=t.connections)]
            qos = (t.qos.reliability, t.qos.durability, t.qos.history, t.qos.depth)
            out[t.name] = (t.msgtype, t.cls, t.count, t.header, qos, msgs)
        return out
    finally:
        reader.close()


@pytest.mark.parametrize("fmt", OTHERS)
def test_every_format_plays_the_mcap_originals_cdr_bytes(bags: dict[str, Path], fmt: str) -> None:
    """Per topic: the same type, class, count, QoS, log times and byte-identical CDR payloads (no padding or
    other byte differences: rosbags writes CDR padding as zeros both ways)."""
    want, got = _played(bags["mcap"]), _played(bags[fmt])
    assert list(got) == list(want)
    for topic in want:
        assert got[topic][:5] == want[topic][:5], topic
        assert len(got[topic][5]) == want[topic][2]
        assert got[topic][5] == want[topic][5], f"{topic}: payloads or log times differ"
    assert want["/tf_static"][4][1] == DurabilityPolicy.TRANSIENT_LOCAL
    a, b = open_reader(bags["mcap"]), open_reader(bags[fmt])
    try:
        assert (b.start_time, b.end_time, b.duration, b.message_count) == \
            (a.start_time, a.end_time, a.duration, a.message_count)
        start = a.start_time + 1_000_000_000  # --start-offset 1
        assert [(c.topic, t) for c, t, _ in b.messages(start=start)] == \
            [(c.topic, t) for c, t, _ in a.messages(start=start)]
    finally:
        a.close()
        b.close()


# -- a ROS 1 bag written with ROS 1 Noetic's definitions -----------------------------------------------------
IMAGE, INFO, TF, TF_STATIC, MARKERS = "/kitti/camera/image_raw", "/kitti/camera/camera_info", "/tf", "/tf_static", \
    "/markers"
T0 = 1_317_000_000_000_000_000


def _noetic() -> Any:
    ts = get_typestore(Stores.ROS1_NOETIC)
    for name in ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage"):  # rosbags' Noetic store has neither
        ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", name))
    return ts


def _msgs(ts: Any, ros: int, k: int) -> dict[str, Any]:
    """The same content as ROS 1 (``ros=1``, with header.seq) or ROS 2 messages, per topic."""
    T = ts.types
    stamp = T["builtin_interfaces/msg/Time"](sec=1_317_000_000 + k, nanosec=250_000_000)

    def header(frame: str) -> Any:
        return T["std_msgs/msg/Header"](**({"seq": 40 + k} if ros == 1 else {}), stamp=stamp, frame_id=frame)

    img = T["sensor_msgs/msg/Image"](header=header("camera"), height=2, width=3, encoding="bgr8", is_bigendian=0,
                                     step=9, data=np.arange(18, dtype=np.uint8) + k)
    roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    cal = {"D" if ros == 1 else "d": np.array([0.1, -0.2, 0.0, 0.0, 0.0]),
           "K" if ros == 1 else "k": np.arange(9, dtype=np.float64), "R" if ros == 1 else "r": np.eye(3).ravel(),
           "P" if ros == 1 else "p": np.arange(12, dtype=np.float64)}
    info = T["sensor_msgs/msg/CameraInfo"](header=header("camera"), height=2, width=3, distortion_model="plumb_bob",
                                           binning_x=0, binning_y=0, roi=roi, **cal)
    G = {n: T[f"geometry_msgs/msg/{n}"] for n in ("Transform", "TransformStamped", "Vector3", "Quaternion")}
    tr = G["TransformStamped"](header=header("base_link"), child_frame_id="camera",
                               transform=G["Transform"](translation=G["Vector3"](x=0.27, y=0.0, z=1.65),
                                                        rotation=G["Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))
    tf_type = "tf/msg/tfMessage" if ros == 1 else "tf2_msgs/msg/TFMessage"
    return {IMAGE: img, INFO: info, TF: T[tf_type](transforms=[tr]),
            TF_STATIC: T["tf2_msgs/msg/TFMessage"](transforms=[tr])}


def _marker_array(ts: Any, k: int) -> Any:
    T = ts.types
    V = {n: T[f"geometry_msgs/msg/{n}"] for n in ("Point", "Quaternion", "Pose", "Vector3")}
    header = T["std_msgs/msg/Header"](seq=k, stamp=T["builtin_interfaces/msg/Time"](sec=1, nanosec=2), frame_id="map")
    marker = T["visualization_msgs/msg/Marker"](
        header=header, ns="tracks", id=7 + k, type=1, action=0,
        pose=V["Pose"](position=V["Point"](x=1.0, y=2.0, z=3.0), orientation=V["Quaternion"](x=0.0, y=0.0, z=0.0,
                                                                                            w=1.0)),
        scale=V["Vector3"](x=1.0, y=1.0, z=1.0), color=T["std_msgs/msg/ColorRGBA"](r=1.0, g=0.0, b=0.0, a=1.0),
        lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0), frame_locked=False, points=[], colors=[],
        text="car", mesh_resource="", mesh_use_embedded_materials=False)
    return T["visualization_msgs/msg/MarkerArray"](markers=[marker])


TYPES1 = {IMAGE: "sensor_msgs/msg/Image", INFO: "sensor_msgs/msg/CameraInfo", TF: "tf/msg/tfMessage",
          TF_STATIC: "tf2_msgs/msg/TFMessage", MARKERS: "visualization_msgs/msg/MarkerArray"}


@pytest.fixture(scope="module")
def noetic_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three frames of image, camera_info, /tf (legacy tf/tfMessage), a latched /tf_static and a MarkerArray."""
    ts = _noetic()
    path = tmp_path_factory.mktemp("noetic") / "kitti_like.bag"
    with Writer1(path) as w:
        conns = {t: w.add_connection(t, m, typestore=ts, latching=int(t == TF_STATIC)) for t, m in TYPES1.items()}
        w.write(conns[TF_STATIC], T0, ts.serialize_ros1(_msgs(ts, 1, 0)[TF_STATIC], TYPES1[TF_STATIC]))
        for k in range(3):
            for topic, msg in _msgs(ts, 1, k).items():
                if topic != TF_STATIC:
                    w.write(conns[topic], T0 + k * 100_000_000 + 1, ts.serialize_ros1(msg, TYPES1[topic]))
            w.write(conns[MARKERS], T0 + k * 100_000_000 + 2, ts.serialize_ros1(_marker_array(ts, k), TYPES1[MARKERS]))
    return path


def test_a_noetic_bag_plays_the_ros2_types_it_maps_to(noetic_bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    played = _played(noetic_bag)
    assert {t: p[0] for t, p in played.items()} == {**TYPES1, TF: "tf2_msgs/msg/TFMessage"}
    assert {t: p[2] for t, p in played.items()} == {IMAGE: 3, INFO: 3, TF: 3, TF_STATIC: 1, MARKERS: 3}
    # QoS as ros1_bridge gives it: reliable; latched -> transient local (one message per latched publisher)
    assert played[TF_STATIC][4][:2] == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
    assert played[TF_STATIC][4][3] == 1
    assert played[IMAGE][4][:2] == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)
    assert played[IMAGE][4][3] == 10
    # byte for byte what a ROS 2 publisher of the same content sends (no seq; CameraInfo's d, k, r, p)
    ts2 = typestore()
    for k in range(3):
        for topic, msg in _msgs(ts2, 2, k).items():
            if topic != TF_STATIC or k == 0:
                assert played[topic][5][k][1] == bytes(ts2.serialize_cdr(msg, played[topic][0])), (topic, k)
    # visualization_msgs/Marker gained fields in ROS 2: migrated field by field, with a warning
    err = capsys.readouterr().err
    assert f"topic {MARKERS}: the ROS 1 definition of visualization_msgs/msg/MarkerArray differs" in err
    assert "ROS 2 adds texture_resource, texture, uv_coordinates, mesh_file" in err
    for k in range(3):
        m = ts2.deserialize_cdr(played[MARKERS][5][k][1], "visualization_msgs/msg/MarkerArray").markers[0]
        assert (m.ns, m.id, m.text, m.pose.position.y, m.texture_resource, m.mesh_file.filename) == \
            ("tracks", 7 + k, "car", 2.0, "", "")


def test_a_damaged_ros1_message_names_the_bag_and_topic(tmp_path: Path) -> None:
    ts = _noetic()
    path = tmp_path / "damaged.bag"
    with Writer1(path) as w:
        c = w.add_connection(IMAGE, TYPES1[IMAGE], typestore=ts)
        w.write(c, T0, ts.serialize_ros1(_msgs(ts, 1, 0)[IMAGE], TYPES1[IMAGE]))
        w.write(c, T0 + 1, b"\x01\x02\x03")
    reader = open_reader(path)
    try:
        it = reader.messages()
        assert next(it)[1] == T0
        with pytest.raises(ReplayError, match=rf"bag {path}, topic {IMAGE}: the sensor_msgs/msg/Image message at "
                                              rf"log time {T0 + 1} ns cannot be converted from ROS 1 to CDR"):
            next(it)
    finally:
        reader.close()


def test_bad_files_of_the_new_formats(bags: dict[str, Path], tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    bad = bad_bag_files(tmp_path, bags["ros1"])
    cases = [(bad["truncated"], "cannot be read as a ROS 1 bag: "),
             (bad["not_db"], "cannot be read as a SQLite 3 file: "),
             (bad["other"], "not a bag; expected a rosbag2 folder"), (tmp_path / "nope.bag", "not found")]
    for path, why in cases:
        with pytest.raises(ReplayError, match=why):
            open_reader(path)
        assert main(["replay", str(path), "--prefault-mb", "0"]) == 2
        err = capsys.readouterr().err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in err, err
        assert lines[0].startswith(f"stmot replay: error: bag {path}: {why}"), err


def test_a_ros1_bag_over_dds_delivers_the_mcap_originals_bytes(bags: dict[str, Path], domain: DomainClaim) -> None:
    """``stmot replay X.bag --rate 0``: every message of every topic, in order, with the MCAP original's bytes."""
    from test.replay.test_player import same_bytes

    want = _played(bags["mcap"])
    spec = {t: p[0] + (":transient_local" if t == "/tf_static" else "") for t, p in want.items()}
    env = domain.env()
    sub = node("counter", counter_args(spec, {t: p[2] for t, p in want.items()}), env)
    try:
        player = replay([str(bags["ros1"]), "--rate", "0", "--wait-for-subscribers", "1", "-q"], env)
        assert player.finish() == 0, player.stderr
        assert sub.finish() == 0, sub.stderr
    finally:
        sub.stop()
    got = sub.json_line()
    for topic, p in want.items():
        assert same_bytes(got[topic]["sha"], [raw for _, raw in p[5]]), f"{topic}: payloads differ or out of order"
