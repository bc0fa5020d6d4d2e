"""Small ROS 2 processes for the replay tests (run as ``python -m test.replay.nodes KIND ...``).

* ``counter --topic NAME=TYPE[:best_effort][:transient_local] ... --expect N ... --timeout S``: subscribes raw to
  each topic (keep all, so that nothing is dropped by the counter itself), prints ``ready`` once subscribed,
  and exits after the expected number of messages per topic arrived (or on timeout, SIGINT or SIGTERM),
  printing one JSON line: per topic the receive times (monotonic s), SHA-256 of each payload, header stamps
  (``--print-each``: also a line ``msg TOPIC N`` per message).
* ``echo [--depth N] [--delay S]``: republishes each ``/detections`` message's bytes as ``/tracks`` (same
  type, reliable). ``--depth`` is the history depth of its ``/detections`` and ``/camera/image_raw``
  subscriptions (keep last), ``--delay`` a processing time per message, so that a player that does not wait
  for the echo overflows its queue. ``--sync``: answer a frame only once both its image and its detections
  arrived (as a tracker does). Prints ``ready`` once its endpoints exist, ``echo K`` per message,
  and a JSON line of counts when it ends (SIGINT / SIGTERM / ``--count`` messages echoed).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import signal
import sys
import time
from typing import Any


def _qos(spec: list[str], depth: int | None):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if depth is None else HistoryPolicy.KEEP_LAST, depth=depth or 1000,
        reliability=ReliabilityPolicy.BEST_EFFORT if "best_effort" in spec else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if "transient_local" in spec else DurabilityPolicy.VOLATILE)


def _cls(msgtype: str) -> Any:
    import importlib

    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def _stamp(raw: bytes) -> list[int] | None:
    import struct

    return list(struct.unpack_from("<iI", raw, 4)) if len(raw) >= 12 else None


def counter(args: argparse.Namespace) -> int:
    import rclpy

    rclpy.init()
    node = rclpy.create_node("replay_test_counter")
    expect = dict(item.split("=") for item in args.expect)
    data: dict[str, dict[str, list[Any]]] = {}
    for item in args.topic:
        name, _, rest = item.partition("=")
        msgtype, *spec = rest.split(":")
        rec = data[name] = {"t": [], "sha": [], "stamp": []}

        def cb(raw: bytes, rec: dict[str, list[Any]] = rec, name: str = name) -> None:
            rec["t"].append(time.monotonic())
            rec["sha"].append(hashlib.sha256(raw).hexdigest())
            rec["stamp"].append(_stamp(raw))
            if args.print_each:
                print(f"msg {name} {len(rec['t'])}", flush=True)

        node.create_subscription(_cls(msgtype), name, cb, _qos(spec, None), raw=True)
    print("ready", flush=True)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    deadline = time.monotonic() + args.timeout
    try:
        while not stop and time.monotonic() < deadline:
            if expect and all(len(data[t]["t"]) >= int(n) for t, n in expect.items()):
                break
            rclpy.spin_once(node, timeout_sec=0.05)
    except KeyboardInterrupt:
        pass
    print(json.dumps(data), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def echo(args: argparse.Namespace) -> int:
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Image
    from vision_msgs.msg import Detection2DArray

    rclpy.init()
    node = rclpy.create_node("replay_test_echo")
    pub = node.create_publisher(Detection2DArray, "/tracks",
                                QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    counts = {"detections": 0, "images": 0, "stamps": []}

    images: set[tuple[int, int]] = set()
    waiting: dict[tuple[int, int], bytes] = {}  # --sync: detections whose image has not arrived yet

    def output(raw: bytes) -> None:
        if args.delay:
            time.sleep(args.delay)  # the node's processing time (what a lockstep player must wait for)
        pub.publish(raw)
        counts["detections"] += 1
        counts["stamps"].append(_stamp(raw))
        print(f"echo {counts['detections']}", flush=True)

    def on_dets(raw: bytes) -> None:
        if not args.sync:
            output(raw)
            return
        stamp = tuple(_stamp(raw))
        if stamp in images:
            images.discard(stamp)
            output(raw)
        else:
            waiting[stamp] = raw

    def on_image(raw: bytes) -> None:
        counts["images"] += 1
        if args.sync:
            stamp = tuple(_stamp(raw))
            if stamp in waiting:
                output(waiting.pop(stamp))
            else:
                images.add(stamp)

    node.create_subscription(Detection2DArray, "/detections", on_dets, _qos([], args.depth), raw=True)
    node.create_subscription(Image, "/camera/image_raw", on_image, _qos(["best_effort"], args.depth), raw=True)
    print("ready", flush=True)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    deadline = time.monotonic() + args.timeout
    try:
        while not stop and time.monotonic() < deadline:
            if args.count and counts["detections"] >= args.count:
                break
            rclpy.spin_once(node, timeout_sec=0.05)
        if not stop:  # let the last /tracks reach the subscribers before the publisher goes away
            from rclpy.duration import Duration
            pub.wait_for_all_acked(Duration(seconds=5))
    except KeyboardInterrupt:
        pass
    print(json.dumps(counts), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="kind", required=True)
    c = sub.add_parser("counter")
    c.add_argument("--topic", action="append", default=[])
    c.add_argument("--expect", action="append", default=[])
    c.add_argument("--timeout", type=float, default=60.0)
    c.add_argument("--print-each", action="store_true", help="print 'msg TOPIC N' per message")
    e = sub.add_parser("echo")
    e.add_argument("--depth", type=int, default=100)
    e.add_argument("--delay", type=float, default=0.0)
    e.add_argument("--count", type=int, default=0)
    e.add_argument("--sync", action="store_true", help="answer a frame once its image and detections arrived")
    e.add_argument("--timeout", type=float, default=120.0)
    args = p.parse_args(argv)
    return counter(args) if args.kind == "counter" else echo(args)


if __name__ == "__main__":
    sys.exit(main())
