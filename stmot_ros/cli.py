"""``stmot``: one command line with subcommands (a thin layer over the library functions).

    stmot track PATH... -o OUT_DIR [--config YAML] [--preset paper|default]
    stmot eval --gt PATH... --results OUT_DIR [--json FILE]
    stmot bench [PATH...] [--json FILE]
    stmot demo                       # the README's main command (tracks and scores the shared TUD-Campus)
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Sequence

from stmot_ros.errors import StmotError


def _add_config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, help="YAML file of tracker settings (on top of the preset)")
    p.add_argument("--preset", default="default", choices=["default", "paper"], help="base settings")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one tracker setting (YAML value), may repeat")


def _config(args: argparse.Namespace):
    import yaml

    from stmot_ros.core.config import load_config
    cfg = load_config(args.config, base=args.preset)
    changes = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            raise StmotError(f"--set {item!r}: expected KEY=VALUE")
        changes[key.strip()] = yaml.safe_load(value)
    return cfg.replace(**changes) if changes else cfg


def default_mot15() -> Path:
    """The MOT15 folder from ``STMOT_MOT15``, else ``../shared/mot15`` beside the checkout or the cwd."""
    env = os.environ.get("STMOT_MOT15")
    if env:
        return Path(env)
    for base in (Path(__file__).resolve().parents[2], Path.cwd().parent, Path.cwd()):
        cand = base / "shared" / "mot15" if base.name != "shared" else base / "mot15"
        if cand.is_dir():
            return cand
    raise StmotError("no MOT15 data found: pass a path or set STMOT_MOT15")


def cmd_track(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from stmot_ros.mot15 import MOTSequence, find_sequences
    from stmot_ros.runner import save_run, track_sequence
    cfg = _config(args)
    summary = []
    for path in find_sequences(args.paths):
        seq = MOTSequence.open(path, default_frame_rate=args.frame_rate)
        with tqdm(total=len(seq.frames()), desc=seq.info.name, unit="frame", disable=args.quiet,
                  leave=False) as bar:
            run = track_sequence(seq, cfg, on_frame=lambda _f: bar.update())
        out = save_run(run, args.output)
        summary.append((run.name, run.frames, len(run.rows), run.fps, out))
    print(f"{'sequence':<20} {'frames':>7} {'boxes':>7} {'tracker fps':>12}  output")
    for name, frames, boxes, fps, out in summary:
        print(f"{name:<20} {frames:>7} {boxes:>7} {fps:>12.1f}  {out}")
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    from stmot_ros.evaluation import evaluate_folders
    report = evaluate_folders(args.gt, args.results)
    print(report.table())
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report.to_json(), indent=2) + "\n", encoding="utf-8")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from stmot_ros.mot15 import MOTSequence, find_sequences
    from stmot_ros.runner import bench_sequence
    cfg = _config(args)
    paths = args.paths or [default_mot15()]
    results = {}
    for path in find_sequences(paths):
        seq = MOTSequence.open(path)
        res = bench_sequence(seq, cfg, repeats=args.repeats)
        results[seq.info.name] = res.to_json()
        stages = "  ".join(f"{k} {v:.2f}" for k, v in res.stages_ms.items())
        print(f"{seq.info.name:<16} {seq.info.width}x{seq.info.height}  fps(all features) {res.fps:7.1f}  "
              f"fps(config) {res.fps_config:7.1f}  fps(no features) {res.fps_no_features:7.1f}  "
              f"ms/frame (all features): {stages}", flush=True)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    root = args.mot15 or default_mot15()
    seq = root / "TUD-Campus" if (root / "TUD-Campus").is_dir() else root
    out = args.output
    print(f"tracking {seq} -> {out}", flush=True)
    ns = argparse.Namespace(paths=[seq], output=out, config=None, preset="default", set=[], quiet=False,
                            frame_rate=30.0)
    cmd_track(ns)
    return cmd_eval(argparse.Namespace(gt=[seq], results=out, json=out / "metrics.json"))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="stmot", description="Online spatiotemporal multi-object tracker")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("track", help="track MOTChallenge sequences, write MOTChallenge results")
    p.add_argument("paths", nargs="+", type=Path, help="sequence folder(s) or folder(s) of sequences")
    p.add_argument("-o", "--output", type=Path, required=True, help="output folder for <sequence>.txt")
    p.add_argument("--frame-rate", type=float, default=30.0, help="frame rate when seqinfo.ini is missing")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    _add_config_args(p)
    p.set_defaults(func=cmd_track)

    p = sub.add_parser("eval", help="score MOTChallenge results against ground truth (TrackEval)")
    p.add_argument("--gt", nargs="+", type=Path, required=True, help="sequence folder(s) or parent folder(s)")
    p.add_argument("--results", type=Path, required=True, help="folder of <sequence>.txt results")
    p.add_argument("--json", type=Path, help="also write the metrics as JSON here")
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser("bench", help="tracker frames/s and per-stage time (images decoded beforehand)")
    p.add_argument("paths", nargs="*", type=Path, help="sequences (default: the shared MOT15 folder)")
    p.add_argument("--json", type=Path, help="also write the figures as JSON here")
    p.add_argument("--repeats", type=int, default=3, help="runs per setting; medians are reported")
    _add_config_args(p)
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("demo", help="track and score the shared TUD-Campus sequence (README's main command)")
    p.add_argument("--mot15", type=Path, help="MOT15 folder or a sequence folder (default: shared/mot15)")
    p.add_argument("-o", "--output", type=Path, default=Path("results/demo"), help="output folder")
    p.set_defaults(func=cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except StmotError as exc:
        print(f"stmot {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"stmot {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
