"""The message layouts that :mod:`msg_adapters.cdr` writes and :mod:`msg_adapters.cdr_reader` reads, by type hash.

The direct encoders and readers hard-code the field order and types of a few messages. Each such layout is named
here by its RIHS01 type hash (REP 2011: a hash of the type description, so any change of a field, its type or
a nested type changes it). A program that hands those bytes to or from the middleware compares the hash of the
type it has installed with this one before it starts (:func:`check_layout`); ``test/msg_adapters/test_layouts.py``
checks that the hashes are those of the definitions in the project's typestore.
"""
from __future__ import annotations

from msg_adapters.errors import LayoutError

# type name -> the RIHS01 hash of the layout the direct encoders and readers assume
ASSUMED: dict[str, str] = {
    "vision_msgs/msg/Detection2DArray":   # vision_msgs 4.x (ROS 2 Humble and later)
        "RIHS01_214274120007f4a683866481336b70310268cfa107aebe9d594a6acf75bda968",
    "sensor_msgs/msg/Image":
        "RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47",
    "sensor_msgs/msg/CompressedImage":
        "RIHS01_15640771531571185e2efc8a100baf923961a4d15d5569652e6cb6691e8e371a",
}


def check_layout(typename: str, installed_hash: str, where: str = "") -> None:
    """LayoutError when ``installed_hash`` (``RIHS01_<hex>``, as rclpy prints a ``TypeHash``) of ``typename`` is
    not the layout assumed here; ``where`` (e.g. the topic) is named in the message. ``typename`` must be a key
    of :data:`ASSUMED`."""
    assumed = ASSUMED[typename]
    if installed_hash != assumed:
        at = f" on {where}" if where else ""
        raise LayoutError(f"{typename}{at} has type hash {installed_hash} here, but the direct CDR reader and "
                          f"encoder (msg_adapters) assume {assumed}: install the {typename.split('/')[0]} "
                          f"version this package was written for")
