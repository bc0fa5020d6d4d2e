"""``stmot demo``: the whole pipeline on a generated driving scene, with no data needed.

Steps (each with a progress line): generate the default synthetic scenario (``stmot synth``); start
``stmot_node`` in its own process (``vehicle`` preset, calibration from camera_info, /odom and /tf_static);
replay the bag through it over real DDS in lockstep while recording ``/tracks``; export and score the recorded
tracks against the ground truth within the safe distance; print the metric table; write an annotated video
(boxes, ids, trails, and a bird's-eye inset with the safe-distance circle) and a plot (:func:`plot_run`).
DDS stays on this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) on a domain of its own unless
``ROS_DOMAIN_ID`` is set.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stmot_ros.errors import StmotError


@dataclass(frozen=True)
class DemoOptions:
    """``out``: output folder; ``duration`` s and ``size`` (w, h) px of the generated scene; ``seed`` of the scene;
    ``video``: write demo.mp4; ``mot15``: a MOT15 sequence folder to run instead of the generated scene."""

    out: Path = Path("bags/demo")
    duration: float = 20.0
    size: tuple[int, int] = (1280, 720)
    seed: int = 0
    video: bool = True
    mot15: Path | None = None


@dataclass(frozen=True)
class RunTrace:
    """What the recording of one run shows, per 1-based frame (frames in increasing order):

    ``latency_frames`` / ``latency_ms``: frames whose tracks were received, and the time from the player
    publishing the frame to the tracks' receive log time (ms); ``nearest_frames`` / ``nearest_m``: frames with at
    least one track placed in the world, and the distance (m) from base_link to the nearest of them: the track's
    world position (odom frame) minus the vehicle position of the bag's /odom at the frame's stamp. Both
    ``nearest_*`` are empty when no track carries a world position (calibration off)."""

    latency_frames: np.ndarray
    latency_ms: np.ndarray
    nearest_frames: np.ndarray
    nearest_m: np.ndarray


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
    from stmot_ros.core.config import preset as tracker_preset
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
        # odom_wait: a replay should interpolate every pose even on a loaded machine; the bag has /odom
        node_preset, tracker = "vehicle", ["-p", "preset:=vehicle", "-p", "odom_wait:=0.5"]
    else:
        from stmot_ros.bags.conversion import ConvertOptions, convert
        mot = opts.mot15
        bag = out / mot.name
        _say(f"1/5 converting {mot} -> {bag}")
        convert([mot], out, ConvertOptions(overwrite=True))
        node_preset, tracker = "default", ["-p", "preset:=default", "-p", "calibrate:=false"]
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
    trace = read_trace(rec, bag, report.frame_sent_ns)
    latency = trace.latency_ms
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
    plot_run(out / "demo.png", rows, seq.info.length, seq.info.frame_rate, trace,
             tracker_preset(node_preset).safe_distance)
    _say(f"done in {time.monotonic() - t_start:.0f} s ({report.frames} frames through the node): "
         f"{out}/ has {bag.name}/ (input bag), recorded/ (tracks bag), results/, metrics.json, "
         f"{'demo.mp4, ' if opts.video else ''}demo.png, node.log")
    return ev.combined


def read_trace(rec: Path, bag: Path, sent_ns: dict[tuple[int, int], int]) -> RunTrace:
    """Per-frame latency and nearest-track distance from the recording ``rec`` of ``/tracks`` and the input
    ``bag`` (its /odom); ``sent_ns`` maps each frame's header stamp (sec, nanosec) to the system time (ns) at which
    the player published the frame's first message."""
    from msg_adapters.common import NS_PER_S, header_ns
    from msg_adapters.geometry import odometry_pose
    from stmot_ros.bags import BagReader, topics as T

    with BagReader(rec) as reader:
        clock = reader.frame_clock()
        received: dict[tuple[int, int], int] = {}
        placed: dict[int, np.ndarray] = {}   # frame -> (K, 2) world positions (odom frame, m)
        for log_ns, msg in reader.messages("/tracks"):
            stamp = msg.header.stamp
            received[(int(stamp.sec), int(stamp.nanosec))] = log_ns
            xy = np.array([(d.results[0].pose.pose.position.x, d.results[0].pose.pose.position.y)
                           for d in msg.detections if d.results], dtype=np.float64).reshape(-1, 2)
            xy = xy[(xy != 0.0).any(axis=1)]  # a track without a world position keeps the identity pose
            if len(xy):
                placed[clock.frame(header_ns(msg))] = xy
    sent = sorted(k for k in sent_ns if k in received)
    lat_frames = np.array([clock.frame(s * NS_PER_S + n) for s, n in sent], dtype=np.int64)
    lat_ms = np.array([(received[k] - sent_ns[k]) / 1e6 for k in sent], dtype=np.float64)
    near_frames = np.array(sorted(placed), dtype=np.int64)
    near_m = np.zeros(0)
    if len(near_frames):
        with BagReader(bag) as reader:
            odom = np.array([(header_ns(m) - clock.start_ns, *odometry_pose(m)[:2]) for _, m in reader.messages(T.ODOM)],
                            dtype=np.float64).reshape(-1, 3)
        t = (near_frames - 1) * (NS_PER_S / clock.frame_rate)   # frame stamps, ns after frame 1
        ego = np.stack([np.interp(t, odom[:, 0], odom[:, 1]), np.interp(t, odom[:, 0], odom[:, 2])], axis=1)
        near_m = np.array([np.hypot(*(placed[int(k)] - e).T).min() for k, e in zip(near_frames, ego)])
    return RunTrace(lat_frames, lat_ms, near_frames, near_m)


def _video(seq, rows: np.ndarray, path: Path) -> None:  # type: ignore[no-untyped-def]
    """demo.mp4: each frame with its tracks (boxes, ids, 30-frame foot trails) and, bottom right, a bird's-eye
    view of the tracks placed in the world (vehicle frame: forward up) inside the 50 m circle."""
    import cv2

    from stmot_ros.core.calibration import world_positions_and_distances
    from stmot_ros.draw import draw_tracks, track_colour
    from stmot_ros.sidecar import load_sidecar

    side = load_sidecar(seq.info.path, seq.info.frame_rate)
    w, h = seq.info.width, seq.info.height
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), seq.info.frame_rate, (w, h))
    trails: dict[int, list[tuple[int, int]]] = {}
    inset = min(w, h) // 3
    scale = inset / 110.0  # metres -> pixels: the 50 m circle fits with margin
    for frame in seq.frames():
        cur = rows[rows[:, 0] == frame]
        img = draw_tracks(seq.read_image(frame), [(int(r[1]), r[2:6]) for r in cur])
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
            col = track_colour(tid)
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


def latency_scale(latency_ms: np.ndarray) -> float:
    """Upper limit (ms) of the latency axis: 1.5 times the 95th percentile, so that the steady state fills the
    panel and a few slow frames (start-up, a stall of the machine) do not flatten it; they are drawn at the
    edge and named in the title."""
    return 1.5 * float(np.percentile(latency_ms, 95)) if len(latency_ms) else 1.0


def _level(ax, value: float, label: str, colour: str, style: str) -> None:  # type: ignore[no-untyped-def]
    """A horizontal line at ``value`` across the panel, labelled beside its right end (off the curve)."""
    ax.axhline(value, color=colour, ls=style, lw=0.9)
    ax.annotate(label, (1.0, value), xycoords=("axes fraction", "data"), xytext=(4, 0), textcoords="offset points",
                va="center", fontsize=8)


def plot_run(path: Path, rows: np.ndarray, frames: int, frame_rate: float, trace: RunTrace,
             safe_distance: float) -> None:
    """demo.png (matplotlib, Agg): per frame, the live tracks (rows reported), the latency from image published
    to tracks received (ms), and, when tracks carry world positions, the distance of the nearest track (m) with
    the safe-distance circle (``safe_distance`` m). ``rows``: MOTChallenge rows (frame, id, ...) of the run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = 3 if len(trace.nearest_frames) else 2
    fig, axes = plt.subplots(panels, 1, figsize=(11, 2.6 * panels + 0.6), sharex=True, layout="constrained")
    x = np.arange(1, frames + 1)
    live = np.bincount(rows[:, 0].astype(int), minlength=frames + 1)[1:frames + 1] if len(rows) else np.zeros(frames)
    ax = axes[0]
    ax.step(x, live, where="mid", color="tab:blue", lw=1.2)
    ax.set_ylabel("tracks")
    ax.set_ylim(0, max(1, int(live.max()) + 1))
    ax.yaxis.get_major_locator().set_params(integer=True)
    ax.set_title(f"Live tracks per frame (mean {live.mean():.1f}, max {int(live.max())})", loc="left")

    ax = axes[1]
    lat_f, lat = trace.latency_frames, trace.latency_ms
    if len(lat):
        top = latency_scale(lat)
        p50, p99 = np.percentile(lat, [50, 99])
        ax.plot(lat_f, np.minimum(lat, top), color="tab:green", lw=1.0)
        for value, name, style in ((p50, "p50", "--"), (p99, "p99", ":")):
            if value <= top:  # a p99 among the outliers is in the title only
                _level(ax, value, f"{name} {value:.1f} ms", "0.35", style)
        high = lat > top
        ax.plot(lat_f[high], np.full(int(high.sum()), top), ls="none", marker="^", color="tab:red", ms=6)
        ax.set_ylim(0, top * 1.05)
        title = f"Latency, image published -> tracks received (p50 {p50:.1f} ms, p99 {p99:.1f} ms)"
        if high.any():
            worst = np.argsort(-lat[high])[:3]
            named = ", ".join(f"frame {lat_f[high][i]}: {lat[high][i]:.0f} ms" for i in sorted(worst))
            more = "" if high.sum() <= 3 else f" and {int(high.sum()) - 3} more"
            title += f"\n{int(high.sum())} above {top:.0f} ms, drawn at the edge: {named}{more}"
        ax.set_title(title, loc="left")
    else:
        ax.set_title("Latency: no frame's tracks were received", loc="left")
    ax.set_ylabel("ms")

    if panels == 3:
        ax = axes[2]
        near_f, near = trace.nearest_frames, trace.nearest_m
        gaps = np.concatenate([[False], np.diff(near_f) > 1])   # frames without a placed track: a break
        ax.plot(np.insert(near_f.astype(float), np.flatnonzero(gaps), np.nan),
                np.insert(near, np.flatnonzero(gaps), np.nan), color="tab:purple", lw=1.2)
        _level(ax, safe_distance, f"safe distance {safe_distance:g} m", "tab:orange", "--")
        ax.set_ylim(0, max(safe_distance, float(near.max())) * 1.1)
        ax.set_ylabel("m")
        ax.set_title("Nearest track: distance from the vehicle (track's world position - ego position from /odom)",
                     loc="left")
    for ax in axes:
        ax.grid(True, color="0.9")
        ax.set_xlim(1, max(frames, 2))
    axes[-1].set_xlabel(f"frame ({frame_rate:g} Hz)")
    fig.savefig(path, dpi=100)
    plt.close(fig)
