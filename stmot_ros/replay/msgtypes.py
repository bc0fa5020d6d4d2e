"""Message classes for rclpy endpoints and header stamps read straight from serialized CDR bytes.

The player and the recorder never deserialize a message: they move the CDR bytes of the bag (or of the wire)
as they are. They need the generated Python class only to create the rclpy endpoint (its type support), and,
for lockstep playback and header-stamp log times, the ``std_msgs/Header`` stamp, which is the first field of
a message that has a header: in CDR it sits right after the 4-byte encapsulation header, as ``int32 sec`` and
``uint32 nanosec`` (the byte order is given by the encapsulation kind).
"""
from __future__ import annotations

import importlib
import struct
from typing import Any

from stmot_ros.replay.errors import ReplayError

Stamp = tuple[int, int]  # (sec, nanosec) of a builtin_interfaces/Time

_LE = struct.Struct("<iI")
_BE = struct.Struct(">iI")


def message_class(msgtype: str, *, where: str) -> Any:
    """The rclpy message class of ``pkg/msg/Type``; ``where`` (e.g. "bag X, topic /t") goes into the error."""
    parts = msgtype.split("/")
    if len(parts) == 2:  # ROS 1 style pkg/Type
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ReplayError(f"{where}: message type {msgtype!r} is not of the form pkg/msg/Type")
    pkg, kind, name = parts
    try:
        module = importlib.import_module(f"{pkg}.{kind}")
    except ImportError as exc:
        raise ReplayError(f"{where}: unknown message type {msgtype!r}: Python package {pkg!r} is not installed "
                          f"({exc})") from None
    cls = getattr(module, name, None)
    if cls is None or not hasattr(cls, "get_fields_and_field_types"):
        raise ReplayError(f"{where}: unknown message type {msgtype!r}: {pkg}.{kind} has no message {name!r}")
    return cls


def has_header(cls: Any) -> bool:
    """Whether the first field of the message class is a ``std_msgs/Header``."""
    fields = cls.get_fields_and_field_types()
    first = next(iter(fields.values()), None)
    return first in ("std_msgs/Header", "std_msgs/msg/Header")


def header_stamp(raw: bytes | memoryview) -> Stamp:
    """The header stamp ``(sec, nanosec)`` of a serialized message whose first field is a std_msgs/Header."""
    if len(raw) < 12:
        raise ValueError(f"serialized message of {len(raw)} bytes is too short to hold a header stamp")
    little = raw[1] & 1  # encapsulation kind: 0x0001 CDR_LE, 0x0000 CDR_BE (and likewise for XCDR variants)
    return (_LE if little else _BE).unpack_from(raw, 4)


def stamp_ns(stamp: Stamp) -> int:
    """Nanoseconds of a ``(sec, nanosec)`` stamp."""
    return stamp[0] * 1_000_000_000 + stamp[1]
