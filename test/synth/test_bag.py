"""The generated bag: every topic decodes (rosbags, and the independent mcap decoders), with the expected
counts, stamps, frames and content, and it agrees with the MOTChallenge folder beside it."""
from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from msg_adapters.common import header_ns
from msg_adapters.geometry import yaw_from_quaternion
from stmot_ros.bags import BagReader, export_topic, topics as T
from stmot_ros.mot15 import MOTSequence, read_mot_file
from stmot_ros.synth import frame_stamps

from test.synth.conftest import Run


def _by_topic(bag: Path) -> dict[str, list[tuple[int, object]]]:
    out: dict[str, list[tuple[int, object]]] = {}
    with BagReader(bag) as r:
        for topic in r.topics:
            out[topic] = list(r.messages(topic))
    return out


def test_every_topic_decodes_with_the_expected_counts(clean_run: Run) -> None:
    o, res = clean_run.options, clean_run.result
    msgs = _by_topic(res.bag)
    n = o.frames
    odom_n = len(clean_run.scene["odom"]["stamps_ns"])
    assert {t: len(v) for t, v in msgs.items()} == {
        T.TF_STATIC: 1, T.ODOM: odom_n, T.CAMERA_INFO: n, T.IMAGE_COMPRESSED: n, T.DETECTIONS: n, T.GROUND_TRUTH: n}
    assert res.topics == {t: len(v) for t, v in msgs.items()}
    # odometry at 50 Hz from before frame 1 to after the last frame, never on a frame stamp
    stamps = frame_stamps(o)
    odom_stamps = [header_ns(m) for _, m in msgs[T.ODOM]]
    assert odom_stamps[0] < stamps[0] and odom_stamps[-1] > stamps[-1] + round(o.det_latency * 1e9)
    assert np.allclose(np.diff(odom_stamps), 1e9 / o.odom_rate, atol=1)
    assert not set(odom_stamps) & set(stamps)
    latency = round(o.det_latency * 1e9)
    for topic, delay in ((T.CAMERA_INFO, 0), (T.IMAGE_COMPRESSED, 0), (T.DETECTIONS, latency),
                         (T.GROUND_TRUTH, latency)):
        assert [header_ns(m) for _, m in msgs[topic]] == stamps
        assert [lt - delay for lt, _ in msgs[topic]] == stamps
        assert all(m.header.frame_id == T.FRAME_CAMERA for _, m in msgs[topic])
    assert all(lt == header_ns(m) for lt, m in msgs[T.ODOM])
    for _, m in msgs[T.ODOM]:
        assert (m.header.frame_id, m.child_frame_id) == (T.FRAME_ODOM, T.FRAME_BASE)
    # images decode to the configured size; camera_info is the ideal pinhole of the options
    img = cv2.imdecode(np.frombuffer(bytes(msgs[T.IMAGE_COMPRESSED][0][1].data), np.uint8), cv2.IMREAD_COLOR)
    assert img.shape == (o.height, o.width, 3) and msgs[T.IMAGE_COMPRESSED][0][1].format == "jpeg"
    info = msgs[T.CAMERA_INFO][0][1]
    f = (o.width / 2) / math.tan(math.radians(o.hfov_deg) / 2)
    np.testing.assert_allclose(info.k, [f, 0, o.width / 2, 0, f, o.height / 2, 0, 0, 1])
    assert (info.width, info.height) == (o.width, o.height)
    # /tf_static: the optical frame at (0, 0, mount_height), pitched down by pitch
    (_, tf), = msgs[T.TF_STATIC]
    (tr,) = tf.transforms
    assert (tr.header.frame_id, tr.child_frame_id) == (T.FRAME_BASE, T.FRAME_CAMERA)
    t = tr.transform.translation
    assert (t.x, t.y, t.z) == (0.0, 0.0, o.mount_height)
    q = tr.transform.rotation
    x, y, z, w = q.x, q.y, q.z, q.w
    optical_z = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])  # forward axis
    assert math.isclose(math.asin(-optical_z[2]), o.pitch, abs_tol=1e-12)
    # the bag's custom_data lets the frame clock and the node's camera settings be recovered
    with BagReader(res.bag) as r:
        clock = r.frame_clock()
        custom = r.custom_data
    assert (clock.start_ns, clock.frame_rate) == (o.start_ns, o.fps)
    assert float(custom["stmot.camera_height"]) == o.mount_height
    assert float(custom["stmot.camera_pitch"]) == o.pitch


def test_ground_truth_and_detections_match_the_mot_folder(clean_run: Run, tmp_path: Path) -> None:
    res = clean_run.result
    msgs = _by_topic(res.bag)
    gt = read_mot_file(res.mot_dir / "gt" / "gt.txt", "gt")
    det = read_mot_file(res.mot_dir / "det" / "det.txt", "det")
    gt_full = np.loadtxt(res.mot_dir / "gt" / "gt.txt", delimiter=",", ndmin=2)
    for k, ((_, g), (_, d)) in enumerate(zip(msgs[T.GROUND_TRUTH], msgs[T.DETECTIONS]), start=1):
        rows = gt_full[gt_full[:, 0] == k]
        assert [int(x.id) for x in g.detections] == rows[:, 1].astype(int).tolist()
        for x, row in zip(g.detections, rows):
            assert x.results[0].hypothesis.class_id in ("pedestrian", "car")
            assert x.results[0].hypothesis.score == 1.0
            p = x.results[0].pose.pose.position
            assert (round(p.x, 3), round(p.y, 3), p.z) == (row[7], row[8], 0.0)
        scores = [x.results[0].hypothesis.score for x in d.detections]
        assert scores == sorted(scores, reverse=True) and all(0.0 <= s <= 1.0 for s in scores)
        assert len(d.detections) == int((det[:, 0] == k).sum())
    for topic, kind, src in ((T.GROUND_TRUTH, "gt", gt), (T.DETECTIONS, "det", det)):
        out = tmp_path / f"{topic.strip('/')}.txt"
        export_topic(res.bag, topic, out)
        got = read_mot_file(out, kind)

        def ordered(a: np.ndarray) -> np.ndarray:
            return a[np.lexsort(a[:, ::-1].T)]

        np.testing.assert_allclose(ordered(got[:, :7]), ordered(src[:, :7]), atol=1e-6)
    seq = MOTSequence.open(res.mot_dir)
    assert (seq.info.name, seq.info.length, seq.info.width, seq.info.height) == (
        clean_run.options.name, clean_run.options.frames, clean_run.options.width, clean_run.options.height)
    assert (res.mot_dir / "img1" / "000001.jpg").read_bytes() == bytes(msgs[T.IMAGE_COMPRESSED][0][1].data)
    calib = yaml.safe_load((res.mot_dir / "camera.yaml").read_text())
    assert calib["image_width"] == clean_run.options.width


def test_independent_mcap_decoders_read_every_message(default_run: Run) -> None:
    mcap_reader = pytest.importorskip("mcap.reader")
    decoder = pytest.importorskip("mcap_ros2.decoder")
    (path,) = default_run.result.bag.glob("*.mcap")
    counts: dict[str, int] = {}
    last = 0
    with path.open("rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[decoder.DecoderFactory()])
        for _, ch, m, msg in reader.iter_decoded_messages(log_time_order=False):
            counts[ch.topic] = counts.get(ch.topic, 0) + 1
            assert m.log_time >= last  # written in log-time order
            last = m.log_time
            if ch.topic == T.ODOM:
                q = msg.pose.pose.orientation
                assert -math.pi < yaw_from_quaternion((q.x, q.y, q.z, q.w)) <= math.pi
    assert counts == default_run.result.topics


def test_no_images_bag_and_raw_images(synth_root: Path) -> None:
    from stmot_ros.synth import generate, preset
    res = generate(preset("clean", duration=0.5, images=False, name="noimg"), synth_root / "noimg")
    assert T.IMAGE_COMPRESSED not in res.topics and T.IMAGE_RAW not in res.topics
    assert res.topics[T.DETECTIONS] == 10 and not (res.mot_dir / "img1").exists() and res.notes
    raw = generate(preset("clean", duration=0.25, width=320, height=180, raw=True, name="raw"), synth_root / "raw")
    msgs = _by_topic(raw.bag)
    img = msgs[T.IMAGE_RAW][0][1]
    assert (img.encoding, img.width, img.height, img.step) == ("bgr8", 320, 180, 960)
    jpeg = cv2.imdecode(np.fromfile(raw.mot_dir / "img1" / "000001.jpg", np.uint8), cv2.IMREAD_COLOR)
    pixels = np.frombuffer(bytes(img.data), np.uint8).reshape(180, 320, 3)
    assert np.abs(jpeg.astype(int) - pixels).mean() < 6  # the same picture (JPEG of the raw frame)
