"""Error types of msg_adapters."""
from __future__ import annotations

from stmot_ros.errors import StmotError


class AdapterError(StmotError, ValueError):
    """A value cannot be put into, or read from, a ROS message; the message names the field."""


class LayoutError(AdapterError):
    """The installed definition of a message type is not the layout msg_adapters reads and writes directly."""
