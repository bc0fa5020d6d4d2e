"""The converter's topic names and frame ids: absolute topics valid under the ROS 2 naming rules (checked by
rclpy's own validator and by the rules written out), unique; frame ids valid tf2 frames; the compressed image
topic where image_transport puts it; the QoS each kind of topic offers."""
from __future__ import annotations

import re

import pytest
from rosbags.interfaces import QosDurability, QosReliability

from stmot_ros.bags import topics as T

TOPICS = {name: getattr(T, name) for name in ("IMAGE_COMPRESSED", "IMAGE_RAW", "CAMERA_INFO", "DETECTIONS",
                                               "GROUND_TRUTH", "ODOM", "TF_STATIC")}
FRAMES = {name: getattr(T, name) for name in ("FRAME_ODOM", "FRAME_BASE", "FRAME_CAMERA")}
# ROS 2 topic names (design article "Topic and Service name mapping"): absolute, tokens of [A-Za-z0-9_] that do
# not start with a digit, separated by single slashes, no trailing slash, no double underscore
TOKEN = r"[A-Za-z_][A-Za-z0-9_]*"
ABSOLUTE = re.compile(rf"^(/{TOKEN})+$")


def test_every_module_topic_constant_is_listed() -> None:
    strings = {n for n, v in vars(T).items() if n.isupper() and isinstance(v, str)}
    assert strings == set(TOPICS) | set(FRAMES)


@pytest.mark.parametrize("name", sorted(TOPICS))
def test_topics_are_absolute_valid_ros_names(name: str) -> None:
    topic = TOPICS[name]
    assert ABSOLUTE.match(topic) and "__" not in topic, topic
    from rclpy.validate_full_topic_name import validate_full_topic_name

    assert validate_full_topic_name(topic) is True


def test_the_rules_reject_what_ros_rejects() -> None:
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_full_topic_name import validate_full_topic_name

    for bad in ("camera/image", "/camera/", "//odom", "/9lives", "/a b", "/odom~"):
        assert not ABSOLUTE.match(bad), bad
        with pytest.raises(InvalidTopicNameException):
            validate_full_topic_name(bad)


def test_topics_and_frames_are_unique() -> None:
    assert len(set(TOPICS.values())) == len(TOPICS)
    assert len(set(FRAMES.values())) == len(FRAMES)


def test_compressed_images_follow_image_transport() -> None:
    assert T.IMAGE_COMPRESSED == T.IMAGE_RAW + "/compressed"
    assert T.CAMERA_INFO.rsplit("/", 1)[0] == T.IMAGE_RAW.rsplit("/", 1)[0]  # camera_info beside the image


def test_frame_ids_are_tf2_frames() -> None:
    for frame in FRAMES.values():
        assert re.fullmatch(TOKEN, frame), frame  # tf2 frame ids carry no leading slash
    assert (T.FRAME_ODOM, T.FRAME_BASE) == ("odom", "base_link")  # REP 105


def test_offered_qos() -> None:
    assert T.STREAM_QOS.reliability == QosReliability.RELIABLE and T.STREAM_QOS.durability == QosDurability.VOLATILE
    assert T.LATCHED_QOS.durability == QosDurability.TRANSIENT_LOCAL and T.LATCHED_QOS.depth == 1
    assert T.STREAM_QOS.depth == 10
