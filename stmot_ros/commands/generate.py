"""``stmot synth`` and ``stmot demo``: generated input, a synthetic driving bag (with its MOTChallenge folder)
from :mod:`stmot_ros.synth`, and the whole pipeline on such a drive (or a MOT15 sequence) through the node,
from :mod:`stmot_ros.demo`.

Each function takes the parsed arguments of its sub-command (:func:`stmot_ros.cli.build_parser`) and returns
the exit code; library errors propagate to :func:`stmot_ros.cli.main`, which prints them as one line.
"""
from __future__ import annotations

import argparse
import sys

from stmot_ros.cli import _given, _parse_sets, _print_table


def cmd_synth(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from stmot_ros.runtime import sigterm_raises_interrupt
    from stmot_ros.synth import generate, preset
    changes = _parse_sets(args.set)
    changes.update(_given(args, seed="seed", duration="duration", fps="fps"))
    if args.size is not None:
        changes["width"], changes["height"] = args.size
    if args.no_images:
        changes["images"] = False
    if args.raw:
        changes["raw"] = True
    if args.mot_images is not None:
        changes["mot_images"] = args.mot_images
    name = args.output.name
    options = preset(args.preset, name=changes.pop("name", name), **changes)
    bar = tqdm(total=options.frames, desc=name, unit="frame", disable=args.quiet, leave=False)

    try:
        with sigterm_raises_interrupt():  # the outputs being written are removed, as on Ctrl-C
            res = generate(options, args.output, overwrite=args.overwrite, on_frame=lambda _k: bar.update())
    finally:
        bar.close()
    _print_table(["frames", "messages", "gt rows", "det rows", "s", "frames/s", "outputs"],
                 [(res.frames, sum(res.topics.values()), res.gt_rows, res.det_rows, res.seconds, res.fps,
                   f"{res.bag}  {res.mot_dir}")], floatfmt=["", "", "", "", ".2f", ".1f", ""])
    for note in res.notes:
        print(f"stmot synth: note: {note}", file=sys.stderr)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from stmot_ros.demo import DemoOptions, run_demo
    run_demo(DemoOptions(video=not args.no_video, mot15=args.mot15,
                         **_given(args, out="output", duration="duration", size="size", seed="seed")))
    return 0
