"""``BagWriter``: one rosbag2 bag (metadata version 9, storage ``mcap``, serialization ``cdr``), written
under a temporary name and moved into place only when complete.

Layout while writing (``OUT`` = the parent folder, ``NAME`` = the bag folder name)::

    OUT/.NAME.partial-XXXXXXXX/NAME/{metadata.yaml, NAME.mcap}   -> renamed to OUT/NAME on success

so an error, ``KeyboardInterrupt`` or kill leaves at most a hidden ``.NAME.partial-*`` folder, never a
half-written ``OUT/NAME`` (a hard kill cannot clean up, so such leftovers may need deleting by hand). An
existing ``OUT/NAME`` is replaced only with ``overwrite=True`` and only if it is a bag (holds
``metadata.yaml``) or an empty folder.

``NAME.mcap`` is written by the ``mcap`` package's :class:`mcap.writer.Writer` with the records rosbag2 Jazzy's
MCAP plugin writes: profile ``ros2``; a ``ros2msg`` schema per message type (the definition text of the
typestore); a ``cdr`` channel per topic whose metadata holds ``offered_qos_profiles`` (YAML text) and
``topic_type_hash`` (RIHS01); log time = publish time, sequence 0; a ``rosbag2`` metadata record naming
``ROS_DISTRO``. Chunks are uncompressed, of up to 1 MiB, each with its CRC (which Jazzy's plugin leaves out by
default), followed by their message indexes; no data-section CRC (DataEnd holds 0, as in Jazzy's files); the
summary holds statistics and the chunk and metadata indexes (and its own CRC, in the footer). The file is
written through :class:`~stmot_ros.bags.write_behind.WriteBehindFile`.
The header names the writing library (``mcap-python/<version>``).

``metadata.yaml`` is written with PyYAML in the key order of rosbag2 Jazzy's (version 9: QoS profiles as a
YAML list with string enum names, ``type_description_hash`` = the RIHS01 hash, ``custom_data``,
``ros_distro``). ``ros_distro`` is ``jazzy``: the message definitions and hashes embedded are ROS 2 Jazzy's.
Nothing in either file depends on the clock: the same writes, with the same library versions, give the same
bytes.

**Crash safety** (``flush_interval`` / ``flush_messages``, as the recorder uses them): the open chunk is closed
and written to the file (:meth:`mcap.writer.Writer.flush`) once its oldest message is ``flush_interval``
seconds old or it holds ``flush_messages`` messages, checked on every write and by :meth:`BagWriter.poll`
(which a caller's timer runs when messages stop coming). ``metadata.yaml`` is then (re)written in the hidden
folder, marked incomplete (``custom_data`` ``stmot.complete: "false"``) with the counts of the messages on disk.
A process killed with SIGKILL so leaves a hidden folder whose ``.mcap`` holds every chunk flushed so far (CRC
checked, no summary, no footer) and whose metadata says the recording did not finish; ``stmot reindex``
(:mod:`stmot_ros.bags.reindex`) turns it into a valid bag. Without these options (conversion) chunks close at
1 MiB only and the bytes are as described above.
"""
from __future__ import annotations

import os
import secrets
import shutil
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import IO, TYPE_CHECKING, Any, Union

import yaml
from mcap.writer import CompressionType, Writer
from rosbags.interfaces import Qos

from stmot_ros.bags.errors import BagError
from stmot_ros.bags.write_behind import WriteBehindFile
from stmot_ros.textfile import write_text_atomic

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

__all__ = ["BagWriter", "Topic", "bag_metadata", "is_bag", "qos_yaml", "stale_partials", "stale_warning",
           "write_metadata_yaml"]

CHUNK_BYTES = 1 << 20  # a chunk is closed once it holds more than this (rosbags' and mcap-python's default)

Buffer = Union[bytes, bytearray, memoryview]
Data = Union[Buffer, Sequence[Buffer]]

_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml's emitter when PyYAML was built with it


def _yaml(doc: Any) -> str:
    """Block YAML, keys in their order, strings that could read as something else quoted, no line folding."""
    return yaml.dump(doc, Dumper=_Dumper, sort_keys=False, default_flow_style=False, allow_unicode=True,
                     width=1 << 20)


def _open_output(path: Path) -> IO[bytes]:
    """The new MCAP file, buffered (the mcap writer issues many small writes between the chunks) and written
    by a background thread (:mod:`stmot_ros.bags.write_behind`)."""
    return WriteBehindFile(path.open("xb"))  # type: ignore[return-value]


def mcap_writer(stream: IO[bytes]) -> Writer:
    """The ``mcap`` writer of every bag: uncompressed chunks of about :data:`CHUNK_BYTES`, each with the CRC of
    its records, and no data-section CRC (the default of the ``mcap`` package and of the mcap C++ library's
    ``McapWriterOptions``; rosbag2 Jazzy's plugin writes neither CRC by default). Every message is inside a
    CRC-checked chunk, the summary has its own CRC, and :func:`stmot_ros.bags.integrity.scan` checks the bytes
    between the chunks against what they describe; a data-section CRC would be a second pass over every byte
    (11–19 % of a 1080p conversion, docs/performance.md)."""
    return Writer(stream, chunk_size=CHUNK_BYTES, compression=CompressionType.NONE, enable_crcs=True,
                  enable_data_crcs=False)


def is_bag(path: Path) -> bool:
    """True if ``path`` is a rosbag2 bag folder (holds ``metadata.yaml``)."""
    return path.is_dir() and (path / "metadata.yaml").is_file()


def stale_partials(path: Path) -> list[Path]:
    """The hidden ``.NAME.partial-*`` folders beside the bag ``path`` (left by a write that was killed)."""
    try:
        return sorted(p for p in path.parent.glob(f".{path.name}.partial-*") if p.is_dir())
    except OSError:
        return []


def stale_warning(folders: Sequence[Path]) -> str:
    """The one line that reports leftover hidden folders (they are never deleted silently)."""
    return (f"{len(folders)} hidden folder(s) left by an earlier write that did not finish: "
            f"{', '.join(str(f) for f in folders)}; `stmot reindex FOLDER` recovers a killed recording "
            f"from one, or delete them")


def _fsync_path(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def bag_metadata(mcap_name: str, topics: Sequence[Mapping[str, Any]], *, start_ns: int, duration_ns: int,
                 custom_data: Mapping[str, str], ros_distro: str = "jazzy") -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping (rosbag2 Jazzy's fields and key order) of one MCAP file;
    ``topics``: ``{"topic_metadata": {...}, "message_count": n}`` entries as rosbag2 writes them."""
    count = sum(int(t["message_count"]) for t in topics)
    return {
        "version": 9,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration_ns},
        "starting_time": {"nanoseconds_since_epoch": start_ns},
        "message_count": count,
        "topics_with_message_count": [dict(t) for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [mcap_name],
        "files": [{"path": mcap_name, "starting_time": {"nanoseconds_since_epoch": start_ns},
                   "duration": {"nanoseconds": duration_ns}, "message_count": count}],
        "custom_data": dict(custom_data),
        "ros_distro": ros_distro,
    }


def write_metadata_yaml(folder: Path, metadata: Mapping[str, Any]) -> None:
    """Write ``folder/metadata.yaml`` atomically (a temporary file renamed over it; OutputError when it fails)."""
    write_text_atomic(folder / "metadata.yaml", _yaml({"rosbag2_bagfile_information": dict(metadata)}),
                      "metadata")


def qos_yaml(profiles: Sequence[Qos]) -> list[dict[str, Any]]:
    """Offered QoS profiles as rosbag2 Jazzy (metadata version 9) writes them: enum names in lower case."""
    def dur(t: Any) -> dict[str, int]:
        return {"sec": int(t.sec), "nsec": int(t.nsec)}

    return [{"history": q.history.name.lower(), "depth": int(q.depth), "reliability": q.reliability.name.lower(),
             "durability": q.durability.name.lower(), "deadline": dur(q.deadline), "lifespan": dur(q.lifespan),
             "liveliness": q.liveliness.name.lower(), "liveliness_lease_duration": dur(q.liveliness_lease_duration),
             "avoid_ros_namespace_conventions": bool(q.avoid_ros_namespace_conventions)} for q in profiles]


@dataclass(frozen=True)
class Topic:
    """A topic of one bag, as :meth:`BagWriter.add_topic` returns it: ``id`` is its MCAP channel id,
    ``digest`` the RIHS01 hash of ``msgtype``."""

    id: int
    topic: str
    msgtype: str
    digest: str
    owner: BagWriter = field(repr=False, compare=False)


class BagWriter:
    """Context manager writing the bag folder ``path`` atomically (see the module docstring).

    ``store`` is the typestore whose definitions are embedded (default: ROS 2 Jazzy + vision_msgs).
    ``fsync=True`` also flushes the files to disk before the rename (durable against power loss; slower).
    ``flush_interval`` (s) / ``flush_messages`` make it crash-safe (see the module doc). ``keep_on_failure``:
    when the finished bag cannot be moved into place, keep it in the hidden folder (the error names it)
    instead of deleting it. Use :meth:`add_topic`, then :meth:`write` (serialized CDR) or :meth:`write_message`
    (a rosbags message); :meth:`open` / :meth:`close` / :meth:`abort` do what the ``with`` block does.
    """

    ROS_DISTRO = "jazzy"

    def __init__(self, path: Path | str, *, overwrite: bool = False, store: Typestore | None = None,
                 fsync: bool = False, flush_interval: float | None = None, flush_messages: int | None = None,
                 keep_on_failure: bool = False, on_warning: Callable[[str], None] | None = None) -> None:
        if store is None:
            from msg_adapters.typestore import typestore
            store = typestore()
        self.path = Path(path)
        self.store = store
        self.overwrite = overwrite
        self.fsync = fsync
        if flush_interval is not None and not flush_interval > 0:
            raise BagError(f"{self.path}: flush interval {flush_interval!r} s must be positive")
        if flush_messages is not None and flush_messages < 1:
            raise BagError(f"{self.path}: flush_messages {flush_messages!r} must be >= 1")
        self.flush_interval = flush_interval
        self.flush_messages = flush_messages
        self.keep_on_failure = keep_on_failure
        self.on_warning = on_warning
        self.stale: list[Path] = []  # hidden folders of earlier, unfinished writes found when opening
        self.flushes = 0
        self._pending = 0                    # messages written since the last flush
        self._pending_since = 0.0            # time.monotonic() of the first of them
        self._flushed: tuple[dict[int, int], int, int] = ({}, 2**63 - 1, 0)  # counts, t_min, t_max on disk
        self.messages = 0
        self.payload_bytes = 0
        self._tmp: Path | None = None
        self._file: IO[bytes] | None = None
        self._mcap: Writer | None = None
        self._topics: list[Topic] = []
        self._schemas: dict[str, tuple[int, str]] = {}  # message type -> (MCAP schema id, RIHS01 hash)
        self._qos: dict[int, list[dict[str, Any]]] = {}
        self._qos_text: dict[tuple[Qos, ...], str] = {}  # offered profiles -> their YAML (channel metadata)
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

    @property
    def crash_safe(self) -> bool:
        return self.flush_interval is not None or self.flush_messages is not None

    @property
    def partial_folder(self) -> Path | None:
        """The hidden folder holding the bag while it is written (None when not open)."""
        return self._work if self._tmp is not None else None

    def __enter__(self) -> BagWriter:
        return self.open()

    def open(self) -> BagWriter:
        """Create the hidden folder and start the MCAP file (see the class doc). Hidden folders that earlier,
        killed writes left are listed in :attr:`stale` and reported to ``on_warning``."""
        self.check_target()
        self.stale = stale_partials(self.path)
        if self.stale and self.on_warning is not None:
            self.on_warning(stale_warning(self.stale))
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._tmp = Path(tempfile.mkdtemp(prefix=f".{self.path.name}.partial-", dir=self.path.parent))
            self._work.mkdir()
            self._file = _open_output(self._work / f"{self.path.name}.mcap")
            self._mcap = mcap_writer(self._file)
            self._mcap.start(profile="ros2")
            if self.crash_safe:
                self._file.flush()
                self._write_live_metadata()
        except OSError as e:
            self._abort()
            raise BagError(f"{self.path}: cannot create bag: {e}") from e
        except BaseException:
            self._abort()
            raise
        return self

    def _live(self) -> Writer:
        if self._mcap is None:
            raise BagError(f"{self.path}: bag is not open for writing")
        return self._mcap

    def add_topic(self, topic: str, msgtype: str, qos: Qos | Sequence[Qos]) -> Topic:
        """Register ``topic`` of ``msgtype`` (definition and RIHS01 hash from the typestore) with offered QoS."""
        mcap = self._live()
        if any(t.topic == topic for t in self._topics):
            raise BagError(f"{self.path}: topic {topic} added twice")
        profiles = [qos] if isinstance(qos, Qos) else list(qos)
        qos_doc = qos_yaml(profiles)
        try:
            if msgtype not in self._schemas:
                try:
                    msgdef, _ = self.store.generate_msgdef(msgtype, ros_version=2)
                    digest = self.store.hash_rihs01(msgtype)
                except Exception as e:  # rosbags raises KeyError / TypesysError for unknown types
                    raise BagError(f"{self.path}: cannot add topic {topic}: unknown message type {msgtype!r} "
                                   f"({e})") from e
                self._schemas[msgtype] = mcap.register_schema(msgtype, "ros2msg", msgdef.encode()), digest
            schema, digest = self._schemas[msgtype]
            text = self._qos_text.get(tuple(profiles))
            if text is None:
                text = self._qos_text[tuple(profiles)] = _yaml(qos_doc).rstrip("\n")
            cid = mcap.register_channel(topic, "cdr", schema, {"offered_qos_profiles": text, "topic_type_hash": digest})
        except OSError as e:
            raise BagError(f"{self.path}: cannot write: {e}") from e
        handle = Topic(cid, topic, msgtype, digest, self)
        self._topics.append(handle)
        self._qos[cid] = qos_doc
        self._counts[cid] = 0
        if self.crash_safe:
            self._live_metadata_or_error()
        return handle

    def write(self, topic: Topic, stamp_ns: int, data: Data) -> None:
        """Write one serialized message at log time ``stamp_ns``: its CDR bytes, or a sequence of buffers whose
        concatenation they are (as :mod:`msg_adapters.cdr` returns image messages)."""
        self.write_many(stamp_ns, ((topic, data),))

    def write_many(self, stamp_ns: int, items: Sequence[tuple[Topic, Data]]) -> None:
        """Write several messages that share log time ``stamp_ns`` (same rules as :meth:`write`)."""
        mcap = self._live()
        for topic, _ in items:
            if topic.owner is not self:
                raise BagError(f"{self.path}: topic {topic.topic} was not added to this bag")
        try:
            for topic, data in items:
                if not isinstance(data, (bytes, bytearray, memoryview)):
                    data = b"".join(data)
                mcap.add_message(topic.id, stamp_ns, data, stamp_ns)
                self.payload_bytes += memoryview(data).nbytes
                self._counts[topic.id] += 1
        except OSError as e:
            raise BagError(f"{self.path}: cannot write: {e}") from e
        self.messages += len(items)
        if stamp_ns < self._t_min:
            self._t_min = stamp_ns
        if stamp_ns > self._t_max:
            self._t_max = stamp_ns
        if self.crash_safe:
            now = time.monotonic()
            if self._pending == 0:
                self._pending_since = now
            self._pending += len(items)
            if (self.flush_messages is not None and self._pending >= self.flush_messages) or \
                    (self.flush_interval is not None and now - self._pending_since >= self.flush_interval):
                self.flush()

    def poll(self) -> bool:
        """Flush if the oldest message not yet on disk is ``flush_interval`` s old; True if it flushed."""
        if self._mcap is None or not self._pending or self.flush_interval is None \
                or time.monotonic() - self._pending_since < self.flush_interval:
            return False
        self.flush()
        return True

    def flush(self) -> None:
        """Close the open chunk, write it to the file and refresh the hidden folder's ``metadata.yaml``."""
        mcap = self._live()
        try:
            mcap.flush()
            if self.fsync and self._file is not None:
                os.fsync(self._file.fileno())
        except OSError as e:
            raise BagError(f"{self.path}: cannot write: {e}") from e
        self._pending = 0
        self.flushes += 1
        self._flushed = (dict(self._counts), self._t_min, self._t_max)
        self._live_metadata_or_error()

    def _live_metadata_or_error(self) -> None:
        try:
            self._write_live_metadata()
        except OSError as e:
            raise BagError(f"{self.path}: cannot write: {e}") from e

    def _write_live_metadata(self) -> None:
        """metadata.yaml of what is on disk so far, marked incomplete (read by ``stmot reindex``)."""
        counts, t_min, t_max = self._flushed
        custom = {**self._custom, "stmot.complete": "false",
                  "stmot.incomplete_reason": "the recording did not finish (the process was killed?)"}
        write_metadata_yaml(self._work, self._metadata(counts, t_min, t_max, custom))

    def write_message(self, topic: Topic, stamp_ns: int, msg: Any) -> None:
        """Serialize a rosbags message of the topic's type and write it."""
        self.write(topic, stamp_ns, self.store.serialize_cdr(msg, topic.msgtype))

    def set_custom_data(self, values: Mapping[str, str]) -> None:
        """Strings stored in metadata.yaml ``custom_data``."""
        for k, v in values.items():
            if not isinstance(v, str):
                raise BagError(f"custom_data[{k!r}] = {v!r}: values must be strings")
            self._custom[str(k)] = v
        if self.crash_safe and self._mcap is not None:
            self._live_metadata_or_error()

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return {t.topic: self._counts[t.id] for t in self._topics}

    def metadata(self) -> dict[str, Any]:
        """The ``rosbag2_bagfile_information`` mapping as it stands (rosbag2 Jazzy's fields and key order)."""
        return self._metadata(self._counts, self._t_min, self._t_max, self._custom)

    def _metadata(self, counts: Mapping[int, int], t_min: int, t_max: int,
                  custom: Mapping[str, str]) -> dict[str, Any]:
        any_msg = any(counts.values())
        topics = [{"topic_metadata": {"name": t.topic, "type": t.msgtype, "serialization_format": "cdr",
                                      "offered_qos_profiles": self._qos[t.id], "type_description_hash": t.digest},
                   "message_count": counts.get(t.id, 0)} for t in self._topics]
        return bag_metadata(f"{self.path.name}.mcap", topics, start_ns=t_min if any_msg else 0,
                            duration_ns=t_max - t_min if any_msg else 0, custom_data=custom,
                            ros_distro=self.ROS_DISTRO)

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is not None:
            self._abort()
            return
        self.close()

    def abort(self) -> None:
        """Stop writing and delete the hidden folder (nothing is published)."""
        self._abort()

    def close(self) -> None:
        """Finish the MCAP file (summary, footer), write ``metadata.yaml`` and move the bag into place."""
        finished = False
        try:
            mcap, out = self._live(), self._file
            assert out is not None
            mcap.add_metadata("rosbag2", {"ROS_DISTRO": self.ROS_DISTRO})
            mcap.finish()
            self._mcap, self._file = None, None
            out.close()
            (self._work / "metadata.yaml").write_text(_yaml({"rosbag2_bagfile_information": self.metadata()}),
                                                      encoding="utf-8")
            finished = True
            self._publish()
        except BaseException as e:
            if self.keep_on_failure and self._tmp is not None:
                kept = self._work
                self._release()
                self._tmp = None
                what = ("the finished bag is kept at" if finished else
                        "what was flushed is kept at (`stmot reindex` recovers it)")
                if isinstance(e, (OSError, BagError)):
                    raise BagError(f"{self.path}: cannot finish bag: {e}; {what} {kept}") from e
                raise
            self._abort()
            if isinstance(e, OSError):
                raise BagError(f"{self.path}: cannot finish bag: {e}") from e
            raise

    def _release(self) -> None:
        out, self._file, self._mcap = self._file, None, None
        if out is not None:
            try:
                out.close()
            except OSError:  # the original error matters, not this one
                pass

    def _abort(self) -> None:
        self._release()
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
