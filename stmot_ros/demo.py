"""``stmot demo``: the whole pipeline on a generated driving scene, with no data needed.

Steps (each with a progress line): generate the default synthetic scenario (``stmot synth``); start
``stmot_node`` in its own process (``vehicle`` preset, calibration from camera_info, /odom and /tf_static);
replay the bag through it over real DDS in lockstep while recording ``/tracks``; export and score the recorded
tracks against the ground truth within the safe distance; print the metric table; write an annotated video
(boxes, ids, trails, and a bird's-eye inset with the safe-distance circle) and a PNG plot (live tracks and the
per-frame latency, from a frame's image being published to its tracks being received). DDS stays on this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) on a
domain of its own unless ``ROS_DOMAIN_ID`` is set.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from stmot_ros.errors import StmotError

NS = 1_000_000_000


@dataclass(frozen=True)
class DemoOptions:
    """``out``: output folder (bags/demo); ``duration`` s and ``size`` (w, h) of the scene; ``seed``."""

    out: Path = Path("bags/demo")
    duration: float = 20.0
    size: tuple[int, int] = (1280, 720)
    seed: int = 0
    video: bool = True
    mot15: Path | None = None   # a MOT15 sequence folder instead of the synthetic scene


def _say(text: str) -> None:
    print(f"demo: {text}", flush=True)


def _ros_env() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", str(5 + os.getpid() % 90))
    return env


def run_demo(opts: DemoOptions) -> dict[str, float]:
    """Run the demo; returns the combined metrics. Raises :class:`StmotError` when a step fails."""
    from stmot_ros.bags.export import export_topic
    from stmot_ros.evaluation import evaluate
    from stmot_ros.mot15 import MOTSequence, read_mot_file
    from stmot_ros.replay.player import PlayOptions, play
    from stmot_ros.synth import generate, preset

    t_start = time.monotonic()
    out = opts.out
    out.mkdir(parents=True, exist_ok=True)
    rec = out / "recorded"
    if opts.mot15 is None:
        bag, mot = out / "input", out / "input_mot"
        _say(f"1/5 generating a {opts.duration:.0f} s driving scene ({opts.size[0]}x{opts.size[1]}) -> {bag}")
        synth = preset("default", seed=opts.seed, duration=opts.duration, width=opts.size[0],
                       height=opts.size[1], gt_max_distance=50.0)
        from tqdm import tqdm
        with tqdm(total=round(synth.duration * synth.fps), desc="generating", unit="frame", leave=False) as bar:
            generate(synth, bag, overwrite=True, on_frame=lambda _k: bar.update())
        # odom_wait: a replay should interpolate every pose (eq. 1) even on a loaded machine; the bag has /odom
        tracker = ["-p", "preset:=vehicle", "-p", "odom_wait:=0.5"]
    else:
        from stmot_ros.bags.conversion import ConvertOptions, convert
        mot = opts.mot15
        bag = out / mot.name
        _say(f"1/5 converting {mot} -> {bag}")
        convert([mot], out, ConvertOptions(overwrite=True))
        tracker = ["-p", "preset:=default", "-p", "calibrate:=false"]
    env = _ros_env()
    os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID")})
    _say(f"2/5 starting stmot_node (ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, LOCALHOST discovery)")
    # the node's default topics are the bag's; reliable: a lost message would stall the lockstep
    node_cmd = [sys.executable, "-m", "stmot_ros.node.node", "--ros-args", *tracker, "-p", "reliable:=true"]
    with open(out / "node.log", "wb") as log:
        node = subprocess.Popen(node_cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
        try:
            _say("3/5 replaying the bag through the node over DDS (lockstep), recording /tracks")
            # how far ahead to run (the node's output_lag) and what to wait for, the player finds out itself
            report = play(bag, PlayOptions(rate=0.0, lockstep=True, record=rec, overwrite=True, progress=True,
                                           wait_timeout=60.0))
        finally:
            node.send_signal(2)
            try:
                node.wait(timeout=10)
            except subprocess.TimeoutExpired:
                node.kill()
    if node.returncode not in (0, -2, 130):
        raise StmotError(f"stmot_node exited with {node.returncode}: see {out / 'node.log'}")
    _say("4/5 scoring the recorded tracks")
    seq = MOTSequence.open(mot)
    results = out / "results"
    results.mkdir(exist_ok=True)
    export_topic(rec, "/tracks", results / f"{seq.info.name}.txt")  # frame clock: the recording's custom_data
    gt = read_mot_file(mot / "gt" / "gt.txt", "gt", seq.info.length)
    rows = read_mot_file(results / f"{seq.info.name}.txt", "results", seq.info.length)
    ev = evaluate({seq.info.name: (gt, seq.info.length)}, {seq.info.name: rows})
    print(ev.table(), flush=True)
    latency = _latencies(rec, report.frame_sent_ns)
    lat = {"frames": int(len(latency))}
    if len(latency):
        lat.update(p50=float(np.percentile(latency, 50)), p99=float(np.percentile(latency, 99)),
                   max=float(np.max(latency)))
        _say(f"latency per frame (image published -> tracks received): p50 {lat['p50']:.1f} ms, "
             f"p99 {lat['p99']:.1f} ms, max {lat['max']:.1f} ms")
    (out / "metrics.json").write_text(json.dumps({**ev.to_json(), "latency_ms": lat}, indent=2) + "\n")
    _say("5/5 writing the video and the plot")
    if opts.video:
        _video(seq, rows, out / "demo.mp4")
    _plot(rows, seq.info.length, latency, out / "demo.png")
    _say(f"done in {time.monotonic() - t_start:.0f} s ({report.frames} frames through the node): "
         f"{out}/ has {bag.name}/ (input bag), recorded/ (tracks bag), results/, metrics.json, "
         f"{'demo.mp4, ' if opts.video else ''}demo.png, node.log")
    return ev.combined


def _latencies(rec: Path, sent_ns: dict[tuple[int, int], int]) -> np.ndarray:
    """Per-frame latency (ms) in frame order: the receive log time of each recorded /tracks message minus the
    system time at which the player published its frame's first message."""
    from rosbags.rosbag2 import Reader

    from stmot_ros.replay.msgtypes import header_stamp
    with Reader(rec) as reader:
        got = {header_stamp(raw): t for _, t, raw in reader.messages()}
    return np.array([(got[k] - sent_ns[k]) / 1e6 for k in sorted(sent_ns) if k in got], dtype=np.float64)


def _colour(track_id: int) -> tuple[int, int, int]:
    return tuple(int(c) for c in np.random.default_rng(int(track_id)).integers(64, 256, 3))  # type: ignore[return-value]


def _video(seq, rows: np.ndarray, path: Path) -> None:  # type: ignore[no-untyped-def]
    from stmot_ros.core.calibration import world_positions_and_distances
    from stmot_ros.sidecar import load_sidecar

    side = load_sidecar(seq.info.path, seq.info.frame_rate)
    w, h = seq.info.width, seq.info.height
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), seq.info.frame_rate, (w, h))
    trails: dict[int, list[tuple[int, int]]] = {}
    inset = min(w, h) // 3
    scale = inset / 110.0  # metres -> pixels: the 50 m circle fits with margin
    for frame in seq.frames():
        img = seq.read_image(frame)
        cur = rows[rows[:, 0] == frame]
        bird = np.full((inset, inset, 3), 30, np.uint8)
        c = (inset // 2, inset // 2)
        cv2.circle(bird, c, int(50 * scale), (0, 160, 255), 1)
        cv2.circle(bird, c, 3, (255, 255, 255), -1)
        pose = side.pose(frame) if side is not None else None
        if len(cur) and side is not None and pose is not None:
            world, _ = world_positions_and_distances(cur[:, 2:6], side.camera, pose)
        else:
            world = np.full((len(cur), 2), np.nan)
        for r, xy in zip(cur, world):
            tid = int(r[1])
            x, y, bw, bh = r[2:6]
            col = _colour(tid)
            cv2.rectangle(img, (int(x), int(y)), (int(x + bw), int(y + bh)), col, 2)
            cv2.putText(img, str(tid), (int(x), max(14, int(y) - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.6, col, 2)
            trail = trails.setdefault(tid, [])
            trail.append((int(x + bw / 2), int(y + bh)))
            del trail[:-30]
            if len(trail) > 1:
                cv2.polylines(img, [np.array(trail, np.int32)], False, col, 2)
            if pose is not None and np.isfinite(xy).all():
                dx, dy = xy[0] - pose.x, xy[1] - pose.y
                fwd = dx * np.cos(pose.yaw) + dy * np.sin(pose.yaw)      # vehicle frame: x forward, y left
                left = -dx * np.sin(pose.yaw) + dy * np.cos(pose.yaw)
                cv2.circle(bird, (int(c[0] - left * scale), int(c[1] - fwd * scale)), 3, col, -1)
        img[h - inset:, w - inset:] = bird
        cv2.putText(img, f"frame {frame}  tracks {len(cur)}", (10, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.7,
                    (255, 255, 255), 2)
        writer.write(img)
    writer.release()


def _plot(rows: np.ndarray, frames: int, latency_ms: np.ndarray, path: Path) -> None:
    """Two panels drawn with OpenCV: live tracks per frame, and the latency per frame (ms)."""
    W, H, pad = 900, 520, 50
    img = np.full((H, W, 3), 255, np.uint8)
    live = np.bincount(rows[:, 0].astype(int), minlength=frames + 1)[1:] if len(rows) else np.zeros(frames)
    panels = [("live tracks per frame", live.astype(float), (40, 120, 220)),
              ("latency per frame (ms): image published -> tracks received", latency_ms, (40, 160, 60))]
    ph = (H - 3 * pad) // 2
    for i, (title, values, col) in enumerate(panels):
        top = pad + i * (ph + pad)
        cv2.rectangle(img, (pad, top), (W - pad, top + ph), (0, 0, 0), 1)
        cv2.putText(img, title, (pad, top - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1)
        if len(values):
            vmax = max(float(np.max(values)), 1e-9)
            xs = pad + np.arange(len(values)) * (W - 2 * pad) / max(len(values) - 1, 1)
            ys = top + ph - values / vmax * (ph - 10)
            cv2.polylines(img, [np.stack([xs, ys], 1).astype(np.int32)], False, col, 2)
            label = f"max {vmax:.1f}" if i == 0 else \
                f"p50 {np.percentile(values, 50):.1f}  p99 {np.percentile(values, 99):.1f}  max {vmax:.1f}"
            (tw, _), _ = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, 0.5, 1)
            cv2.putText(img, label, (W - pad - tw - 8, top + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (80, 80, 80), 1)
    cv2.imwrite(str(path), img)
