"""Message factories: how adapters construct messages of either flavour (rosbags or rclpy).

Every adapter builds messages through a :class:`MessageFactory`, so one function serves both flavours:

* :class:`RosbagsFactory` builds the dataclasses of a rosbags ``Typestore`` (what bags are written with; no
  ROS install needed). Primitive arrays are numpy arrays, as rosbags' serializer expects.
* :class:`RclpyFactory` builds rclpy message objects by importing ``<package>.msg`` on first use (the
  packages must be installed). Primitive arrays are ``array.array`` / lists, as rclpy's setters expect.

Adapters that *read* a message use attribute access only, which both flavours support, and never modify it.
"""
from __future__ import annotations

import array
import importlib
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
from rosbags.typesys.store import Typestore

from msg_adapters.errors import AdapterError


class MessageFactory(Protocol):
    """Builds messages of one flavour. ``typename`` is a ROS 2 name such as ``sensor_msgs/msg/Image``."""

    def new(self, typename: str, /, **fields: Any) -> Any:
        """A new message of ``typename`` with every field given as a keyword."""
        ...

    def uint8_array(self, data: bytes | bytearray | memoryview | np.ndarray) -> Any:
        """The value to assign to a ``uint8[]`` field holding ``data`` (raw bytes)."""
        ...

    def float64_array(self, values: Sequence[float] | np.ndarray) -> Any:
        """The value to assign to a ``float64[]`` or ``float64[N]`` field."""
        ...

    def byte(self, value: int) -> Any:
        """The value to assign to a ``byte`` field holding ``value`` (0..255)."""
        ...


def _split(typename: str) -> tuple[str, str]:
    parts = typename.split("/")
    if len(parts) != 3 or parts[1] != "msg" or not all(parts):
        raise AdapterError(f"message type {typename!r}: expected 'package/msg/Name'")
    return parts[0], parts[2]


class RosbagsFactory:
    """Builds rosbags message dataclasses from ``store`` (default: the project's typestore)."""

    def __init__(self, store: Typestore | None = None) -> None:
        if store is None:
            from msg_adapters.typestore import typestore
            store = typestore()
        self.store = store

    def new(self, typename: str, /, **fields: Any) -> Any:
        try:
            cls = self.store.types[typename]
        except KeyError:
            raise AdapterError(f"message type {typename!r} is not in the rosbags typestore") from None
        return cls(**fields)

    def uint8_array(self, data: bytes | bytearray | memoryview | np.ndarray) -> np.ndarray:
        """A uint8 numpy view of ``data`` (no copy; a numpy array is flattened, and must be uint8)."""
        if isinstance(data, np.ndarray):
            if data.dtype != np.uint8:
                raise AdapterError(f"uint8[] field: array has dtype {data.dtype}, expected uint8")
            return np.ascontiguousarray(data).reshape(-1)
        return np.frombuffer(data, dtype=np.uint8)

    def float64_array(self, values: Sequence[float] | np.ndarray) -> np.ndarray:
        return np.array(values, dtype=np.float64).reshape(-1)

    def byte(self, value: int) -> int:
        """An int, as rosbags' serializer takes a ``byte``."""
        return int(value)


class RclpyFactory:
    """Builds rclpy message objects; message classes are imported (and kept per factory) on first use."""

    def __init__(self) -> None:
        self._classes: dict[str, type] = {}

    def message_class(self, typename: str) -> type:
        cls = self._classes.get(typename)
        if cls is None:
            package, name = _split(typename)
            try:
                module = importlib.import_module(f"{package}.msg")
                cls = getattr(module, name)
            except (ImportError, AttributeError) as e:
                raise AdapterError(f"message type {typename!r} is not available to rclpy: {e}") from e
            self._classes[typename] = cls
        return cls

    def new(self, typename: str, /, **fields: Any) -> Any:
        return self.message_class(typename)(**fields)

    def uint8_array(self, data: bytes | bytearray | memoryview | np.ndarray) -> array.array:
        """An ``array.array('B')`` copy of ``data`` (rclpy's setter takes it without a per-element check)."""
        out = array.array("B")
        if isinstance(data, np.ndarray):
            if data.dtype != np.uint8:
                raise AdapterError(f"uint8[] field: array has dtype {data.dtype}, expected uint8")
            data = np.ascontiguousarray(data).reshape(-1)
        out.frombytes(memoryview(data).cast("B"))
        return out

    def float64_array(self, values: Sequence[float] | np.ndarray) -> list[float]:
        return [float(v) for v in np.asarray(values, dtype=np.float64).reshape(-1)]

    def byte(self, value: int) -> bytes:
        """A one-byte ``bytes``, as rclpy's setter of a ``byte`` field takes it."""
        return bytes([value])
