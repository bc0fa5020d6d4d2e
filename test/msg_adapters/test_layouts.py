"""The layouts the direct CDR code assumes are the project's message definitions, and a different one is refused."""
from __future__ import annotations

import pytest

from msg_adapters.errors import AdapterError, LayoutError
from msg_adapters.layouts import ASSUMED, check_layout
from msg_adapters.typestore import typestore
from test.msg_adapters.test_typestore import OFFICIAL


@pytest.mark.parametrize("typename", sorted(ASSUMED))
def test_assumed_hashes_are_those_of_the_typestore(typename: str) -> None:
    """rosbags hashes the definitions the encoders are tested against (ROS 2 Jazzy, vision_msgs 4.x)."""
    assert typestore().hash_rihs01(typename) == ASSUMED[typename]


def test_detection_array_is_the_official_vision_msgs_4() -> None:
    assert ASSUMED["vision_msgs/msg/Detection2DArray"] == OFFICIAL["Detection2DArray"]


def test_check_layout_accepts_the_assumed_hash_and_refuses_another_in_one_line() -> None:
    for typename, hash_text in ASSUMED.items():
        check_layout(typename, hash_text, "/topic")
    other = "RIHS01_" + "0" * 64
    with pytest.raises(LayoutError) as info:
        check_layout("vision_msgs/msg/Detection2DArray", other, "/detections")
    text = str(info.value)
    assert "\n" not in text and isinstance(info.value, AdapterError)
    assert text.startswith(f"vision_msgs/msg/Detection2DArray on /detections has type hash {other} here")
    assert ASSUMED["vision_msgs/msg/Detection2DArray"] in text and "install the vision_msgs version" in text
