"""``stmot reindex BAG``: what ``ros2 bag reindex`` does, for an MCAP bag cut off mid-write (a recorder killed
with SIGKILL, a full disk, a copy that stopped) or damaged.

The whole, CRC-checked chunks of the ``.mcap`` file are read (:func:`stmot_ros.bags.integrity.scan`; a chunk
whose CRC fails is passed over when the records around it are intact) and copied, schemas, channels, messages
and metadata records as they were, into a new MCAP file with the ``mcap`` package's writer (chunk CRCs,
message indexes, summary, footer), which replaces the old one; ``metadata.yaml`` is rebuilt from it (topic
types from the schemas, QoS and type hashes from the channel metadata, as rosbag2 Jazzy writes them; the old
``metadata.yaml``'s ``custom_data`` is kept when it can be read). A bag whose file was cut off or damaged is
marked incomplete: ``custom_data`` ``stmot.complete: "false"`` and ``stmot.incomplete_reason`` saying where it
was cut, since what came after is unknown.

``BAG`` may be a bag folder (with or without ``metadata.yaml``), its ``.mcap`` file, or the hidden folder
``.NAME.partial-XXXXXXXX`` that a killed ``stmot replay --record`` (or conversion) leaves: the recovered bag
is then moved out of it to ``NAME`` beside it (unless that exists: give ``-o``). ``out`` writes the recovered
bag to a new folder instead and leaves the source untouched. A folder with several ``.mcap`` files (a split
bag) is not handled.
"""
from __future__ import annotations

import os
import secrets
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.records import Channel, Message, Schema
from mcap.writer import LIBRARY_IDENTIFIER, Writer

from stmot_ros.bags.errors import BagError
from stmot_ros.bags.integrity import Scan, read_header, scan
from stmot_ros.bags.writer import bag_metadata, mcap_writer, write_metadata_yaml

__all__ = ["ReindexResult", "reindex"]


@dataclass
class ReindexResult:
    """What :func:`reindex` recovered: the bag written, messages per topic, the bytes of the source file and
    those dropped (a cut-off tail, skipped chunks), and the damage found (None: the file was whole)."""

    bag: Path
    source: Path
    counts: dict[str, int]
    size_bytes: int
    dropped_bytes: int
    damage: str | None
    skipped_chunks: int = 0
    lost_topics: list[str] = field(default_factory=list)  # in the old metadata.yaml, no message recovered
    complete: bool = True
    original: Path | None = None  # where the damaged source was kept (None: replaced or removed)

    @property
    def messages(self) -> int:
        return sum(self.counts.values())

    def lines(self) -> list[str]:
        head = (f"recovered {self.messages} messages into {self.bag}" + ("" if self.damage is None else
                f" ({self.dropped_bytes} of {self.size_bytes} bytes dropped: {self.damage})"))
        out = [head]
        out += [f"  {topic}: {n}" for topic, n in sorted(self.counts.items())]
        out += [f"  {topic}: 0 (no message recovered; left out)" for topic in self.lost_topics]
        if self.skipped_chunks:
            out.append(f"  {self.skipped_chunks} damaged chunk(s) or message index(es) skipped")
        if not self.complete:
            out.append("  marked incomplete (custom_data stmot.complete: \"false\")")
        if self.original is not None:
            out.append(f"  the damaged original is kept at {self.original}")
        return out


def _old_metadata(folder: Path) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` of ``folder/metadata.yaml``, or {} when absent or unreadable."""
    try:
        doc = yaml.safe_load((folder / "metadata.yaml").read_text(encoding="utf-8"))
        meta = doc["rosbag2_bagfile_information"]
        return meta if isinstance(meta, dict) else {}
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError):
        return {}


def _source(bag: Path, out: Path | None) -> tuple[Path, Path, Path | None]:
    """(the .mcap file, the folder to write the recovered bag to, the hidden folder to remove afterwards)."""
    if not bag.exists():
        raise BagError(f"{bag}: not found")
    hidden = None
    if bag.is_dir() and bag.name.startswith(".") and ".partial-" in bag.name:
        name = bag.name[1:].rsplit(".partial-", 1)[0]
        inner = bag / name
        if not inner.is_dir():
            raise BagError(f"{bag}: a hidden partial folder without the bag folder {name}/ inside")
        hidden, folder = bag, inner
        target = out or bag.parent / name
        if out is None and target.exists():
            raise BagError(f"{bag}: the recovered bag would go to {target}, which exists; give -o OUT")
    elif bag.is_dir():
        folder, target = bag, out or bag
    elif bag.suffix == ".mcap":
        folder, target = bag.parent, out or bag.parent
        mcaps = [bag]
    else:
        raise BagError(f"{bag}: not an MCAP bag folder, .mcap file or hidden .NAME.partial-* folder")
    if bag.is_dir():
        mcaps = sorted(folder.glob("*.mcap"))
        if not mcaps:
            raise BagError(f"{folder}: no .mcap file to reindex")
    if len(mcaps) > 1:
        raise BagError(f"{folder}: {len(mcaps)} .mcap files (a split bag); reindex handles one")
    if out is not None and out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise BagError(f"{out}: exists and is not an empty folder")
    return mcaps[0], target, hidden


class _Copy:
    """Copies the records :func:`scan` hands over into a new MCAP writer."""

    def __init__(self, writer: Writer) -> None:
        self.writer = writer
        self.schemas: dict[int, int] = {}
        self.channels: dict[int, int] = {}
        self.channel_records: dict[str, Channel] = {}
        self.schema_records: dict[int, Schema] = {}
        self.counts: dict[str, int] = {}
        self.t_min, self.t_max = 2**63 - 1, 0

    def __call__(self, schema: Schema | None, channel: Channel, msg: Message) -> None:
        cid = self.channels.get(channel.id)
        if cid is None:
            sid = 0
            if schema is not None:
                sid = self.schemas.get(schema.id) or 0
                if not sid:
                    sid = self.schemas[schema.id] = self.writer.register_schema(schema.name, schema.encoding,
                                                                               schema.data)
                self.schema_records[channel.id] = schema
            cid = self.channels[channel.id] = self.writer.register_channel(
                channel.topic, channel.message_encoding, sid, dict(channel.metadata))
            self.channel_records.setdefault(channel.topic, channel)
        self.writer.add_message(cid, msg.log_time, msg.data, msg.publish_time, msg.sequence)
        self.counts[channel.topic] = self.counts.get(channel.topic, 0) + 1
        self.t_min, self.t_max = min(self.t_min, msg.log_time), max(self.t_max, msg.log_time)


def _topics(copy: _Copy, old: dict[str, Any]) -> list[dict[str, Any]]:
    """metadata.yaml topic entries of the recovered channels (the old entry's QoS and hash when the channel's
    metadata lacks them)."""
    before = {}
    for t in old.get("topics_with_message_count") or []:
        try:
            before[t["topic_metadata"]["name"]] = t["topic_metadata"]
        except (KeyError, TypeError):
            continue
    out = []
    for topic, channel in copy.channel_records.items():
        prev = before.get(topic, {})
        schema = copy.schema_records.get(channel.id)
        try:
            qos = yaml.safe_load(channel.metadata.get("offered_qos_profiles", "")) or []
        except yaml.YAMLError:
            qos = []
        out.append({"topic_metadata": {
            "name": topic,
            "type": schema.name if schema is not None else str(prev.get("type", "")),
            "serialization_format": channel.message_encoding or str(prev.get("serialization_format", "cdr")),
            "offered_qos_profiles": qos or prev.get("offered_qos_profiles") or [],
            "type_description_hash": channel.metadata.get("topic_type_hash") or str(prev.get("type_description_hash", "")),
        }, "message_count": copy.counts.get(topic, 0)})
    return out


def reindex(bag: Path | str, out: Path | str | None = None) -> ReindexResult:
    """Recover the bag ``bag`` (see the module doc) in place, or into the new folder ``out``."""
    bag = Path(bag)
    mcap_file, target, hidden = _source(bag, Path(out) if out is not None else None)
    folder = mcap_file.parent
    in_place = target == folder
    mcap_name = mcap_file.name if in_place else f"{target.name}.mcap"
    old = _old_metadata(folder)
    work = target.parent / f".{target.name}.reindex-{secrets.token_hex(4)}"
    try:
        work.mkdir(parents=True)
        new_file = work / mcap_name
        with new_file.open("xb") as f:
            writer = mcap_writer(f)
            copy = _Copy(writer)
            header = read_header(mcap_file)
            writer.start(profile=header.profile if header else "ros2",
                         library=header.library if header else LIBRARY_IDENTIFIER)
            found: Scan = scan(mcap_file, copy, keep_going=True)
            names = {m.name for m in found.metadata}
            for m in found.metadata:
                writer.add_metadata(m.name, dict(m.metadata))
            if "rosbag2" not in names:
                writer.add_metadata("rosbag2", {"ROS_DISTRO": str(old.get("ros_distro") or "jazzy")})
            writer.finish()
    except OSError as e:
        shutil.rmtree(work, ignore_errors=True)
        raise BagError(f"{target}: cannot write the recovered bag: {e}") from None
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    custom = {str(k): str(v) for k, v in (old.get("custom_data") or {}).items()}
    damage = None if found.damage is None else found.damage.reason + f" at byte offset {found.damage.offset}"
    if damage is not None:
        before = custom.get("stmot.incomplete_reason")
        where = f"recovered by stmot reindex from a file cut off or damaged at byte {found.damage.offset}"
        custom["stmot.complete"] = "false"
        custom["stmot.incomplete_reason"] = f"{before}; {where}" if before else where
    topics = _topics(copy, old)
    any_msg = bool(copy.counts)
    meta = bag_metadata(mcap_name, topics, start_ns=copy.t_min if any_msg else 0,
                        duration_ns=copy.t_max - copy.t_min if any_msg else 0, custom_data=custom,
                        ros_distro=str(old.get("ros_distro") or "jazzy"))
    # records skipped in the middle of the file may be worth another tool's try: the source is not deleted then
    keep = None
    if found.skipped and in_place:
        keep = mcap_file.with_name(f"{mcap_file.name}.orig-{secrets.token_hex(2)}")
    elif found.skipped and hidden is not None and out is None:
        keep = hidden
    try:
        write_metadata_yaml(work, meta)
        _put_in_place(work, target, mcap_name, in_place, keep if in_place else None)
        if hidden is not None and out is None and not found.skipped:
            shutil.rmtree(hidden)
    except OSError as e:
        raise BagError(f"{target}: cannot move the recovered bag into place: {e}; it is at {work}") from None
    lost = [str(t["topic_metadata"]["name"]) for t in old.get("topics_with_message_count") or []
            if isinstance(t, dict) and isinstance(t.get("topic_metadata"), dict)
            and t["topic_metadata"].get("name") not in copy.counts]
    dropped = 0 if found.damage is None else found.skipped_bytes + (0 if found.footer else found.size - found.data_end)
    return ReindexResult(target, mcap_file, dict(copy.counts), found.size, dropped, damage,
                         len(found.skipped), lost, custom.get("stmot.complete", "true") != "false", keep)


def _put_in_place(work: Path, target: Path, mcap_name: str, in_place: bool, keep: Path | None) -> None:
    """Move the finished ``work`` folder to ``target``; in place, its .mcap and metadata.yaml replace the old
    ones (the other files of the folder stay), the old .mcap first renamed to ``keep`` when given."""
    if not in_place:
        if target.exists():
            target.rmdir()  # an empty folder (checked by _source)
        os.rename(work, target)
        return
    if keep is not None:
        os.rename(target / mcap_name, keep)
    os.replace(work / mcap_name, target / mcap_name)
    os.replace(work / "metadata.yaml", target / "metadata.yaml")
    work.rmdir()
