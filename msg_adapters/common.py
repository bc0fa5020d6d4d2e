"""Stamps and headers (``builtin_interfaces/msg/Time``, ``std_msgs/msg/Header``) for either flavour.

Stamps are integer nanoseconds since the Unix epoch throughout the project (ROS time: ``sec`` int32,
``nanosec`` uint32 in [0, 1e9)).
"""
from __future__ import annotations

from typing import Any

from msg_adapters.errors import AdapterError
from msg_adapters.factory import MessageFactory

NS_PER_S = 1_000_000_000
_MAX_NS = (2**31 - 1) * NS_PER_S + NS_PER_S - 1


def split_ns(ns: int) -> tuple[int, int]:
    """``(sec, nanosec)`` of a stamp in ns; AdapterError if it is not an int in [0, 2**31 s)."""
    if isinstance(ns, bool):
        raise AdapterError(f"stamp {ns!r}: expected integer nanoseconds")
    if not isinstance(ns, int):
        try:
            if int(ns) != ns:
                raise ValueError
            ns = int(ns)
        except (TypeError, ValueError):
            raise AdapterError(f"stamp {ns!r}: expected integer nanoseconds") from None
    if not 0 <= ns <= _MAX_NS:
        raise AdapterError(f"stamp {ns} ns: outside what builtin_interfaces/Time holds (0 .. 2**31 s)")
    return divmod(ns, NS_PER_S)


def time_msg(f: MessageFactory, ns: int) -> Any:
    """A ``builtin_interfaces/msg/Time`` for ``ns`` nanoseconds since the epoch."""
    sec, nanosec = split_ns(ns)
    return f.new("builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)


def header(f: MessageFactory, ns: int, frame_id: str) -> Any:
    """A ``std_msgs/msg/Header`` stamped ``ns`` in frame ``frame_id``."""
    return f.new("std_msgs/msg/Header", stamp=time_msg(f, ns), frame_id=str(frame_id))


def stamp_ns(stamp: Any) -> int:
    """Nanoseconds of a ``builtin_interfaces/msg/Time`` (read by attribute, either flavour)."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def header_ns(msg: Any) -> int:
    """Nanoseconds of ``msg.header.stamp``."""
    return stamp_ns(msg.header.stamp)
