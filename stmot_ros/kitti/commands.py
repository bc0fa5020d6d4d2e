"""``stmot track`` and ``stmot eval`` on a KITTI tracking folder (the parts of the commands that differ from
MOTChallenge; :mod:`stmot_ros.commands.tracking` chooses them when the path is a KITTI root)."""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from stmot_ros.core.config import TrackerConfig
from stmot_ros.core.track import TrackExit

__all__ = ["track_kitti", "eval_kitti"]


def track_kitti(root: Path, args: argparse.Namespace, cfg: TrackerConfig,
                print_table: Callable[[Sequence[str], list[tuple[Any, ...]]], None]) -> int:
    """Track the sequences of ``root`` (``--sequences``, default all) and write ``OUT/<seq>.txt`` KITTI results
    (and with ``--exits`` ``OUT/<seq>.exits.csv``, :mod:`stmot_ros.exits`)."""
    from tqdm import tqdm

    from stmot_ros.bags.completeness import remove_sidecar
    from stmot_ros.exits import exits_path, write_exits
    from stmot_ros.kitti.dataset import find_kitti_sequences
    from stmot_ros.kitti.results import write_kitti_results
    from stmot_ros.kitti.tracking import track_kitti_sequence
    from stmot_ros.runner import prepare_output, results_path
    seqs = find_kitti_sequences(root, args.sequences, detector=args.detector, image_size=args.image_size)
    prepare_output(args.output)
    summary = []
    for seq in seqs:
        path = results_path(args.output, seq.name)
        exits_file = exits_path(args.output, seq.name) if args.exits else None
        exits: list[tuple[int, TrackExit]] = []
        with tqdm(total=seq.num_frames, desc=seq.name, unit="frame", disable=args.quiet, leave=False) as bar:
            tracks = track_kitti_sequence(seq, cfg, on_frame=lambda _k: bar.update(), exits=exits)
        write_kitti_results(path, tracks)
        remove_sidecar(path)  # whole results: an incomplete marker of earlier ones does not apply
        if exits_file is not None:
            write_exits(exits_file, exits)
            if seq.poses is None:
                print(f"stmot track: warning: sequence {seq.name}: no poses/{seq.name}.txt, so no world placement "
                      f"and no exits ({exits_file.name} has the header alone)", file=sys.stderr)
        summary.append((seq.name, seq.num_frames, len(tracks.frames), str(path)))
    print_table(["sequence", "frames", "boxes", "output"], summary)
    return 0


def eval_kitti(root: Path, args: argparse.Namespace) -> Any:
    """Score ``--results`` against ``root``'s ``label_02`` with TrackEval's Kitti2DBox (car, pedestrian)."""
    from stmot_ros.kitti.evaluate import evaluate_kitti_folder
    return evaluate_kitti_folder(root, args.results, sequences=args.sequences)
