"""``python -m stmot_ros.replay.bench lockstep-wait``: what the player's wait for a lockstep output costs per
frame, against the wait it replaced, in one process and one run.

An echo process (:func:`stmot_ros.replay.bench._echo`) sends each ``Detection2DArray`` straight back; this
process publishes a 100 KB CompressedImage and the array, whose header stamp names the frame, and waits until
that stamp arrives, as the player's lockstep does (strict: one frame in flight). Two waits take turns, in
rounds of ``--frames / --rounds`` frames, in alternating order:

* ``player``: :meth:`stmot_ros.replay.lockstep.OutputWaiter.wait`, the player's (a pass of the lockstep
  node's executor: rclpy's ``EventsExecutor`` where it has one);
* ``single-threaded``: a pass of rclpy's ``SingleThreadedExecutor`` (Python) on the lockstep node;
* ``private``: a wait set that holds the output subscription alone, made once, and ``take_message`` on its
  handle (rclpy internals: ``rclpy.impl.implementation_singleton``), the player's wait before.

``--work-ms`` makes the echo busy that long before it answers, as a node's work on the frame: a wait's own cost
then overlaps with the other process's work, as it does in a real lockstep. It prints p10 / p50 / p90 of each
wait's round trip in us (the first 50 frames left out), and the median over rounds of the difference of the
rounds' medians (each wait's minus the private one's).
"""
from __future__ import annotations

import argparse
import statistics
import struct
import time
from collections.abc import Callable
from typing import Any

WARM_UP = 50  # frames before the measured ones


def _private_wait(waiter: Any) -> Callable[[float], None]:
    """The wait the player used before: its own wait set of the output subscription and a direct take."""
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    node, sub = waiter.node, waiter.subscription
    with node.context.handle:
        ws = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)

    def take() -> bool:
        took = False
        while True:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                return took
            waiter.book.on_output(taken[0])
            took = True

    def wait(timeout_s: float) -> None:
        if take():
            return
        with node.context.handle, sub.handle:
            ws.clear_entities()
            ws.add_subscription(sub.handle)
            ws.wait(int(timeout_s * 1e9))
        take()

    return wait


def _percentiles(us: list[float]) -> dict[str, float]:
    s = sorted(us)
    return {"n": len(s), "p10_us": s[len(s) // 10], "p50_us": s[len(s) // 2], "p90_us": s[9 * len(s) // 10]}


class _Rig:
    """This process's side: the publishers of the frame, the player's output waiter, and the waits to compare."""

    def __init__(self, context: Any) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rclpy.serialization import serialize_message
        from sensor_msgs.msg import CompressedImage
        from vision_msgs.msg import Detection2DArray

        from stmot_ros.replay.lockstep import FrameBook, OutputWaiter

        self.node = rclpy.create_node("bench_player", context=context, start_parameter_services=False)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_image = self.node.create_publisher(CompressedImage, "/rt/image", qos)
        self.pub_dets = self.node.create_publisher(Detection2DArray, "/rt/dets", qos)
        self.book = FrameBook(None, "/rt/out", {})  # type: ignore[arg-type]  # no played topic here
        self.waiter = OutputWaiter(self.book)
        self.waiter.open(self.node, Detection2DArray, QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        self.single = SingleThreadedExecutor(context=context)
        self.waits = {"player": self.waiter.wait, "private": _private_wait(self.waiter),
                      "single-threaded": lambda timeout_s: self.single.spin_once(timeout_sec=timeout_s)}
        self.executors = {"player": self.waiter.executor, "private": self.waiter.executor,
                          "single-threaded": self.single}
        self.on = self.waiter.executor  # the executor the lockstep node is on (one at a time)
        self.image = serialize_message(CompressedImage(format="jpeg", data=bytes(100_000)))
        self.dets = bytearray(serialize_message(Detection2DArray()))
        self.sec = 0

    def matched(self) -> bool:
        return min(self.pub_image.get_subscription_count(), self.pub_dets.get_subscription_count(),
                   self.waiter.publisher_count()) >= 1

    def use(self, name: str) -> Callable[[float], None]:
        """The wait ``name``, with the lockstep node on its executor."""
        target = self.executors[name]
        if self.on is not target:
            self.on.remove_node(self.waiter.node)
            target.add_node(self.waiter.node)
            self.on = target
        return self.waits[name]

    def frame(self, wait: Callable[[float], None]) -> float:
        """One frame out and its output back (us)."""
        self.sec += 1
        stamp = (self.sec, 0)
        struct.pack_into("<iI", self.dets, 4, *stamp)
        raw = bytes(self.dets)
        t0 = time.perf_counter()
        self.pub_image.publish(self.image)
        self.pub_dets.publish(raw)
        while stamp not in self.book.seen:
            wait(0.1)
            if time.perf_counter() - t0 > 10:
                raise RuntimeError("bench echo: no reply within 10 s")
        return 1e6 * (time.perf_counter() - t0)

    def close(self) -> None:
        self.use("player")
        self.waiter.close()
        self.single.shutdown()
        self.node.destroy_node()


def _rounds(rig: _Rig, frames: int, rounds: int) -> dict[str, Any]:
    """The waits in turn, ``rounds`` rounds of ``frames / rounds`` frames each, the order reversed every round."""
    for _ in range(WARM_UP):
        rig.frame(rig.use("player"))
    per = max(1, frames // rounds)
    rtt: dict[str, list[float]] = {name: [] for name in rig.waits}
    diffs: dict[str, list[float]] = {name: [] for name in rig.waits if name != "private"}
    for r in range(rounds):
        medians = {}
        for name in (list(rig.waits) if r % 2 == 0 else list(rig.waits)[::-1]):
            wait = rig.use(name)
            got = [rig.frame(wait) for _ in range(per)]
            rtt[name] += got
            medians[name] = statistics.median(got)
        for name in diffs:
            diffs[name].append(medians[name] - medians["private"])
    return {**{name: _percentiles(us) for name, us in rtt.items()}, "rounds": rounds,
            "median_round_difference_us": {name: statistics.median(d) for name, d in diffs.items()},
            "round_differences_us": diffs}


def lockstep_wait(args: argparse.Namespace) -> dict[str, Any]:
    from stmot_ros.replay.bench import echo_process

    with echo_process(args.domain, "--timeout", str(args.timeout), "--work-ms", str(args.work_ms)) as context:
        rig = _Rig(context)
        deadline = time.monotonic() + 30
        while not rig.matched():
            if time.monotonic() > deadline:
                raise RuntimeError("bench echo: no match within 30 s")
            time.sleep(0.02)
        result = _rounds(rig, args.frames, args.rounds)
        rig.close()
    return {**result, "work_ms": args.work_ms}
