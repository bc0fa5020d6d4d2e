"""End-to-end latency and throughput of stmot_node over real DDS (benchmark, not a test).

    .venv/bin/python benchmarks/node_latency.py [--mot15 DIR] [--seqs TUD-Stadtmitte ADL-Rundle-6] [--json F]

For each sequence and each transport (compressed JPEG passthrough, raw bgr8):
* latency: the bag is played at its recorded rate (25 / 30 Hz) from this process; for every frame the time
  from publishing its image to receiving its tracks (same process clock) is taken; p50 / p99 / max over every
  frame from the first, and the number of frames without tracks (drops) are reported, beside the frame period.
  The probe uses the same Fast DDS profile as the player, freezes its start-up objects out of the garbage
  collector as the node does, and prefaults its heap as the player and the node do (without that the first 1080p
  frames reached the node 70-180 ms late: stmot_ros.runtime.prefault_heap);
* throughput: ``stmot replay --rate 0 --lockstep`` through the node (frames / wall seconds of the playback),
  strict and pipelined (``--lockstep-ahead 1``), and ``stmot track`` on the same sequence in the same run
  (tracker only and with image decoding), medians of 5 interleaved repeats (``--repeats``); the ratio is the
  cost of ROS transport, and the range of the repeats' own ratios shows the machine's noise.
The node runs in its own process with the shipped Fast DDS profile (config/fastdds_shm.xml), the default
(online) preset, reliable QoS and calibration off (MOT15 has no ego motion), on its default topics (those of
the bags). DDS stays on this machine (own domain, LOCALHOST discovery).
"""
from __future__ import annotations

import argparse
import gc
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from stmot_ros.cli import default_mot15  # noqa: E402
from test.node.harness import node_process  # noqa: E402
from test.ros_env import claim_domain, rclpy_context, wait_for_publishers, wait_for_subscriptions  # noqa: E402

NS = 1_000_000_000
PRESET = "default"  # online: the latency of a frame's own output


def node_args(transport: str) -> list[str]:
    return ["-p", f"preset:={PRESET}", "-p", "reliable:=true", "-p", "calibrate:=false",
            "-p", f"image_transport:={transport}"]


def measure_latency(bag: Path, transport: str, log: Path) -> dict[str, float]:
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosbags.rosbag2 import Reader
    from sensor_msgs.msg import CompressedImage, Image
    from vision_msgs.msg import Detection2DArray

    from stmot_ros.runtime import PREFAULT_DEFAULT_MB, prefault_heap

    image_topic = "/camera/image_raw/compressed" if transport == "compressed" else "/camera/image_raw"
    frames: list[tuple[int, bytes, bytes]] = []  # (stamp offset ns, image cdr, detections cdr)
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic in (image_topic, "/detections")]
        pending: dict[int, dict[str, bytes]] = {}
        t_start = None
        for conn, t, raw in reader.messages(connections=conns):
            t_start = t if t_start is None else t_start
            pending.setdefault(t, {})[conn.topic] = bytes(raw)
        for t in sorted(pending):
            if len(pending[t]) == 2:
                frames.append((t - t_start, pending[t][image_topic], pending[t]["/detections"]))
    period = (frames[1][0] - frames[0][0]) / NS
    qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    sent: dict[int, float] = {}
    received: dict[int, float] = {}
    with claim_domain() as claim, node_process(claim, node_args(transport), log), \
            rclpy_context(claim.domain_id) as ctx:
        node = Node("latency_probe", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        pub_img = node.create_publisher(CompressedImage if transport == "compressed" else Image, image_topic, qos)
        pub_det = node.create_publisher(Detection2DArray, "/detections", qos)
        sub = node.create_subscription(
            Detection2DArray, "/tracks",
            lambda m: received.setdefault(m.header.stamp.sec * NS + m.header.stamp.nanosec, time.perf_counter()),
            qos)
        wait_for_subscriptions(pub_img, executor=ex, timeout=30)
        wait_for_subscriptions(pub_det, executor=ex, timeout=30)
        wait_for_publishers(sub, executor=ex, timeout=30)
        from rclpy.serialization import deserialize_message
        stamps = [_stamp(deserialize_message(d, Detection2DArray)) for _, _, d in frames]
        gc.collect()
        gc.freeze()  # the probe's own collector must not stall the publishing (the node does the same)
        prefault_heap(PREFAULT_DEFAULT_MB << 20)  # as stmot replay does before playing (after loading the frames)
        t0 = time.perf_counter() + 0.2
        for (offset, img, det), stamp in zip(frames, stamps):
            due = t0 + offset / NS
            while True:
                now = time.perf_counter()
                if now >= due:
                    break
                ex.spin_once(timeout_sec=min(0.002, due - now))
            sent[stamp] = time.perf_counter()
            pub_img.publish(img)
            pub_det.publish(det)
        deadline = time.perf_counter() + 5.0
        while len(received) < len(sent) and time.perf_counter() < deadline:
            ex.spin_once(timeout_sec=0.01)
        ex.remove_node(node)
        ex.shutdown()
        node.destroy_node()
    gc.unfreeze()
    lat = [1000.0 * (received[s] - sent[s]) for s in sent if s in received]
    return {"frames": len(sent), "drops": len(sent) - len(lat), "period_ms": 1000.0 * period,
            "p50_ms": float(np.percentile(lat, 50)), "p99_ms": float(np.percentile(lat, 99)),
            "max_ms": float(np.max(lat)), "first_frames_ms": [round(x, 1) for x in lat[:5]]}


def _stamp(msg) -> int:  # type: ignore[no-untyped-def]
    return msg.header.stamp.sec * NS + msg.header.stamp.nanosec


def stmot(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", "stmot_ros.cli", *args], env=env, capture_output=True, text=True)
    if proc.returncode:
        raise RuntimeError(f"stmot {' '.join(args)}: {proc.stderr}")
    return proc


def measure_throughput(bag: Path, seq: Path, transport: str, work: Path, repeats: int = 5) -> dict[str, object]:
    """Lockstep frames/s through the node, strict (``--lockstep-ahead 0``) and pipelined (1: the next frame is
    queued at the node while it works), median of ``repeats`` interleaved runs; and ``stmot track``."""
    from stmot_ros.core.config import preset
    from stmot_ros.mot15 import MOTSequence
    from stmot_ros.runner import track_sequence
    image_topic = "/camera/image_raw/compressed" if transport == "compressed" else "/camera/image_raw"
    fps: dict[int, list[float]] = {0: [], 1: []}
    runs = []
    with claim_domain() as claim, node_process(claim, node_args(transport), work / f"node-{transport}.log"):
        for k in range(repeats):  # interleaved, so that drifts in machine speed hit both sides alike
            runs.append(track_sequence(MOTSequence.open(seq), preset(PRESET)))
            for ahead in fps:
                summary = work / f"summary-{transport}-{ahead}-{k}.json"
                stmot("replay", str(bag), "--rate", "0", "--lockstep", "--lockstep-ahead", str(ahead),
                      "--topics", image_topic, "/detections", "--wait-for-subscribers", "1",
                      "--wait-topics", image_topic, "/detections", "-q", "--summary-json", str(summary),
                      env=claim.env())
                rep = json.loads(summary.read_text())
                fps[ahead].append(rep["frames"] / rep["wall_s"])
    track_runs = [r.frames / r.total_seconds for r in runs]
    track_fps = statistics.median(track_runs)
    strict, piped = statistics.median(fps[0]), statistics.median(fps[1])
    # the ratio of each repeat (a replay and the stmot track run beside it): how far the noise reaches
    ratios = sorted(f / t for f, t in zip(fps[0], track_runs))
    return {"replay_lockstep_fps": strict, "replay_lockstep_pipelined_fps": piped,
            "track_fps_tracker_only": statistics.median(r.fps for r in runs),
            "track_fps_with_decoding": track_fps, "ratio_vs_track_with_decoding": strict / track_fps,
            "ratio_pipelined_vs_track_with_decoding": piped / track_fps,
            "ratio_per_repeat_range": [ratios[0], ratios[-1]], "repeats": repeats}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mot15", type=Path, default=None)
    ap.add_argument("--seqs", nargs="+", default=["TUD-Stadtmitte", "ADL-Rundle-6"])
    ap.add_argument("--json", type=Path)
    ap.add_argument("--repeats", type=int, default=5, help="interleaved throughput repeats (medians reported)")
    args = ap.parse_args()
    # the probe publishes the images itself: it needs the player's large-segment profile too (without it the 6 MB
    # raw 1080p frames stall in the default 512 KB segment: p50 185 ms, p99 1.06 s, 61 of 525 dropped)
    from stmot_ros.replay.fastdds import use_shm_profile
    from stmot_ros.runtime import reuse_large_buffers
    use_shm_profile()
    reuse_large_buffers()  # as stmot track and the node do: both sides of the ratio alike
    root = args.mot15 or default_mot15()
    results: dict[str, dict[str, object]] = {}
    with tempfile.TemporaryDirectory(prefix="stmot-latency-") as tmp:
        work = Path(tmp)
        for name in args.seqs:
            seq = root / name
            for transport in ("compressed", "raw"):
                out = work / transport
                stmot("convert", str(seq), "-o", str(out), "-q", *(["--raw"] if transport == "raw" else []))
                os.sync()  # the raw 1080p bag is 3.2 GB: its write-back must not run during the measurement
                bag = out / name
                lat = measure_latency(bag, transport, work / f"{name}-{transport}-lat.log")
                thr = measure_throughput(bag, seq, transport, work, args.repeats)
                results[f"{name}/{transport}"] = {**lat, **thr}
                r = results[f"{name}/{transport}"]
                print(f"{name:<15} {transport:<10} latency p50 {r['p50_ms']:6.2f} ms  p99 {r['p99_ms']:6.2f} ms "
                      f"max {r['max_ms']:6.2f} ms (first frames {r['first_frames_ms']}) "
                      f"(period {r['period_ms']:.1f} ms, drops {r['drops']}/{r['frames']})  lockstep "
                      f"{r['replay_lockstep_fps']:6.1f} fps (pipelined {r['replay_lockstep_pipelined_fps']:6.1f}) vs "
                      f"track {r['track_fps_with_decoding']:6.1f} fps (ratio {r['ratio_vs_track_with_decoding']:.2f} "
                      f"[{r['ratio_per_repeat_range'][0]:.2f}-{r['ratio_per_repeat_range'][1]:.2f}], "
                      f"pipelined {r['ratio_pipelined_vs_track_with_decoding']:.2f})", flush=True)
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
