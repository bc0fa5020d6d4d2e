"""Bag tools: MOTChallenge sequences -> rosbag2 (MCAP, CDR) bags, and Detection2DArray topics -> MOTChallenge
rows. Library functions with a thin CLI (``stmot convert``, ``stmot export``, ``stmot info [--check]``,
``stmot reindex``)::

    from stmot_ros.bags import ConvertOptions, convert, export_topic, bag_info
    results = convert(["../shared/mot15"], "bags", ConvertOptions(raw=False))
    export_topic("bags/TUD-Campus", "/ground_truth", "gt.txt")
    print(bag_info("bags/TUD-Campus").format())
    print([c.line() for c in check_bag("bags/TUD-Campus")])     # every record and CRC read
    print(reindex("out/.rec.partial-1a2b3c4d").lines())          # a killed recording recovered

Message layouts live in :mod:`msg_adapters`; this package only decides what goes where and when.
"""
from __future__ import annotations

from stmot_ros.bags.conversion import (
    DEFAULT_START_NS,
    ConvertOptions,
    ConvertResult,
    SkippedFrame,
    convert,
    convert_sequence,
    frame_stamp_ns,
    parse_start_time,
)
from stmot_ros.bags.check import FileCheck, check_bag
from stmot_ros.bags.errors import BagError
from stmot_ros.bags.export import ExportResult, export_topic, read_recording_rows, read_topic_rows
from stmot_ros.bags.info import BagInfo, TopicSummary, bag_info
from stmot_ros.bags.integrity import Damage
from stmot_ros.bags.reader import BagReader, FrameClock
from stmot_ros.bags.reindex import ReindexResult, reindex
from stmot_ros.bags.writer import BagWriter, Topic

__all__ = [
    "DEFAULT_START_NS", "BagError", "BagInfo", "BagReader", "BagWriter", "ConvertOptions", "ConvertResult",
    "Damage", "ExportResult", "FileCheck", "FrameClock", "ReindexResult", "SkippedFrame", "Topic", "TopicSummary",
    "bag_info", "check_bag", "convert", "convert_sequence", "export_topic", "frame_stamp_ns", "parse_start_time",
    "read_recording_rows", "read_topic_rows", "reindex",
]
