"""``stmot convert`` (with ``--bench``), ``stmot export``, ``stmot info`` and ``stmot reindex``: rosbag2 bags
made from MOTChallenge sequences or a KITTI tracking folder (:mod:`stmot_ros.kitti.bag`), and read back (a
topic as MOTChallenge rows, a summary, a record check, a rebuilt index), over :mod:`stmot_ros.bags`.

Each function takes the parsed arguments of its sub-command (:func:`stmot_ros.cli.build_parser`) and returns
the exit code; library errors propagate to :func:`stmot_ros.cli.main`, which prints them as one line.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from stmot_ros.cli import _given, _print_table, _write_json
from stmot_ros.errors import StmotError


def _convert_options(args: argparse.Namespace):
    from stmot_ros.bags import ConvertOptions, parse_start_time
    start = {} if args.start_time is None else {"start_ns": parse_start_time(args.start_time)}
    return ConvertOptions(
        raw=args.raw, camera_file=args.camera, odom_csv=args.odom, skip_bad_frames=args.skip_bad_frames,
        skip_bad_images=args.skip_bad_images, overwrite=args.overwrite, verify_images=args.verify_images,
        fsync=args.fsync, **start,
        **_given(args, hfov_deg="hfov", class_id="class_id", mount_height="mount_height", pitch_deg="pitch",
                 default_frame_rate="frame_rate"))


# convert's options that apply to MOTChallenge sequences only (dest -> flag): a KITTI folder refuses them
_MOT_ONLY = {"raw": "--raw", "camera": "--camera", "hfov": "--hfov", "class_id": "--class-id", "odom": "--odom",
             "mount_height": "--mount-height", "pitch": "--pitch", "skip_bad_frames": "--skip-bad-frames",
             "skip_bad_images": "--skip-bad-images", "verify_images": "--verify-images",
             "frame_rate": "--frame-rate", "bench": "--bench", "json": "--json"}


def _kitti_convert_root(paths: list[Path]) -> Path | None:
    """The KITTI tracking folder when ``paths`` is one folder holding ``calib/``, ``label_02/`` or ``poses/``
    (a KITTI folder without ``calib/`` then fails naming it, rather than as a MOTChallenge folder)."""
    if len(paths) != 1:
        return None
    p = paths[0]
    return p if any((p / d).is_dir() for d in ("calib", "label_02", "poses")) else None


class _Progress:
    """A progress bar per sequence and warnings printed above it, as the convert callbacks want them."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.bars: list = []

    def on_start(self, name: str, frames: int) -> None:
        from tqdm import tqdm
        self.close()
        self.bars.append(tqdm(total=frames, desc=name, unit="frame", disable=self.quiet, leave=False))

    def on_frame(self, _frame: int) -> None:
        self.bars[-1].update()

    def on_warning(self, text: str) -> None:
        from tqdm import tqdm
        tqdm.write(f"stmot convert: warning: {text}", file=sys.stderr)

    def close(self) -> None:
        while self.bars:
            self.bars.pop().close()


def cmd_convert(args: argparse.Namespace) -> int:
    from stmot_ros.commands.tracking import _no_kitti_options
    from stmot_ros.runtime import sigterm_raises_interrupt
    kitti = _kitti_convert_root(args.paths)
    if kitti is None:
        _no_kitti_options(args, "convert")
    else:
        values = {flag: getattr(args, dest) for dest, flag in _MOT_ONLY.items()}
        given = [flag for flag, v in values.items() if v is not None and v is not False]  # --pitch 0 too
        if given:
            raise StmotError(f"{', '.join(given)}: appl{'y' if len(given) > 1 else 'ies'} to MOTChallenge "
                             f"sequences only, not to the KITTI tracking folder {kitti}")
    options = _convert_options(args) if kitti is None else _kitti_options(args)
    if kitti is None and args.bench:
        return _bench_convert(args, options)
    if args.output is None:
        raise StmotError("convert: -o/--output is required (the folder that receives one bag per sequence)")
    progress = _Progress(args.quiet)
    callbacks = {"on_start": progress.on_start, "on_frame": progress.on_frame, "on_warning": progress.on_warning}
    try:
        with sigterm_raises_interrupt():  # the bag being written is removed, as on Ctrl-C
            if kitti is None:
                from stmot_ros.bags import convert
                results = convert(args.paths, args.output, options, **callbacks)
            else:
                from stmot_ros.kitti.bag import convert_kitti
                results = convert_kitti(kitti, args.output, options, sequences=args.sequences,
                                        detector=args.detector, image_size=args.image_size, **callbacks)
    finally:
        progress.close()
    _print_table(["sequence", "frames", "skipped", "messages", "MB", "s", "MB/s", "bag"],
                 [(r.sequence, r.frames, len(r.skipped), r.messages, r.mb, r.seconds, r.mb_per_s, str(r.bag))
                  for r in results], floatfmt=["", "", "", "", ".1f", ".2f", ".1f", ""])
    skipped = sum(len(r.skipped) for r in results)
    if skipped:
        flag = "--skip-bad-frames" if args.skip_bad_frames else "--skip-bad-images"
        print(f"stmot convert: {skipped} frame(s) skipped ({flag})", file=sys.stderr)
    return 0


def _kitti_options(args: argparse.Namespace):
    from stmot_ros.bags import parse_start_time
    from stmot_ros.kitti.bag import KittiBagOptions
    start = {} if args.start_time is None else {"start_ns": parse_start_time(args.start_time)}
    return KittiBagOptions(overwrite=args.overwrite, fsync=args.fsync, **start)


def _bench_convert(args: argparse.Namespace, options) -> int:
    from stmot_ros.bags.bench import bench_convert
    from stmot_ros.mot15 import find_sequences
    paths = find_sequences(args.paths)
    if args.output is not None:  # the folder the benchmark writes into, made as the conversion's -o would be
        args.output.mkdir(parents=True, exist_ok=True)
    results = {}
    rows = []
    for path in paths:
        b = bench_convert(path, rounds=args.rounds, workdir=args.output, options=options)
        results[b.sequence] = b.to_json()
        for mode in ("copy", "default", "raw"):
            m = getattr(b, mode)
            rows.append((b.sequence, f"{b.width}x{b.height}", mode, m.fps, m.mb_per_s, m.seconds * 1e3,
                         b.copy.seconds / m.seconds))
    _print_table(["sequence", "size", "mode", "frames/s", "MB/s", "ms", "vs copy"], rows,
                 floatfmt=["", "", "", ".0f", ".0f", ".1f", ".2f"])
    _write_json(args.json, results)
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from stmot_ros.bags import export_topic, parse_start_time
    res = export_topic(args.bag, args.topic, args.output, frame_rate=args.frame_rate,
                       start_ns=parse_start_time(args.start_time) if args.start_time is not None else None,
                       allow_incomplete=args.allow_incomplete)
    print(f"{res.topic}: {res.messages} messages -> {res.rows} rows in {res.path} "
          f"({res.clock.frame_rate:g} Hz, start {res.clock.start_ns} ns, from {res.clock.source})")
    for ident, num in res.remapped_ids.items():
        print(f"stmot export: warning: id {ident!r} is not an integer; written as {num}", file=sys.stderr)
    if res.incomplete is not None:
        print(f"stmot export: warning: {args.bag} is an incomplete recording ({res.incomplete.reason}): "
              f"{res.incomplete.counts()}; marked in {res.path}.incomplete for stmot eval", file=sys.stderr)
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    from stmot_ros.bags import bag_info
    if args.check:
        from stmot_ros.bags.check import check_bag
        results = check_bag(args.bag)
        for r in results:
            print(r.line())
        return 0 if all(r.problem is None for r in results) else 2
    info = bag_info(args.bag)
    sys.stdout.write(info.format())
    for text in info.notes:
        print(f"stmot info: warning: {text}", file=sys.stderr)
    return 0


def cmd_reindex(args: argparse.Namespace) -> int:
    from stmot_ros.bags.reindex import reindex
    res = reindex(args.bag, args.output)
    for line in res.lines():
        print(line)
    return 0
