"""``BagWriter``: one rosbag2 bag (metadata version 9, storage ``mcap``, serialization ``cdr``), written
under a temporary name and moved into place only when complete.

Layout while writing (``OUT`` = the parent folder, ``NAME`` = the bag folder name)::

    OUT/.NAME.partial-XXXXXXXX/NAME/{metadata.yaml, NAME.mcap}   -> renamed to OUT/NAME on success

so an error, ``KeyboardInterrupt`` or kill leaves at most a hidden ``.NAME.partial-*`` folder, never a
half-written ``OUT/NAME`` (a hard kill cannot clean up, so such leftovers may need deleting by hand). An
existing ``OUT/NAME`` is replaced only with ``overwrite=True`` and only if it is a bag (holds
``metadata.yaml``) or an empty folder.

The rosbag2 layer (connections, counts, ``metadata.yaml``) is written here, in the key order and layout of
rosbag2 Jazzy's ``metadata.yaml`` (version 9: QoS profiles as a YAML list with string enum names,
``type_description_hash`` = the RIHS01 hash, ``custom_data``, ``ros_distro``) by a small block-YAML emitter:
rosbags' own ``Writer`` spends ~90 ms per bag in ruamel.yaml (PyYAML ~2 ms), more than a plain copy of a
short sequence takes. ``ros_distro`` is ``jazzy``: the message definitions and hashes embedded are ROS 2 Jazzy's (the MCAP header
names the writing library, ``rosbags-<version>``).

The MCAP file is written by :mod:`stmot_ros.bags.mcap_storage` (rosbags' MCAP storage with copy-free chunks;
image files go in with ``sendfile``).
"""
from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    MessageDefinition,
    MessageDefinitionFormat,
    Qos,
)
from rosbags.rosbag2.enums import CompressionMode
from rosbags.typesys.store import Typestore

from stmot_ros.bags.errors import BagError
from stmot_ros.bags.mcap_storage import Buffers, FileSlice, _McapStorage

__all__ = ["BagWriter", "FileSlice", "is_bag", "qos_yaml"]


def is_bag(path: Path) -> bool:
    """True if ``path`` is a rosbag2 bag folder (holds ``metadata.yaml``)."""
    return path.is_dir() and (path / "metadata.yaml").is_file()


def _fsync_path(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def qos_yaml(profiles: Sequence[Qos]) -> list[dict[str, Any]]:
    """Offered QoS profiles as rosbag2 Jazzy (metadata version 9) writes them: enum names in lower case."""
    def dur(t: Any) -> dict[str, int]:
        return {"sec": int(t.sec), "nsec": int(t.nsec)}

    return [{"history": q.history.name.lower(), "depth": int(q.depth), "reliability": q.reliability.name.lower(),
             "durability": q.durability.name.lower(), "deadline": dur(q.deadline), "lifespan": dur(q.lifespan),
             "liveliness": q.liveliness.name.lower(), "liveliness_lease_duration": dur(q.liveliness_lease_duration),
             "avoid_ros_namespace_conventions": bool(q.avoid_ros_namespace_conventions)} for q in profiles]


_PLAIN = re.compile(r"[A-Za-z_/][A-Za-z0-9_./-]*")
_RESERVED = {"true", "false", "yes", "no", "on", "off", "null", "y", "n"}


def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    s = str(v)
    return s if _PLAIN.fullmatch(s) and s.lower() not in _RESERVED else json.dumps(s)


def _leaf(x: Any) -> str:
    return ("{}" if isinstance(x, dict) else "[]") if isinstance(x, (dict, list)) else _scalar(x)


def _emit(v: Any, indent: int, out: list[str]) -> None:
    """Block YAML in yaml-cpp's layout (what rosbag2 writes): sequences indented under their key."""
    pad = " " * indent
    if isinstance(v, dict):
        for k, x in v.items():
            if isinstance(x, (dict, list)) and x:
                out.append(f"{pad}{_scalar(k)}:\n")
                _emit(x, indent + 2, out)
            else:
                out.append(f"{pad}{_scalar(k)}: {_leaf(x)}\n")
    else:
        for x in v:
            if isinstance(x, (dict, list)) and x:
                sub: list[str] = []
                _emit(x, indent + 2, sub)
                out.append(f"{pad}- {sub[0][indent + 2:]}")
                out.extend(sub[1:])
            else:
                out.append(f"{pad}- {_leaf(x)}\n")


def _dump(doc: Any, indent: int = 0) -> str:
    """``doc`` (dicts, lists, str, int, bool) as block YAML; strings that could read as something else are
    double-quoted (JSON escapes are YAML escapes). ``yaml.safe_load`` gives ``doc`` back (tested)."""
    out: list[str] = []
    _emit(doc, indent, out)
    return "".join(out)


def _definition(store: Typestore, msgtype: str) -> tuple[str, str]:
    """(message definition text, RIHS01 hash) of ``msgtype``, computed once per store and type."""
    key = (id(store), msgtype)
    hit = _DEFINITIONS.get(key)
    if hit is None or hit[0] is not store:
        msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
        hit = _DEFINITIONS[key] = (store, msgdef, store.hash_rihs01(msgtype))
    return hit[1], hit[2]


_DEFINITIONS: dict[tuple[int, str], tuple[Typestore, str, str]] = {}


class BagWriter:
    """Context manager writing the bag folder ``path`` atomically (see the module docstring).

    ``store`` is the typestore whose definitions are embedded (default: ROS 2 Jazzy + vision_msgs).
    ``fsync=True`` also flushes the files to disk before the rename (durable against power loss; slower).
    Use :meth:`add_topic`, then :meth:`write` (serialized CDR) or :meth:`write_message` (a rosbags message).
    """

    ROS_DISTRO = "jazzy"

    def __init__(self, path: Path | str, *, overwrite: bool = False, store: Typestore | None = None,
                 fsync: bool = False) -> None:
        if store is None:
            from msg_adapters.typestore import typestore
            store = typestore()
        self.path = Path(path)
        self.store = store
        self.overwrite = overwrite
        self.fsync = fsync
        self.messages = 0
        self.payload_bytes = 0
        self._tmp: Path | None = None
        self._storage: _McapStorage | None = None
        self._conns: list[Connection] = []
        self._qos: dict[int, list[dict[str, Any]]] = {}
        self._qos_text: dict[tuple[Qos, ...], str] = {}
        self._counts: dict[int, int] = {}
        self._custom: dict[str, str] = {}
        self._t_min = 2**63 - 1
        self._t_max = 0

    def check_target(self) -> None:
        """BagError if the target exists and may not (or cannot) be replaced."""
        p = self.path
        if p.exists() or p.is_symlink():
            if not self.overwrite:
                raise BagError(f"{p}: output bag exists (use --overwrite to replace it)")
            if not (is_bag(p) or (p.is_dir() and not p.is_symlink() and not any(p.iterdir()))):
                raise BagError(f"{p}: exists and is not a rosbag2 bag (no metadata.yaml); not replacing it")

    @property
    def _work(self) -> Path:
        assert self._tmp is not None
        return self._tmp / self.path.name

    def __enter__(self) -> BagWriter:
        self.check_target()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._tmp = Path(tempfile.mkdtemp(prefix=f".{self.path.name}.partial-", dir=self.path.parent))
            self._work.mkdir()
            self._storage = _McapStorage(self._work, CompressionMode.NONE)
        except OSError as e:
            self._abort()
            raise BagError(f"{self.path}: cannot create bag: {e}") from e
        except BaseException:
            self._abort()
            raise
        return self

    def _live(self) -> _McapStorage:
        if self._storage is None:
            raise BagError(f"{self.path}: bag is not open for writing")
        return self._storage

    def add_topic(self, topic: str, msgtype: str, qos: Qos | Sequence[Qos]) -> Connection:
        """Register ``topic`` of ``msgtype`` (definition and RIHS01 hash from the typestore) with offered QoS."""
        storage = self._live()
        if any(c.topic == topic for c in self._conns):
            raise BagError(f"{self.path}: topic {topic} added twice")
        profiles = [qos] if isinstance(qos, Qos) else list(qos)
        try:
            msgdef, digest = _definition(self.store, msgtype)
        except Exception as e:  # rosbags raises KeyError / TypesysError for unknown types
            raise BagError(f"{self.path}: cannot add topic {topic}: unknown message type {msgtype!r} ({e})") from e
        conn = Connection(id=len(self._conns) + 1, topic=topic, msgtype=msgtype,
                          msgdef=MessageDefinition(MessageDefinitionFormat.MSG, msgdef), digest=digest, msgcount=0,
                          ext=ConnectionExtRosbag2(serialization_format="cdr", offered_qos_profiles=profiles),
                          owner=self)
        if all(c.msgtype != msgtype for c in self._conns):
            storage.add_msgtype(conn)
        self._qos[conn.id] = qos_yaml(profiles)
        key = tuple(profiles)
        if key not in self._qos_text:
            self._qos_text[key] = _dump(self._qos[conn.id]).strip()
        storage.add_connection(conn, self._qos_text[key])
        self._conns.append(conn)
        self._counts[conn.id] = 0
        return conn

    def write(self, conn: Connection, stamp_ns: int, data: Buffers) -> None:
        """Write one serialized message at log time ``stamp_ns``; ``data`` is the CDR bytes or a list of
        parts whose concatenation they are (bytes-like or :class:`FileSlice`). Buffers are referenced until
        written: do not modify them. The bag owns the descriptor of a FileSlice from this call on."""
        self.write_many(stamp_ns, ((conn, data),))

    def write_many(self, stamp_ns: int, items: Sequence[tuple[Connection, Buffers]]) -> None:
        """Write several messages that share log time ``stamp_ns`` (same rules as :meth:`write`)."""
        storage = self._live()
        for conn, _ in items:
            if conn.owner is not self:
                raise BagError(f"{self.path}: topic {conn.topic} was not added to this bag")
        try:
            self.payload_bytes += storage.write_many(stamp_ns, items)
        except OSError as e:
            raise BagError(f"{self.path}: cannot write: {e}") from e
        for conn, _ in items:
            self._counts[conn.id] += 1
        self.messages += len(items)
        if stamp_ns < self._t_min:
            self._t_min = stamp_ns
        if stamp_ns > self._t_max:
            self._t_max = stamp_ns

    def write_message(self, conn: Connection, stamp_ns: int, msg: Any) -> None:
        """Serialize a rosbags message of the topic's type and write it."""
        self.write(conn, stamp_ns, self.store.serialize_cdr(msg, conn.msgtype))

    def set_custom_data(self, values: Mapping[str, str]) -> None:
        """Strings stored in metadata.yaml ``custom_data``."""
        for k, v in values.items():
            if not isinstance(v, str):
                raise BagError(f"custom_data[{k!r}] = {v!r}: values must be strings")
            self._custom[str(k)] = v

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return {c.topic: self._counts[c.id] for c in self._conns}

    def metadata(self) -> dict[str, Any]:
        """The ``rosbag2_bagfile_information`` mapping as it stands (rosbag2 Jazzy's fields and key order)."""
        start = self._t_min if self.messages else 0
        duration = self._t_max - self._t_min if self.messages else 0
        name = f"{self.path.name}.mcap"
        return {
            "version": 9,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self.messages,
            "topics_with_message_count": [
                {"topic_metadata": {"name": c.topic, "type": c.msgtype, "serialization_format": "cdr",
                                    "offered_qos_profiles": self._qos[c.id], "type_description_hash": c.digest},
                 "message_count": self._counts[c.id]} for c in self._conns],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [name],
            "files": [{"path": name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": self.messages}],
            "custom_data": dict(self._custom),
            "ros_distro": self.ROS_DISTRO,
        }

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is not None:
            self._abort()
            return
        try:
            body = _dump(self.metadata(), indent=2)  # the file nests it under rosbag2_bagfile_information
            self._live().close(9, "".join(line[2:] for line in body.splitlines(keepends=True)).strip())
            self._storage = None
            (self._work / "metadata.yaml").write_text("rosbag2_bagfile_information:\n" + body, encoding="utf-8")
            self._publish()
        except BaseException as e:
            self._abort()
            if isinstance(e, OSError):
                raise BagError(f"{self.path}: cannot finish bag: {e}") from e
            raise

    def _abort(self) -> None:
        storage, self._storage = self._storage, None
        if storage is not None:
            try:
                storage.abort()
            except Exception:  # noqa: BLE001 - the original error matters, not this one
                pass
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None

    def _publish(self) -> None:
        done = self._work
        if self.fsync:
            for f in done.iterdir():
                _fsync_path(f)
            _fsync_path(done)
        self.check_target()
        if self.path.exists() or self.path.is_symlink():
            old = self.path.parent / f".{self.path.name}.old-{secrets.token_hex(4)}"
            os.rename(self.path, old)
            try:
                os.rename(done, self.path)
            except BaseException:
                os.rename(old, self.path)
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(done, self.path)
        if self.fsync:
            _fsync_path(self.path.parent)
        assert self._tmp is not None
        self._tmp.rmdir()
        self._tmp = None
