"""Bag tools: MOTChallenge sequences -> rosbag2 (MCAP, CDR) bags, and Detection2DArray topics -> MOTChallenge
rows. Library functions with a thin CLI (``stmot convert``, ``stmot export``, ``stmot info``)::

    from stmot_ros.bags import ConvertOptions, convert, export_topic, bag_info
    results = convert(["../shared/mot15"], "bags", ConvertOptions(raw=False))
    export_topic("bags/TUD-Campus", "/ground_truth", "gt.txt")
    print(bag_info("bags/TUD-Campus").format())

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
from stmot_ros.bags.errors import BagError
from stmot_ros.bags.export import ExportResult, export_topic, read_topic_rows
from stmot_ros.bags.info import BagInfo, TopicSummary, bag_info
from stmot_ros.bags.reader import BagReader, FrameClock
from stmot_ros.bags.writer import BagWriter, Topic

__all__ = [
    "DEFAULT_START_NS", "BagError", "BagInfo", "BagReader", "BagWriter", "ConvertOptions", "ConvertResult",
    "ExportResult", "FrameClock", "SkippedFrame", "Topic", "TopicSummary", "bag_info", "convert",
    "convert_sequence", "export_topic", "frame_stamp_ns", "parse_start_time", "read_topic_rows",
]
