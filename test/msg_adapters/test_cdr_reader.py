"""The CDR readers give what the libraries' deserialized messages give (rosbags' and rclpy's: the oracle), and reject
bad bytes naming the field."""
from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest

from msg_adapters.cdr import Detection2DArrayEncoder
from msg_adapters.cdr_reader import (compressed_image_from_cdr, detection_rows_from_cdr, header_stamp_ns,
                                     image_from_cdr)
from msg_adapters.errors import AdapterError
from msg_adapters.factory import RosbagsFactory
from msg_adapters.images import COMPRESSED_IMAGE as COMPRESSED
from msg_adapters.images import IMAGE, compressed_image_to_bgr, image_to_bgr
from msg_adapters.typestore import typestore
from msg_adapters.common import header_ns
from msg_adapters.vision import DETECTION_ARRAY, DetectionRows, detection_array

TEXTS = ["", "a", "ab", "abc", "camera", "pedestrian", "Fußgänger", "7", "12345678"]
SPECIAL = [np.nan, np.inf, -np.inf, 0.0, -3.0]


def random_array(rng: np.random.Generator, f: RosbagsFactory) -> Any:
    """A Detection2DArray with random strings, 0-3 results per detection and some invalid boxes and scores."""
    def text() -> str:
        return TEXTS[rng.integers(len(TEXTS))]

    def value(low: float, high: float) -> float:
        return float(SPECIAL[rng.integers(len(SPECIAL))]) if rng.random() < 0.1 else float(rng.uniform(low, high))

    def header() -> Any:
        stamp = f.new("builtin_interfaces/msg/Time", sec=int(rng.integers(0, 2**31)),
                      nanosec=int(rng.integers(0, 10**9)))
        return f.new("std_msgs/msg/Header", stamp=stamp, frame_id=text())
    dets = []
    for _ in range(rng.integers(0, 6)):
        results = []
        for _ in range(rng.integers(0, 4)):
            pose = f.new("geometry_msgs/msg/PoseWithCovariance",
                         pose=f.new("geometry_msgs/msg/Pose",
                                    position=f.new("geometry_msgs/msg/Point", x=value(-9, 9), y=1.0, z=2.0),
                                    orientation=f.new("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=0.0, w=1.0)),
                         covariance=f.float64_array(rng.uniform(-1, 1, 36)))
            results.append(f.new("vision_msgs/msg/ObjectHypothesisWithPose",
                                 hypothesis=f.new("vision_msgs/msg/ObjectHypothesis", class_id=text(),
                                                  score=value(-5, 5)), pose=pose))
        bbox = f.new("vision_msgs/msg/BoundingBox2D",
                     center=f.new("vision_msgs/msg/Pose2D",
                                  position=f.new("vision_msgs/msg/Point2D", x=value(-50, 900), y=value(-50, 600)),
                                  theta=value(-1, 1)),
                     size_x=value(-10, 300), size_y=value(-10, 300))
        dets.append(f.new("vision_msgs/msg/Detection2D", header=header(), results=results, bbox=bbox, id=text()))
    return f.new(DETECTION_ARRAY, header=header(), detections=dets)


def valid_detection_rows(msg: Any) -> tuple[DetectionRows, int]:
    """What detection_rows_from_cdr must give for a deserialized Detection2DArray (either flavour): the detections
    with a finite box of positive size and a finite score (``results[0]``, 0 without results), as tlwh rows, and
    how many were left out."""
    keep = []
    for d in msg.detections:
        b = d.bbox
        w, h = float(b.size_x), float(b.size_y)
        box = (float(b.center.position.x) - w / 2.0, float(b.center.position.y) - h / 2.0, w, h)
        results = list(d.results)
        score = float(results[0].hypothesis.score) if results else 0.0
        if all(math.isfinite(v) for v in box) and w > 0 and h > 0 and math.isfinite(score):
            keep.append((box, score, str(results[0].hypothesis.class_id) if results else "", str(d.id)))
    rows = DetectionRows(header_ns(msg), str(msg.header.frame_id),
                         np.array([k[0] for k in keep], dtype=np.float64).reshape(-1, 4),
                         np.array([k[1] for k in keep], dtype=np.float64), tuple(k[2] for k in keep),
                         tuple(k[3] for k in keep))
    return rows, len(msg.detections) - len(keep)


def same_rows(got: DetectionRows, want: DetectionRows) -> None:
    assert (got.stamp_ns, got.frame_id, got.class_ids, got.ids) == \
        (want.stamp_ns, want.frame_id, want.class_ids, want.ids)
    assert got.boxes.shape == want.boxes.shape and got.boxes.dtype == np.float64
    np.testing.assert_array_equal(got.boxes, want.boxes)
    np.testing.assert_array_equal(got.scores, want.scores)


@pytest.mark.parametrize("little_endian", [True, False])
def test_reader_matches_the_deserialized_message(little_endian: bool) -> None:
    f, store = RosbagsFactory(), typestore()
    rng = np.random.default_rng(11)
    dropped = 0
    for _ in range(300):
        msg = random_array(rng, f)
        raw = bytes(store.serialize_cdr(msg, DETECTION_ARRAY, little_endian=little_endian))
        got, bad = detection_rows_from_cdr(raw)
        want, want_bad = valid_detection_rows(msg)
        same_rows(got, want)
        assert bad == want_bad
        dropped += bad
    assert dropped > 20  # the invalid rows were exercised


def test_reader_reads_what_rclpy_and_the_encoder_write() -> None:
    from rclpy.serialization import deserialize_message
    from vision_msgs.msg import Detection2DArray
    rng = np.random.default_rng(3)
    boxes, scores = rng.uniform(1, 500, (7, 4)), rng.uniform(0, 1, 7)
    raw = Detection2DArrayEncoder("cam", "car").encode(1_700_000_000_123_456_789, boxes, scores, list(range(7)))
    got, bad = detection_rows_from_cdr(raw)
    same_rows(got, valid_detection_rows(deserialize_message(raw, Detection2DArray))[0])
    assert bad == 0 and got.ids == tuple(str(i) for i in range(7)) and got.class_ids == ("car",) * 7


def test_truncated_or_foreign_bytes_raise_adapter_error() -> None:
    f, store = RosbagsFactory(), typestore()
    rng = np.random.default_rng(5)
    msg = random_array(rng, f)
    while not len(msg.detections):
        msg = random_array(rng, f)
    raw = bytes(store.serialize_cdr(msg, DETECTION_ARRAY))
    for cut in range(len(raw)):
        with pytest.raises(AdapterError, match=r"Detection2DArray: (not a CDR message|[\w\[\]., ]+ at byte \d+ of "
                                               rf"{max(cut, 4)}: )"):
            detection_rows_from_cdr(raw[:cut])
    with pytest.raises(AdapterError, match="not a CDR message"):
        detection_rows_from_cdr(b"\x07\x07" + raw[2:])
    huge = bytearray(raw)
    offset = 4 + 8 + 4 + len(msg.header.frame_id.encode()) + 1  # the detections count, after header.frame_id
    offset += -(offset - 4) % 4
    huge[offset:offset + 4] = (2**31).to_bytes(4, "little")
    with pytest.raises(AdapterError, match="count"):
        detection_rows_from_cdr(bytes(huge))


def test_errors_name_the_field_and_its_byte() -> None:
    raw = bytearray(Detection2DArrayEncoder("cam", "car").encode(5, [[1.0, 2.0, 3.0, 4.0]], [0.5], ["7"]))
    at = raw.rfind(b"7\x00") - 4  # detections[0].id: its length
    raw[at:at + 4] = bytes(4)
    with pytest.raises(AdapterError, match=rf"detections\[0\]\.id at byte {at} of {len(raw)}: has no terminating NUL"):
        detection_rows_from_cdr(bytes(raw))
    raw[at:at + 4] = (2).to_bytes(4, "little")
    raw[at + 4] = 0xff  # not UTF-8
    with pytest.raises(AdapterError, match=r"detections\[0\]\.id at byte \d+ of \d+: is not UTF-8"):
        detection_rows_from_cdr(bytes(raw))


def random_image(rng: np.random.Generator, f: RosbagsFactory, compressed: bool) -> Any:
    stamp = f.new("builtin_interfaces/msg/Time", sec=int(rng.integers(0, 2**31)), nanosec=int(rng.integers(0, 10**9)))
    head = f.new("std_msgs/msg/Header", stamp=stamp, frame_id=TEXTS[rng.integers(len(TEXTS))])
    data = f.uint8_array(rng.integers(0, 256, int(rng.integers(0, 40)), dtype=np.uint8))
    if compressed:
        return f.new(COMPRESSED, header=head, format=TEXTS[rng.integers(len(TEXTS))], data=data)
    return f.new(IMAGE, header=head, height=int(rng.integers(0, 2**32)), width=int(rng.integers(0, 9)),
                 encoding=TEXTS[rng.integers(len(TEXTS))], is_bigendian=int(rng.integers(0, 2)),
                 step=int(rng.integers(0, 2**32)), data=data)


@pytest.mark.parametrize("compressed", [False, True], ids=["Image", "CompressedImage"])
@pytest.mark.parametrize("little_endian", [True, False])
def test_image_readers_give_the_fields_of_the_message(compressed: bool, little_endian: bool) -> None:
    f, store = RosbagsFactory(), typestore()
    rng = np.random.default_rng(17)
    msgtype = COMPRESSED if compressed else IMAGE
    for _ in range(200):
        msg = random_image(rng, f, compressed)
        raw = bytes(store.serialize_cdr(msg, msgtype, little_endian=little_endian))
        got = compressed_image_from_cdr(raw) if compressed else image_from_cdr(raw)
        assert got.stamp_ns == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        assert got.frame_id == msg.header.frame_id and bytes(got.data) == bytes(msg.data) and got.data.readonly
        if compressed:
            assert got.format == msg.format
        else:
            assert (got.height, got.width, got.encoding, got.is_bigendian, got.step) == \
                (msg.height, msg.width, msg.encoding, msg.is_bigendian, msg.step)
        for cut in range(len(raw)):
            with pytest.raises(AdapterError, match=rf"^{msgtype.rsplit('/', 1)[1]}: "):
                (compressed_image_from_cdr if compressed else image_from_cdr)(raw[:cut])


def test_images_decode_from_the_bytes_of_rclpy_messages_without_a_copy() -> None:
    import cv2
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import CompressedImage, Image

    rng = np.random.default_rng(1)
    pixels = rng.integers(0, 256, (6, 5, 3), dtype=np.uint8)
    raw = serialize_message(Image(height=6, width=5, encoding="bgr8", step=16, data=np.pad(
        pixels.reshape(6, 15), ((0, 0), (0, 1))).tobytes()))  # one byte of row padding
    img = image_from_cdr(raw)
    view = image_to_bgr(img, copy=False)
    assert np.array_equal(view, pixels) and not view.flags.writeable
    assert np.shares_memory(view, np.frombuffer(raw, np.uint8))
    assert np.array_equal(image_to_bgr(img), pixels) and image_to_bgr(img).flags.writeable
    ok, jpeg = cv2.imencode(".jpg", cv2.resize(pixels, (64, 48)))
    comp = compressed_image_from_cdr(serialize_message(CompressedImage(format="jpeg", data=jpeg.tobytes())))
    assert comp.format == "jpeg"
    assert np.array_equal(compressed_image_to_bgr(comp), cv2.imdecode(jpeg, cv2.IMREAD_COLOR))
    with pytest.raises(AdapterError, match="CompressedImage: data at byte"):
        compressed_image_from_cdr(serialize_message(CompressedImage(format="jpeg", data=jpeg.tobytes()))[:-3])


@pytest.mark.parametrize("compressed", [False, True], ids=["Image", "CompressedImage"])
def test_an_image_frame_id_with_nul_is_rejected(compressed: bool) -> None:
    """The node writes the image's frame id into its tracks, whose encoder cannot take NUL: rejected here."""
    f, store = RosbagsFactory(), typestore()
    head = f.new("std_msgs/msg/Header", stamp=f.new("builtin_interfaces/msg/Time", sec=1, nanosec=2),
                 frame_id="cam\x00era")
    data = f.uint8_array(b"\x01\x02\x03")
    if compressed:
        raw = bytes(store.serialize_cdr(f.new(COMPRESSED, header=head, format="jpeg", data=data), COMPRESSED))
    else:
        raw = bytes(store.serialize_cdr(f.new(IMAGE, header=head, height=1, width=1, encoding="bgr8",
                                              is_bigendian=0, step=3, data=data), IMAGE))
    name = "CompressedImage" if compressed else "Image"
    with pytest.raises(AdapterError, match=rf"^{name}: header at byte 12 of \d+: frame_id contains NUL"):
        (compressed_image_from_cdr if compressed else image_from_cdr)(raw)


def test_each_detection_keeps_its_own_class_id() -> None:
    """The class of a detection is its results[0].hypothesis.class_id (later results do not count), "" without
    results; a class id holding NUL rejects the array, naming the field (the node publishes each track's
    class, and the encoder cannot write NUL)."""
    from rclpy.serialization import deserialize_message
    from vision_msgs.msg import Detection2DArray
    raw = Detection2DArrayEncoder("cam", "car").encode(5, [[1.0, 2.0, 3.0, 4.0]] * 3, [0.5, 0.6, 0.7],
                                                       class_ids=["car", "cyclist", "pedestrian"])
    got, _ = detection_rows_from_cdr(raw)
    assert got.class_ids == ("car", "cyclist", "pedestrian")
    assert got.class_ids == tuple(d.results[0].hypothesis.class_id
                                  for d in deserialize_message(raw, Detection2DArray).detections)
    f, store = RosbagsFactory(), typestore()
    msg = detection_array(f, 5, "cam", [[1.0, 2.0, 3.0, 4.0]] * 2, [0.5, 0.6], class_id="car")
    msg.detections[1].results.append(copy.deepcopy(msg.detections[1].results[0]))
    msg.detections[0].results.clear()
    msg.detections[1].results[1].hypothesis.class_id = "second"
    got, _ = detection_rows_from_cdr(bytes(store.serialize_cdr(msg, DETECTION_ARRAY)))
    assert got.class_ids == ("", "car")
    msg.detections[1].results[0].hypothesis.class_id = "c\x00r"
    with pytest.raises(AdapterError, match=r"detections\[1\]\.results\[0\]\.hypothesis\.class_id at byte \d+ of "
                                           r"\d+: contains NUL"):
        detection_rows_from_cdr(bytes(store.serialize_cdr(msg, DETECTION_ARRAY)))


def test_header_stamp_ns_reads_the_stamp_alone() -> None:
    raw = Detection2DArrayEncoder("cam", "car").encode(1_700_000_000_040_000_001, [[1.0, 2.0, 3.0, 4.0]], [0.5])
    assert header_stamp_ns(raw) == 1_700_000_000_040_000_001
    assert header_stamp_ns(bytes(raw[:12])) == 1_700_000_000_040_000_001  # the rest is not read
    assert header_stamp_ns(bytes(raw[:11])) is None and header_stamp_ns(b"not even read") is None
