"""The rosbags typestore of the project: ROS 2 Jazzy's types plus vision_msgs 4.x.

The vision_msgs definitions are the ``.msg`` files of ``interfaces/vision_msgs/msg`` (the same files the set-up
builds into an rclpy interface package), so bags written with this typestore embed schemas whose RIHS01 hashes
equal the official package's (checked in ``test/msg_adapters/test_typestore.py``).

ROS 1 bags: :func:`ros2_view` turns the definitions a ROS 1 bag embeds into the ROS 2 types they map to
(``std_msgs/Header`` without ``seq``, legacy names renamed as rosbags-convert does), for
``Typestore.ros1_to_cdr``; :func:`wire_difference` tells whether such a type serializes like this project's
ROS 2 type of the same name (field names aside: ROS 1's CameraInfo ``D, K, R, P`` are ROS 2's ``d, k, r, p``).
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_typestore, get_types_from_msg
from rosbags.typesys.store import Typestore

HEADER = "std_msgs/msg/Header"
# ROS 1 message types that ROS 2 knows under another name (rosbags-convert renames the same ones)
ROS1_RENAMES = {"tf/msg/tfMessage": "tf2_msgs/msg/TFMessage"}
_ONE_BYTE = frozenset({"bool", "byte", "char", "int8", "uint8", "octet"})  # the same single byte on the wire

VISION_MSGS = ("Point2D", "Pose2D", "BoundingBox2D", "ObjectHypothesis", "ObjectHypothesisWithPose",
               "Detection2D", "Detection2DArray")


def msg_dir() -> Path:
    """The folder holding the vision_msgs ``.msg`` definitions (source tree or installed share/)."""
    here = Path(__file__).resolve().parent
    for cand in (here.parent / "interfaces" / "vision_msgs" / "msg", here / "msg"):
        if cand.is_dir():
            return cand
    raise FileNotFoundError(f"vision_msgs definitions not found beside {here}")


def register_vision_msgs(store: Typestore) -> Typestore:
    """Register the vision_msgs types in ``store`` (no-op for types it already has); returns ``store``."""
    types = {}
    folder = msg_dir()
    for name in VISION_MSGS:
        full = f"vision_msgs/msg/{name}"
        if full not in store.fielddefs:
            types.update(get_types_from_msg((folder / f"{name}.msg").read_text(encoding="utf-8"), full))
    if types:
        store.register(types)
    return store


@lru_cache(maxsize=1)
def typestore() -> Typestore:
    """ROS 2 Jazzy types + vision_msgs, built once per process on first use."""
    return register_vision_msgs(get_typestore(Stores.ROS2_JAZZY))


def ros2_name(msgtype: str) -> str:
    """The ROS 2 name of a ROS 1 message type as rosbags names it (``pkg/msg/Type``; see ROS1_RENAMES)."""
    return ROS1_RENAMES.get(msgtype, msgtype)


def ros2_view(ros1: Typestore) -> Typestore:
    """A new typestore holding the types of ``ros1`` (a ROS 1 bag's embedded definitions, as rosbags' AnyReader
    registers them) as ROS 2 sees them: ROS 2 Jazzy's ``std_msgs/msg/Header`` (no ``seq``: ``ros1_to_cdr``
    drops it), and each type of ROS1_RENAMES also under its ROS 2 name. Other types keep the bag's definition,
    as ``rosbags-convert`` (default ``--dst-typestore copy``) keeps them."""
    defs = {name: ros1.fielddefs[name] for name in ros1.fielddefs}
    for old, new in ROS1_RENAMES.items():
        if old in defs:
            defs.setdefault(new, defs[old])
    defs[HEADER] = get_typestore(Stores.ROS2_JAZZY).fielddefs[HEADER]
    store = get_typestore(Stores.EMPTY)
    store.register(defs)
    return store


def wire_difference(src: Typestore, dst: Typestore, msgtype: str) -> str | None:
    """None when a ``msgtype`` message of ``src`` has the same CDR bytes as one of ``dst`` (names of fields may
    differ; single-byte types count as one); else the first difference, e.g. ``"results[].id: int64 in the
    bag, ObjectHypothesis here"``. ``msgtype`` must be in both stores."""
    return _diff(src, dst, msgtype, msgtype, "")


def _diff(src: Typestore, dst: Typestore, a: str, b: str, where: str) -> str | None:
    fa, fb = src.fielddefs[a][1], dst.fielddefs[b][1]
    if len(fa) != len(fb):
        names_a, names_b = [n.lower() for n, _ in fa], [n.lower() for n, _ in fb]
        added = [n for n in names_b if n not in names_a]
        dropped = [n for n in names_a if n not in names_b]
        change = "; ".join(([f"ROS 2 adds {', '.join(added)}"] if added else [])
                           + ([f"ROS 2 has no {', '.join(dropped)}"] if dropped else [])) or "fields reordered"
        return f"{where or b}: {len(fa)} fields in the bag, {len(fb)} in ROS 2 ({change})"
    for (name, da), (_, db) in zip(fa, fb):
        if (why := _diff_field(src, dst, da, db, f"{where}.{name}" if where else name)) is not None:
            return why
    return None


def _diff_field(src: Typestore, dst: Typestore, da: Any, db: Any, where: str) -> str | None:
    kind_a, kind_b = da[0], db[0]
    if kind_a in (Nodetype.ARRAY, Nodetype.SEQUENCE) and kind_a == kind_b:
        if da[1][1] != db[1][1]:
            return f"{where}: {_text(da)} in the bag, {_text(db)} in ROS 2"
        return _diff_field(src, dst, da[1][0], db[1][0], f"{where}[]")
    if kind_a == kind_b == Nodetype.NAME:
        if da[1] == HEADER and db[1] == HEADER:
            return None
        return _diff(src, dst, da[1], db[1], where)
    if kind_a == kind_b == Nodetype.BASE:
        (ta, sa), (tb, sb) = da[1], db[1]
        if (ta == tb and sa == sb) or (ta in _ONE_BYTE and tb in _ONE_BYTE):
            return None
    return f"{where}: {_text(da)} in the bag, {_text(db)} in ROS 2"


def _text(desc: Any) -> str:
    kind, rest = desc
    if kind == Nodetype.BASE:
        return rest[0] if not rest[1] else f"{rest[0]}<={rest[1]}"
    if kind == Nodetype.NAME:
        return str(rest)
    bound = rest[1] or ""
    return f"{_text(rest[0])}[{'<=' if kind == Nodetype.SEQUENCE and bound else ''}{bound}]"
