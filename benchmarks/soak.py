"""Soak of stmot_node and the player over real DDS (benchmark, not a test).

    .venv/bin/python benchmarks/soak.py [--minutes 10] [--bag BAG | --source mot15|synth] [--json F]

The node (``python -m stmot_ros.node.node``, as ``test/node/harness.py`` starts it, ``-p reliable:=true`` as the
README says for the recorded rate; ``--ros-arg`` adds more) and ``stmot replay BAG --loop --rate 1`` run in
processes of their own for ``--minutes``; this process subscribes to ``/tracks`` and ``/diagnostics``. Every
``--sample`` s (10) it reads the resident memory (RSS) of both processes (psutil when installed, else
``VmRSS`` of ``/proc/PID/status``). At the end the player is stopped with SIGINT (it must exit 0), then the
node. Reported:

* frames published (the player's summary: messages on its frame topic) against ``/tracks`` messages received
  (the node answers every frame, also with no tracks, so the difference is frames dropped on the way);
* the node's ``/diagnostics`` statuses by level (OK / WARN / ERROR / STALE), with the first messages of each
  level that is not OK;
* RSS of node and player: first sample, the sample after the warm-up (``--warmup`` s, 60), last, max, and the
  growth from the warm-up to the end (MB and MB per minute).

The bag (default): MOT15 TUD-Stadtmitte converted with ``stmot convert`` (``--source mot15``, MOT15 found as
the tests find it), else a generated drive (``stmot synth``, ``--source synth``, also when MOT15 is absent).
``--loop`` replays the same stamps on each pass, as ``ros2 bag play --loop`` does: the node sees time go back
at each new pass and resets its tracker (docs/node.md). DDS stays on this machine: the ROS environment
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, a claimed ``ROS_DOMAIN_ID``) is set before anything starts.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from test.node.harness import stop_process  # noqa: E402
from test.ros_env import DomainClaim, claim_domain, ros_environ  # noqa: E402

LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
MB = 1 << 20


def rss_bytes(pid: int) -> int | None:
    """Resident memory of process ``pid`` in bytes (None once it is gone)."""
    try:
        import psutil
    except ImportError:
        psutil = None
    if psutil is not None:
        try:
            return int(psutil.Process(pid).memory_info().rss)
        except psutil.Error:
            return None
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024  # kB
    except OSError:
        return None
    return None


def stmot(*args: str, env: dict[str, str] | None = None) -> None:
    proc = subprocess.run([sys.executable, "-m", "stmot_ros.cli", *args], cwd=REPO, env=env, capture_output=True,
                          text=True)
    if proc.returncode:
        raise SystemExit(f"soak: stmot {' '.join(args)} failed ({proc.returncode}): {proc.stderr.strip()}")


def prepare_bag(args: argparse.Namespace, work: Path) -> Path:
    """The bag to play: ``--bag``, else TUD-Stadtmitte converted, else a generated drive."""
    if args.bag is not None:
        return args.bag
    if args.source == "mot15":
        from stmot_ros.cli import default_mot15
        from stmot_ros.errors import StmotError
        try:
            seq = default_mot15() / args.seq
        except StmotError:
            seq = None
        if seq is not None and seq.is_dir():
            stmot("convert", str(seq), "-o", str(work / "bags"), "-q")
            return work / "bags" / args.seq
        print(f"soak: MOT15 {args.seq} not found: playing a generated drive", file=sys.stderr)
    stmot("synth", "-o", str(work / "bags" / "drive"), "-q")
    return work / "bags" / "drive"


class Monitor:
    """This process's node: counts /tracks messages and the node's /diagnostics statuses by level."""

    def __init__(self, ctx: Any) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from vision_msgs.msg import Detection2DArray

        import rclpy

        self.node = rclpy.create_node("stmot_soak_monitor", context=ctx)
        self.tracks = 0
        self.levels: Counter[str] = Counter()
        self.examples: dict[str, list[str]] = {}
        self._lock = threading.Lock()
        self.tracks_sub = self.node.create_subscription(
            Detection2DArray, "/tracks", self._on_tracks, QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE),
            raw=True)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 50)
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.1)

    def _on_tracks(self, _raw: bytes) -> None:
        with self._lock:
            self.tracks += 1

    def _on_diagnostics(self, msg: Any) -> None:
        with self._lock:
            for status in msg.status:
                raw = status.level  # a ROS byte: bytes of length 1 in rclpy
                code = raw[0] if isinstance(raw, (bytes, bytearray)) else int(raw)
                level = LEVELS.get(code, str(code))
                self.levels[level] += 1
                if level != "OK" and len(self.examples.setdefault(level, [])) < 5:
                    self.examples[level].append(f"{status.name}: {status.message}")

    def wait_for_node(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while self.tracks_sub.get_publisher_count() < 1:
            if time.monotonic() > deadline:
                raise SystemExit(f"soak: no node publishing /tracks within {timeout:.0f} s")
            time.sleep(0.05)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.executor.remove_node(self.node)
        self.executor.shutdown()
        self.node.destroy_node()


def start_node(claim: DomainClaim, ros_args: list[str], log: Path) -> subprocess.Popen:
    out = open(log, "wb")  # noqa: SIM115 - closed with the process in main()
    return subprocess.Popen([sys.executable, "-m", "stmot_ros.node.node", "--ros-args", *ros_args], cwd=REPO,
                            env=claim.env(), stdout=out, stderr=subprocess.STDOUT)


def rss_figures(samples: list[dict[str, Any]], key: str, warmup_s: float) -> dict[str, float | None]:
    values = [(s["t_s"], s[key]) for s in samples if s[key] is not None]
    if not values:
        return {"first_mb": None, "after_warmup_mb": None, "last_mb": None, "max_mb": None, "growth_mb": None,
                "growth_mb_per_min": None}
    warm = next(((t, v) for t, v in values if t >= warmup_s), values[-1])
    (t_last, last) = values[-1]
    minutes = (t_last - warm[0]) / 60
    return {"first_mb": values[0][1], "after_warmup_mb": warm[1], "last_mb": last,
            "max_mb": max(v for _, v in values), "growth_mb": last - warm[1],
            "growth_mb_per_min": (last - warm[1]) / minutes if minutes > 0 else None}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=10.0, help="playback time (default 10)")
    ap.add_argument("--bag", type=Path, default=None, help="bag to loop (default: see --source)")
    ap.add_argument("--source", choices=["mot15", "synth"], default="mot15", help="the default bag's source")
    ap.add_argument("--seq", default="TUD-Stadtmitte", help="MOT15 sequence for --source mot15")
    ap.add_argument("--sample", type=float, default=10.0, metavar="S", help="RSS sampling period (default 10 s)")
    ap.add_argument("--warmup", type=float, default=60.0, metavar="S",
                    help="RSS growth is measured from the first sample after this (default 60 s)")
    ap.add_argument("--ros-arg", action="append", default=[], metavar="ARG",
                    help="extra node argument after --ros-args (may repeat, e.g. --ros-arg=-p --ros-arg=x:=1)")
    ap.add_argument("--json", type=Path, default=None, help="also write the figures here")
    args = ap.parse_args()
    from tabulate import tabulate

    with tempfile.TemporaryDirectory(prefix="stmot-soak-") as tmp, claim_domain() as claim, \
            ros_environ(claim.domain_id):  # DDS on this machine, on a domain of its own, before anything starts
        work = Path(tmp)
        bag = prepare_bag(args, work)
        node = start_node(claim, ["-p", "reliable:=true", *args.ros_arg], work / "node.log")
        import rclpy
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=claim.domain_id)
        monitor = Monitor(ctx)
        player = None
        samples: list[dict[str, Any]] = []
        try:
            monitor.wait_for_node(120.0)
            summary = work / "summary.json"
            player_err = open(work / "player.err", "w")  # noqa: SIM115
            player = subprocess.Popen(
                [sys.executable, "-m", "stmot_ros.cli", "replay", str(bag), "--loop", "--rate", "1",
                 "--wait-for-subscribers", "1", "-q", "--summary-json", str(summary)],
                cwd=REPO, env=claim.env(), stdout=subprocess.DEVNULL, stderr=player_err)
            t0 = time.monotonic()
            end = t0 + args.minutes * 60
            while True:
                now = time.monotonic()
                samples.append({"t_s": round(now - t0, 1), "node_mb": _mb(rss_bytes(node.pid)),
                                "player_mb": _mb(rss_bytes(player.pid)), "tracks": monitor.tracks})
                print(f"soak: {samples[-1]}", file=sys.stderr, flush=True)
                if now >= end or node.poll() is not None or player.poll() is not None:
                    break
                time.sleep(min(args.sample, max(0.0, end - now)))  # the sampling period (a benchmark, not a test)
            player_rc = stop_process(player, 30.0)
            player_err.close()
            received_before_stop = monitor.tracks
            # the last frames' tracks: until /tracks is quiet for a second (bounded)
            quiet_until = time.monotonic() + 10.0
            last, since = monitor.tracks, time.monotonic()
            while time.monotonic() < quiet_until and time.monotonic() - since < 1.0:
                time.sleep(0.05)
                if monitor.tracks != last:
                    last, since = monitor.tracks, time.monotonic()
            node_rc = stop_process(node, 30.0)
        finally:
            if player is not None and player.poll() is None:
                player.kill()
            if node.poll() is None:
                node.kill()
            monitor.close()
            ctx.try_shutdown()
        report = json.loads(summary.read_text()) if summary.is_file() else {}
        frame_topic = next((t for t in ("/camera/image_raw/compressed", "/camera/image_raw")
                            if t in report.get("published", {})), None)
        published = report.get("published", {}).get(frame_topic, 0) if frame_topic else 0
        figures = {
            "bag": str(bag), "minutes": args.minutes, "frame_topic": frame_topic, "passes": report.get("loops"),
            "frames_published": published, "tracks_received": monitor.tracks,
            "tracks_received_before_stop": received_before_stop,
            "drops": published - monitor.tracks if published else None,
            "diagnostics": dict(monitor.levels), "diagnostics_examples": monitor.examples,
            "node": rss_figures(samples, "node_mb", args.warmup),
            "player": rss_figures(samples, "player_mb", args.warmup),
            "player_exit": player_rc, "node_exit": node_rc, "player_stderr": (work / "player.err").read_text()[-2000:],
            "samples": samples,
        }
    print(tabulate([(s["t_s"], s["node_mb"], s["player_mb"], s["tracks"]) for s in samples],
                   headers=["t (s)", "node RSS (MB)", "player RSS (MB)", "/tracks so far"], floatfmt=".1f"))
    print()
    rows = [("bag", figures["bag"]), ("passes", figures["passes"]),
            ("frames published", figures["frames_published"]), ("/tracks received", figures["tracks_received"]),
            ("drops", figures["drops"]),
            *((f"diagnostics {lvl}", figures["diagnostics"].get(lvl, 0)) for lvl in LEVELS.values()),
            *((f"{who} RSS {k}", _fmt(v)) for who in ("node", "player") for k, v in figures[who].items()),
            ("player exit code", player_rc), ("node exit code", node_rc)]
    print(tabulate(rows, headers=["", "value"], disable_numparse=True))
    for level, lines in monitor.examples.items():
        for line in lines:
            print(f"diagnostics {level}: {line}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=1) + "\n")
    return 0


def _mb(n: int | None) -> float | None:
    return None if n is None else round(n / MB, 1)


def _fmt(v: float | None) -> str:
    return "-" if v is None else f"{v:.1f}"


if __name__ == "__main__":
    sys.exit(main())
