"""``stmot track``, ``stmot eval`` and ``stmot bench``: the tracker on MOTChallenge sequences (or a KITTI
tracking folder, handed to :mod:`stmot_ros.kitti.commands`), its scores and its speed.

Each function takes the parsed arguments of its sub-command (:func:`stmot_ros.cli.build_parser`) and returns
the exit code; library errors propagate to :func:`stmot_ros.cli.main`, which prints them as one line.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

from stmot_ros.cli import _config, _given, _print_table, _write_json, default_mot15
from stmot_ros.errors import StmotError


def cmd_track(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from stmot_ros.mot15 import DEFAULT_FRAME_RATE, MOTSequence, find_sequences
    from stmot_ros.exits import exits_path
    from stmot_ros.runner import prepare_output, results_path, save_run, track_sequence
    cfg = _config(args)
    kitti = _kitti_root(args.paths)
    if kitti is not None:
        from stmot_ros.kitti.commands import track_kitti
        return track_kitti(kitti, args, cfg, _print_table)
    _no_kitti_options(args, "track")
    paths = find_sequences(args.paths)
    prepare_output(args.output)  # a bad -o fails before any tracking
    summary = []
    bad_images = 0

    def on_bad_image(frame: int, reason: str) -> None:
        tqdm.write(f"stmot track: warning: frame {frame}: {reason}; tracked without image features",
                   file=sys.stderr)

    for path in paths:
        seq = MOTSequence.open(path, **_given(args, default_frame_rate="frame_rate"))
        if seq.info.frame_rate_assumed:
            print(f"stmot track: warning: {path / 'seqinfo.ini'} is missing: size and length from the images, "
                  f"frame rate assumed {DEFAULT_FRAME_RATE:g} Hz (--frame-rate sets it)", file=sys.stderr)
        results_path(args.output, seq.info.name)  # a folder in the way fails before tracking
        if args.exits:
            exits_path(args.output, seq.info.name)
        with tqdm(total=len(seq.frames()), desc=seq.info.name, unit="frame", disable=args.quiet,
                  leave=False) as bar:
            run = track_sequence(seq, cfg, on_frame=lambda _f: bar.update(),
                                 skip_bad_images=args.skip_bad_images, on_bad_image=on_bad_image)
        out = save_run(run, args.output, exits=args.exits)
        if args.exits and not run.calibrated:
            print(f"stmot track: warning: {path}: no calibration sidecar, so no world placement and no exits "
                  f"({seq.info.name}.exits.csv has the header alone)", file=sys.stderr)
        bad_images += len(run.bad_images)
        summary.append((run.name, run.frames, len(run.rows), run.fps, str(out)))
    _print_table(["sequence", "frames", "boxes", "tracker fps", "output"], summary)
    if bad_images:
        print(f"stmot track: {bad_images} truncated or corrupt image(s) tracked without image features "
              "(--skip-bad-images)", file=sys.stderr)
    return 0


def _kitti_root(paths: Sequence[Path]) -> Path | None:
    """The KITTI tracking folder when ``paths`` is one (``label_02/``, ``calib/``, ...), else None."""
    from stmot_ros.kitti.dataset import is_kitti_root
    return paths[0] if len(paths) == 1 and is_kitti_root(paths[0]) else None


def _no_kitti_options(args: argparse.Namespace, command: str) -> None:
    for name in ("sequences", "detector", "image_size"):
        if getattr(args, name, None) is not None:
            raise StmotError(f"--{name.replace('_', '-')} applies to a KITTI tracking folder only "
                             f"(label_02/, calib/, ...), not to the MOTChallenge path(s) given to {command}")


def cmd_eval(args: argparse.Namespace) -> int:
    from stmot_ros.evaluation import evaluate_folders
    kitti = _kitti_root(args.gt)
    if kitti is not None:
        from stmot_ros.kitti.commands import eval_kitti
        report = eval_kitti(kitti, args)
        print(report.table())
        _write_json(args.json, report.to_json())
        return 0
    _no_kitti_options(args, "eval")
    report = evaluate_folders(args.gt, args.results, allow_incomplete=args.allow_incomplete)
    for text in report.warnings:
        print(f"stmot eval: warning: {text}", file=sys.stderr)
    print(report.table())
    _write_json(args.json, report.to_json())
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from stmot_ros.core.tracker import STAGES
    from stmot_ros.mot15 import MOTSequence, find_sequences
    from stmot_ros.runner import bench_sequence
    cfg = _config(args)
    paths = args.paths or [default_mot15()]
    results = {}
    rows = []
    for path in find_sequences(paths):
        seq = MOTSequence.open(path)
        res = bench_sequence(seq, cfg, repeats=args.repeats)
        results[seq.info.name] = res.to_json()
        rows.append([seq.info.name, f"{seq.info.width}x{seq.info.height}", res.fps, res.fps_config,
                     res.fps_no_features, *(res.stages_ms[s] for s in STAGES)])
    _print_table(["sequence", "size", "fps all features", "fps config", "fps no features",
                  *(f"{s} ms" for s in STAGES)], rows, floatfmt=[".1f"] * 5 + [".2f"] * len(STAGES))
    _write_json(args.json, results)
    return 0
