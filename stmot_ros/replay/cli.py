"""``stmot replay BAG [options]``: play a bag (rosbag2 MCAP or SQLite 3, or ROS 1) over ROS 2, optionally recording.

    stmot replay BAG                                   # every topic, recorded timing and QoS
    stmot replay BAG --lockstep --record rec           # frame by frame through the node, recording /tracks
    stmot replay BAG --rate 1 --record rec             # recorded timing, recording /tracks
    stmot replay BAG --rate 0 --wait-for-subscribers 1 # as fast as the subscribers take it, nothing lost
    stmot replay BAG --topics /camera/image_raw --remap /camera/image_raw:=/image --clock 100 --loop

This module is a thin layer over :func:`stmot_ros.replay.player.play`. ``add_parser(subparsers)`` adds the
``replay`` sub-command to ``stmot``; ``run(args)`` runs it and returns the exit code (0 done or stopped by the
user; a :class:`ReplayError` propagates, which ``stmot`` reports with exit code 2: a bad bag or option, a
timeout, the node gone; :func:`main` does the same on its own: ``python -m stmot_ros.replay.cli BAG ...``).

Signals: SIGINT and SIGTERM are the user's choice to stop, so they end the command with exit code 0 and one line
``stmot replay: interrupted by SIGINT after K of N frames`` (and where the recording is) on stderr. The first
one stops the playback where it is (start-up, waiting for the node, playing, recording): a recording is closed
into a valid bag marked incomplete (``stmot.complete: "false"``, reason ``interrupted``) and the summary is
printed. A second one (of either) raises ``KeyboardInterrupt`` at once, which ends the command the same way
without the summary; from the start of :func:`run` to its end, SIGTERM does what SIGINT does
(:func:`stmot_ros.runtime.sigterm_raises_interrupt`) outside the playback too.
Before ROS starts, ``FASTRTPS_DEFAULT_PROFILES_FILE`` is pointed at ``config/fastdds_shm.xml`` unless a
profile file is already set (``--no-shm-profile`` leaves it unset), and ``--prefault-mb`` of heap memory is
written once (see :func:`stmot_ros.runtime.prefault_heap`).
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from pathlib import Path
from typing import Any, Sequence

from stmot_ros.errors import StmotError
from stmot_ros.replay.errors import ReplayError
from stmot_ros.replay.notices import say
from stmot_ros.runtime import PREFAULT_DEFAULT_MB, PREFAULT_MAX_BYTES, prefault_heap, reuse_large_buffers, \
    sigterm_raises_interrupt

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def configure_parser(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``replay`` arguments to ``p``."""
    p.add_argument("bag", type=Path, help="rosbag2 folder (metadata.yaml + .mcap/.db3), a .mcap or .db3 file, or a "
                                          "ROS 1 .bag file")
    g = p.add_argument_group("what to play")
    g.add_argument("--topics", nargs="+", default=[], metavar="TOPIC", help="play only these bag topics")
    g.add_argument("--remap", action="append", default=[], metavar="OLD:=NEW",
                   help="publish bag topic OLD as NEW (may repeat)")
    g.add_argument("--start-offset", type=float, default=0.0, metavar="SECONDS",
                   help="start this many seconds after the bag's first message")
    g.add_argument("--skip-unknown-types", action="store_true",
                   help="leave out (with a warning) topics whose message type is not installed, instead of failing")
    g.add_argument("--loop", action="store_true",
                   help="play again from the start until stopped (the same stamps each pass, as ros2 bag play "
                        "--loop: the node resets its tracker at each new pass)")
    g.add_argument("--max-loops", type=int, default=None, metavar="N", help="with --loop: stop after N passes")
    g = p.add_argument_group("timing")
    g.add_argument("--rate", type=float, default=1.0,
                   help="speed factor of the recorded timing; 0 = as fast as the subscribers take it "
                        "(reliable, at most --window unacknowledged messages per topic)")
    g.add_argument("--window", type=int, default=4, help="in-flight messages per topic with --rate 0 / --lockstep")
    g.add_argument("--ack-timeout", type=float, default=30.0, metavar="SECONDS",
                   help="longest wait for subscribers to acknowledge a window")
    g.add_argument("--clock", nargs="?", type=float, const=40.0, default=None, metavar="HZ",
                   help="publish /clock (rosgraph_msgs/Clock) with the bag time, at HZ (default 40) with "
                        "--rate > 0, before each new log time with --rate 0")
    g = p.add_argument_group("lockstep: wait for each frame's output before the next frame")
    g.add_argument("--lockstep", action="store_true", help="enable lockstep playback")
    g.add_argument("--lockstep-topic", default=None, metavar="TOPIC",
                   help="bag topic whose header stamps define the frames (default /camera/image_raw or "
                        "/camera/image_raw/compressed, whichever the bag has)")
    g.add_argument("--lockstep-output", default="/tracks", metavar="TOPIC",
                   help="topic whose message with the frame's header stamp ends the frame (default /tracks)")
    g.add_argument("--lockstep-output-type", default=None, metavar="TYPE",
                   help="type of the output topic (default: as its publishers announce it)")
    g.add_argument("--lockstep-timeout", type=float, default=10.0, metavar="SECONDS",
                   help="longest wait for one frame's output")
    g.add_argument("--lockstep-ahead", type=int, default=None, metavar="N",
                   help="publish up to N frames beyond the last frame whose output arrived: at least the node's "
                        "output_lag; one more pipelines (default: the output node's output_lag parameter, "
                        "0 when it has none)")
    g = p.add_argument_group("matching")
    g.add_argument("--wait-for-subscribers", type=int, default=0, metavar="N",
                   help="before publishing, wait until each played topic that some node subscribes to (or each of "
                        "--wait-topics) has N matched subscriptions (with --lockstep or --record the player "
                        "already waits for the topics the node producing the output subscribes to)")
    g.add_argument("--wait-topics", nargs="+", default=[], metavar="TOPIC",
                   help="published topics that --wait-for-subscribers applies to (default: all played topics; "
                        "/clock may be named too)")
    g.add_argument("--wait-timeout", type=float, default=30.0, metavar="SECONDS",
                   help="longest wait for subscribers, and for publishers of recorded / lockstep topics")
    g = p.add_argument_group("recording")
    g.add_argument("--record", type=Path, default=None, metavar="OUT_BAG",
                   help="record --record-topics into this new rosbag2 MCAP bag while playing")
    g.add_argument("--record-topics", nargs="+", default=[], metavar="TOPIC",
                   help="topics to record (default: the lockstep output topic, /tracks)")
    g.add_argument("--record-log-time", choices=["receive", "header"], default="receive",
                   help="log time of recorded messages: reception time (default, as rosbag2) or header stamp")
    g.add_argument("--record-idle", type=float, default=1.0, metavar="SECONDS",
                   help="after the playback, keep recording until the recorded topics are quiet this long")
    g.add_argument("--overwrite", action="store_true", help="replace an existing OUT_BAG")
    g = p.add_argument_group("output")
    g.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary")
    g.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: when stderr is a terminal)")
    g.add_argument("--summary-json", type=Path, default=None, metavar="FILE",
                   help="also write the summary as JSON here")
    g.add_argument("--no-shm-profile", action="store_true",
                   help="do not set FASTRTPS_DEFAULT_PROFILES_FILE to config/fastdds_shm.xml")
    g.add_argument("--prefault-mb", type=int, default=PREFAULT_DEFAULT_MB, metavar="MB",
                   help=f"heap memory written once before playing, so that the first large images do not wait "
                        f"for fresh memory pages (0: off; at most {PREFAULT_MAX_BYTES >> 20}; default "
                        f"{PREFAULT_DEFAULT_MB})")
    p.set_defaults(func=run)
    return p


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``replay`` to the sub-commands of ``stmot`` (``subparsers`` = ``parser.add_subparsers()``)."""
    p = subparsers.add_parser("replay", help="play a rosbag2 MCAP bag over ROS 2 (optionally record topics)",
                              description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    return configure_parser(p)


def options_from_args(args: argparse.Namespace) -> Any:
    """The :class:`PlayOptions` of parsed arguments."""
    from stmot_ros.replay.bag import parse_remaps
    from stmot_ros.replay.player import PlayOptions

    progress = args.progress if args.progress is not None else (not args.quiet and sys.stderr.isatty())
    return PlayOptions(
        rate=args.rate, topics=tuple(args.topics), remap=parse_remaps(args.remap), loop=args.loop,
        max_loops=args.max_loops, start_offset=args.start_offset, clock_hz=args.clock,
        wait_for_subscribers=args.wait_for_subscribers, wait_topics=tuple(args.wait_topics),
        wait_timeout=args.wait_timeout, window=args.window, ack_timeout=args.ack_timeout,
        lockstep=args.lockstep, lockstep_topic=args.lockstep_topic, lockstep_output=args.lockstep_output,
        lockstep_output_type=args.lockstep_output_type, lockstep_timeout=args.lockstep_timeout,
        lockstep_ahead=args.lockstep_ahead,
        record=args.record, record_topics=tuple(args.record_topics), record_log_time=args.record_log_time,
        record_idle=args.record_idle, overwrite=args.overwrite, progress=bool(progress) and not args.quiet,
        skip_unknown_types=args.skip_unknown_types, shm_profile=not args.no_shm_profile)


def run(args: argparse.Namespace) -> int:
    """Run ``stmot replay`` with parsed arguments; returns the exit code (see the module doc)."""
    in_main = threading.current_thread() is threading.main_thread()
    if not in_main:  # signal handlers can only be set from the main thread
        return _run(args, in_main)
    try:
        with sigterm_raises_interrupt():
            return _run(args, in_main)
    except KeyboardInterrupt:
        say("interrupted: stopped at once (a recording, if one was open, is closed and marked incomplete)")
        return 0


def _run(args: argparse.Namespace, in_main: bool) -> int:
    stop = threading.Event()
    received: list[int] = []

    def on_signal(signum: int, _frame: Any) -> None:
        if stop.is_set():  # a second signal: the waits did not end soon enough for the user
            raise KeyboardInterrupt
        received.append(signum)
        stop.set()

    # a stop event rather than an exception: every wait of the player ends on it, and the recording is closed
    # with the node still alive; an exception raised in the middle of an rclpy call could leave it half-done.
    # Set first: a signal during the imports and the prefault below then stops the playback at its first wait
    previous = {s: signal.signal(s, on_signal) for s in STOP_SIGNALS} if in_main else {}
    try:
        from stmot_ros.replay.player import play

        # bad options fail here, a bad bag in play(), both before ROS starts; play() then points
        # FASTRTPS_DEFAULT_PROFILES_FILE at the SHM profile (unless set, or --no-shm-profile) before rclpy.init
        options = options_from_args(args)
        if not 0 <= args.prefault_mb <= PREFAULT_MAX_BYTES >> 20:
            raise ReplayError(f"--prefault-mb {args.prefault_mb}: expected 0 to {PREFAULT_MAX_BYTES >> 20}")
        if args.prefault_mb and reuse_large_buffers():  # a process-wide setting: here, not in the library's play()
            prefault_heap(args.prefault_mb << 20)
        report = play(args.bag, options, stop=stop)
    except ReplayError as exc:
        if not received or str(exc).startswith("record:"):  # a recording that failed is an error, stop or not
            raise
        say(f"interrupted by {signal.Signals(received[0]).name}: {exc}")  # the user's stop ended a wait in error
        return 0
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
    if not args.quiet:
        print(report.summary(), flush=True)
    if args.summary_json is not None:
        args.summary_json.parent.mkdir(parents=True, exist_ok=True)
        args.summary_json.write_text(json.dumps(report.to_json(), indent=2) + "\n", encoding="utf-8")
    if received or report.interrupted:
        how = f" by {signal.Signals(received[0]).name}" if received else ""
        kept = (f"; the recording {report.record_path} is kept, marked incomplete"
                if report.record_path is not None else "; nothing was recorded" if options.record else "")
        say(f"interrupted{how} after {report.progress_text()}{kept}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m stmot_ros.replay.cli``: the same as ``stmot replay`` (errors: message on stderr, exit 2)."""
    parser = configure_parser(argparse.ArgumentParser(prog="stmot replay", description=__doc__.split("\n\n")[0]))
    args = parser.parse_args(argv)
    try:
        return run(args)
    except StmotError as exc:
        print(f"stmot replay: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # before run() set its handlers: the user stopped it
        print("stmot replay: interrupted", file=sys.stderr)
        return 0


if __name__ == "__main__":
    sys.exit(main())
