"""Measurements of the replay path over real DDS (each side a process of its own, localhost only).

    python -m stmot_ros.replay.bench throughput [--frames 300] [--window 4]   # --rate 0, 640x480 bgr8 images
    python -m stmot_ros.replay.bench latency [--frames 200] [--hz 20]        # 1920x1080 bgr8, with/without SHM
    python -m stmot_ros.replay.bench roundtrip [--frames 600]                # the floor under lockstep
    python -m stmot_ros.replay.bench lockstep-wait [--frames 1200] [--rounds 12]  # the player's output wait

* ``throughput`` writes a bag of ``--frames`` 640x480 bgr8 ``sensor_msgs/Image`` messages, starts a subscriber
  process (raw, reliable, keep last 10, which only counts), and plays the bag with ``stmot replay --rate 0
  --wait-for-subscribers 1``; it reports frames/s as the player saw them (frames / playback wall time) and as
  the subscriber received them (frames / time from first to last), and checks that none was lost.
* ``latency`` publishes ``--frames`` 1920x1080 bgr8 images at ``--hz`` with rclpy's raw publish (what the
  player does), the publish time written into the header stamp, to a subscriber process that subtracts it from
  its receive time (one clock: ``time.time_ns`` on one machine; the figure includes one 6 MB copy into
  ``bytes`` on the publishing side, which the player does not make); p50 / p99 / max in ms, once with both
  processes using ``config/fastdds_shm.xml`` and once with Fast DDS defaults. Reliable, keep last 10.
* ``roundtrip`` is lockstep with nothing in between: this process publishes a 100 KB CompressedImage and an
  empty Detection2DArray (raw, as the player does), an echo process (``rclpy.spin``, raw subscriptions) sends the
  array straight back, and the next pair goes out when it is received (spun in this process's main thread, no
  hand-over between threads); p10 / p50 / p90 of the round trip in us over ``--frames`` (the first 50 left
  out). It is the least ROS transport can add to a lockstep frame; ``benchmarks/node_latency.py`` compares.
* ``lockstep-wait`` is the same round trip with the player's wait for the output against the wait it replaced,
  interleaved (:mod:`stmot_ros.replay.bench_wait`).

Both use ``ROS_DOMAIN_ID`` from ``--domain`` (default 42) and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.
"""
from __future__ import annotations

import argparse
import json
import os
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

SUB = "sub"


def _env(domain: int, profile: bool) -> dict[str, str]:
    from stmot_ros.replay.fastdds import ENV_VARS, shm_profile_path

    env = dict(os.environ)
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_STATIC_PEERS="", ROS_DOMAIN_ID=str(domain))
    for k in ENV_VARS:
        env.pop(k, None)
    if profile:
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(shm_profile_path())
    return env


def _subscriber(args: argparse.Namespace) -> int:
    """Child: count (and time) ``args.count`` raw images on /image, then print a JSON line."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Image

    rclpy.init()
    node = rclpy.create_node("bench_sub")
    t, lat = [], []

    def cb(raw: bytes) -> None:
        now = time.time_ns()
        t.append(time.monotonic())
        sec, nsec = struct.unpack_from("<iI", raw, 4)
        lat.append((now - (sec * 1_000_000_000 + nsec)) / 1e6)

    node.create_subscription(Image, "/image", cb, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
                             raw=True)
    print("ready", flush=True)
    deadline = time.monotonic() + args.timeout
    while len(t) < args.count and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(json.dumps({"t": t, "lat_ms": lat}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _start_sub(count: int, env: dict[str, str], timeout: float) -> subprocess.Popen[str]:
    p = subprocess.Popen([sys.executable, "-m", "stmot_ros.replay.bench", SUB, "--count", str(count),
                          "--timeout", str(timeout)], env=env, stdout=subprocess.PIPE, text=True)
    assert p.stdout is not None
    line = p.stdout.readline().strip()
    if line != "ready":
        raise RuntimeError(f"bench subscriber did not start: {line!r}")
    return p


def _result(p: subprocess.Popen[str], timeout: float) -> dict[str, Any]:
    out, _ = p.communicate(timeout=timeout)
    return json.loads(out.strip().splitlines()[-1])


def write_image_bag(path: Path, frames: int, height: int, width: int, hz: float) -> Path:
    """A rosbag2 MCAP bag of ``frames`` bgr8 images (reliable), ``hz`` apart."""
    import numpy as np
    from rosbags.rosbag2 import StoragePlugin, Writer

    from msg_adapters.typestore import typestore

    ts = typestore()
    Image, Header, Time = (ts.types[n] for n in ("sensor_msgs/msg/Image", "std_msgs/msg/Header",
                                                 "builtin_interfaces/msg/Time"))
    rng = np.random.default_rng(0)
    data = rng.integers(0, 255, height * width * 3, dtype=np.uint8)
    t0, period = 1_700_000_000_000_000_000, int(1e9 / hz)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/image", "sensor_msgs/msg/Image", typestore=ts)
        for k in range(frames):
            ns = t0 + k * period
            msg = Image(header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="camera"),
                        height=height, width=width, encoding="bgr8", is_bigendian=0, step=width * 3, data=data)
            w.write(conn, ns, ts.serialize_cdr(msg, "sensor_msgs/msg/Image"))
    return path


def throughput(args: argparse.Namespace) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as tmp:
        bag = write_image_bag(Path(tmp) / "images", args.frames, 480, 640, 30.0)
        env = _env(args.domain, profile=not args.no_profile)
        sub = _start_sub(args.frames, env, args.timeout)
        summary = Path(tmp) / "summary.json"
        cmd = [sys.executable, "-m", "stmot_ros.replay.cli", str(bag), "--rate", "0", "--window",
               str(args.window), "--wait-for-subscribers", "1", "-q", "--summary-json", str(summary)]
        if args.no_profile:
            cmd.append("--no-shm-profile")
        subprocess.run(cmd, env=env, check=True, timeout=args.timeout)
        got = _result(sub, args.timeout)
        report = json.loads(summary.read_text())
    t = got["t"]
    return {"frames": args.frames, "window": args.window, "profile": not args.no_profile,
            "received": len(t), "player_fps": args.frames / report["wall_s"],
            "subscriber_fps": (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 else 0.0}


def _publisher(args: argparse.Namespace) -> int:
    """Child: publish ``args.count`` + 10 1920x1080 images at ``args.hz``, the publish time in the stamp."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Image

    rclpy.init()
    node = rclpy.create_node("bench_pub")
    pub = node.create_publisher(Image, "/image", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.02)
    raw = bytearray(serialize_message(Image(height=1080, width=1920, encoding="bgr8", step=1920 * 3,
                                            data=bytes(1920 * 1080 * 3))))
    nxt = time.monotonic()
    for _ in range(args.count + 10):
        nxt += 1.0 / args.hz
        now = time.time_ns()
        struct.pack_into("<iI", raw, 4, now // 1_000_000_000, now % 1_000_000_000)
        pub.publish(bytes(raw))  # the latency includes this 6 MB copy into bytes (~1 ms)
        time.sleep(max(0.0, nxt - time.monotonic()))
    from rclpy.duration import Duration
    pub.wait_for_all_acked(Duration(seconds=10))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def latency(args: argparse.Namespace) -> dict[str, Any]:
    out = {}
    for profile in (True, False):
        env = _env(args.domain, profile)
        sub = _start_sub(args.frames + 10, env, args.timeout)
        subprocess.run([sys.executable, "-m", "stmot_ros.replay.bench", "_pub", "--count", str(args.frames),
                        "--hz", str(args.hz)], env=env, check=True, timeout=args.timeout)
        lat = sorted(_result(sub, args.timeout)["lat_ms"][10:])  # the first ones include start-up
        out["shm_profile" if profile else "fastdds_default"] = {
            "n": len(lat), "p50_ms": lat[len(lat) // 2], "p99_ms": lat[min(len(lat) - 1, int(len(lat) * 0.99))],
            "max_ms": lat[-1]}
    return out


def _echo(args: argparse.Namespace) -> int:
    """Child of ``roundtrip``: send each /rt/dets message back on /rt/out (after ``--work-ms`` of busy CPU work,
    standing in for a node's per-frame work)."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import CompressedImage
    from vision_msgs.msg import Detection2DArray

    rclpy.init()
    node = rclpy.create_node("bench_echo")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    out = node.create_publisher(Detection2DArray, "/rt/out", qos)
    node.create_subscription(CompressedImage, "/rt/image", lambda raw: None, qos, raw=True)
    work_s = args.work_ms / 1e3

    def answer(raw: bytes) -> None:
        until = time.perf_counter() + work_s
        while time.perf_counter() < until:
            pass
        out.publish(raw)

    node.create_subscription(Detection2DArray, "/rt/dets", answer if work_s > 0 else out.publish, qos, raw=True)
    print("ready", flush=True)
    from rclpy.executors import ExternalShutdownException
    deadline = time.monotonic() + args.timeout
    try:
        while time.monotonic() < deadline and rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.1)
    except (ExternalShutdownException, KeyboardInterrupt):  # stopped by the parent (SIGTERM)
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


@contextmanager
def echo_process(domain: int | None, *echo_args: str) -> Iterator[Any]:
    """Start ``python -m stmot_ros.replay.bench _echo ECHO_ARGS`` on ``domain`` (its own, LOCALHOST) and give an
    initialised rclpy Context of this process on the same domain; the context is shut down and the echo
    stopped on the way out."""
    import rclpy

    env = _env(domain, profile=True)
    echo = subprocess.Popen([sys.executable, "-m", "stmot_ros.replay.bench", "_echo", *echo_args], env=env,
                            stdout=subprocess.PIPE, text=True)
    context = rclpy.Context()
    try:
        assert echo.stdout is not None
        if echo.stdout.readline().strip() != "ready":
            raise RuntimeError("bench echo did not start")
        os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID",
                                               "FASTRTPS_DEFAULT_PROFILES_FILE")})
        rclpy.init(context=context)
        yield context
    finally:
        context.try_shutdown()
        echo.terminate()
        echo.wait(timeout=10)


def roundtrip(args: argparse.Namespace) -> dict[str, Any]:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import CompressedImage
    from vision_msgs.msg import Detection2DArray

    with echo_process(args.domain, "--timeout", str(args.timeout)) as context:
        node = rclpy.create_node("bench_ping", context=context)
        ex = SingleThreadedExecutor(context=context)
        ex.add_node(node)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        pub_image = node.create_publisher(CompressedImage, "/rt/image", qos)
        pub_dets = node.create_publisher(Detection2DArray, "/rt/dets", qos)
        got: list[float] = []
        sub = node.create_subscription(Detection2DArray, "/rt/out", lambda raw: got.append(time.perf_counter()),
                                       qos, raw=True)
        deadline = time.monotonic() + 30
        while min(pub_image.get_subscription_count(), pub_dets.get_subscription_count(),
                  sub.get_publisher_count()) < 1:
            if time.monotonic() > deadline:
                raise RuntimeError("bench echo: no match within 30 s")
            ex.spin_once(timeout_sec=0.05)
        image = serialize_message(CompressedImage(format="jpeg", data=bytes(100_000)))
        dets = serialize_message(Detection2DArray())
        rtt = []
        for _ in range(args.frames + 50):
            t0, k = time.perf_counter(), len(got)
            pub_image.publish(image)
            pub_dets.publish(dets)
            while len(got) == k:
                ex.spin_once(timeout_sec=1.0)
                if time.perf_counter() - t0 > 10:
                    raise RuntimeError("bench echo: no reply within 10 s")
            rtt.append(1e6 * (got[-1] - t0))
        ex.shutdown()
        node.destroy_node()
    rtt = sorted(rtt[50:])
    return {"n": len(rtt), "p10_us": rtt[len(rtt) // 10], "p50_us": rtt[len(rtt) // 2],
            "p90_us": rtt[9 * len(rtt) // 10]}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m stmot_ros.replay.bench", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="what", required=True)
    for name in ("throughput", "latency", "roundtrip"):
        s = sub.add_parser(name)
        s.add_argument("--frames", type=int, default={"throughput": 300, "latency": 200, "roundtrip": 600}[name])
        s.add_argument("--domain", type=int, default=42)
        s.add_argument("--timeout", type=float, default=300.0)
    sub.choices["throughput"].add_argument("--window", type=int, default=4)
    sub.choices["throughput"].add_argument("--no-profile", action="store_true")
    sub.choices["latency"].add_argument("--hz", type=float, default=20.0)
    s = sub.add_parser("lockstep-wait")
    s.add_argument("--frames", type=int, default=1200)
    s.add_argument("--rounds", type=int, default=12)
    s.add_argument("--work-ms", type=float, default=0.0)
    s.add_argument("--domain", type=int, default=42)
    s.add_argument("--timeout", type=float, default=300.0)
    s = sub.add_parser(SUB)
    s.add_argument("--count", type=int, required=True)
    s.add_argument("--timeout", type=float, default=300.0)
    s = sub.add_parser("_echo")
    s.add_argument("--timeout", type=float, default=300.0)
    s.add_argument("--work-ms", type=float, default=0.0)
    s = sub.add_parser("_pub")
    s.add_argument("--count", type=int, required=True)
    s.add_argument("--hz", type=float, default=20.0)
    args = p.parse_args(argv)
    if args.what == SUB:
        return _subscriber(args)
    if args.what == "_pub":
        return _publisher(args)
    if args.what == "_echo":
        return _echo(args)
    if args.what == "lockstep-wait":
        from stmot_ros.replay.bench_wait import lockstep_wait
        print(json.dumps(lockstep_wait(args), indent=2))
        return 0
    result = {"throughput": throughput, "latency": latency, "roundtrip": roundtrip}[args.what](args)
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
