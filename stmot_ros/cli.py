"""``stmot``: one command line with subcommands (a thin layer over the library functions).

    stmot track PATH... -o OUT_DIR [--preset default|near-online|vehicle|paper] [--config YAML] [--set k=v]
    stmot eval --gt PATH... --results OUT_DIR [--json FILE]
    stmot bench [PATH...] [--json FILE] [--repeats N]
    stmot demo [--mot15 SEQ] [-o DIR]                 # a generated drive through the node over DDS, scored
    stmot convert PATH... -o BAGS_DIR [--raw] [...]   # MOTChallenge -> rosbag2 (MCAP) bags
    stmot export BAG [--topic /tracks] -o FILE.txt    # Detection2DArray topic -> MOTChallenge rows
    stmot info BAG [--check]                          # what ros2 bag info prints; --check reads every record
    stmot reindex BAG [-o OUT]                        # rebuild a cut-off MCAP bag (as ros2 bag reindex)
    stmot replay BAG [--rate R] [--lockstep] [--record OUT --record-topics T...]   # ros2 bag play/record
    stmot node --ros-args ...                         # the tracking node (stmot_node)
    stmot synth -o bags/NAME [--preset clean] [--seed N] [--duration S] [...]   # synthetic driving bag

Options whose default belongs to a library dataclass (:func:`_option`) take it from there; result tables are
printed with tabulate (:func:`_print_table`).
"""
from __future__ import annotations

import argparse
import errno
import importlib
import json
import os
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any, Sequence

from stmot_ros.errors import StmotError

BAG_HELP = "rosbag2 folder (metadata.yaml + .mcap/.db3), a .mcap or .db3 file, or a ROS 1 .bag file"


def _library_default(spec: str) -> Any:
    """The value ``spec`` names: ``"module:NAME"``, ``"module:Class.field"`` (the default of a dataclass field)
    or ``"module:Class.f1,f2"`` (a tuple of them)."""
    module, _, path = spec.partition(":")
    holder, _, names = path.rpartition(".")
    obj = importlib.import_module(module)
    if holder:
        obj = getattr(obj, holder)
    values = tuple(getattr(obj, name) for name in names.split(","))
    return values[0] if len(values) == 1 else values


def _shown(value: Any) -> str:
    if isinstance(value, tuple):
        return "x".join(_shown(v) for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


class _HelpFormatter(argparse.HelpFormatter):
    """Help that shows the library default of the options made by :func:`_option`, importing the module that
    holds it only when help is printed (so that no command pays for the imports of the others)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        spec = getattr(action, "library_default", None)
        if spec is None or action.help is None:
            return action.help
        default = "default " + _shown(_library_default(spec)).replace("%", "%%")
        text = action.help
        return f"{text[:-1]}, {default})" if text.endswith(")") else f"{text} ({default})"


class _Parser(argparse.ArgumentParser):
    """An argument parser whose help is formatted by :class:`_HelpFormatter` unless told otherwise."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)


def _option(p: argparse.ArgumentParser, *flags: str, default_of: str, **kwargs: Any) -> argparse.Action:
    """An option whose default lives in the library (``default_of``, see :func:`_library_default`), not here:
    the parser's default is None, the command passes on only the options given (:func:`_given`), and the
    help shows the library's value."""
    action = p.add_argument(*flags, default=None, **kwargs)
    action.library_default = default_of  # type: ignore[attr-defined]
    return action


def _given(args: argparse.Namespace, **fields: str) -> dict[str, Any]:
    """``{field: args.<dest>}`` for each ``field=dest`` whose option was given (not None)."""
    return {name: getattr(args, dest) for name, dest in fields.items() if getattr(args, dest) is not None}


def _print_table(headers: Sequence[str], rows: Iterable[Sequence[object]],
                 floatfmt: str | Sequence[str] = ".1f") -> None:
    """Print an aligned text table (tabulate's ``simple`` format); columns of strings are never read as numbers."""
    from tabulate import tabulate

    rows = [list(r) for r in rows]
    text = [i for i in range(len(headers)) if rows and all(isinstance(r[i], str) for r in rows)]
    print(tabulate(rows, headers=list(headers), floatfmt=floatfmt, disable_numparse=text or False), flush=True)


def _add_config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, help="YAML file of tracker settings (on top of the preset)")
    from stmot_ros.core.config import PRESETS

    p.add_argument("--preset", default="default", choices=list(PRESETS), help="base settings")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one tracker setting (YAML value), may repeat")


def _parse_sets(items: list[str]) -> dict[str, object]:
    """``--set KEY=VALUE`` items as a mapping (values parsed as YAML); StmotError for a malformed item."""
    import yaml

    changes: dict[str, object] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise StmotError(f"--set {item!r}: expected KEY=VALUE")
        changes[key.strip()] = yaml.safe_load(value)
    return changes


def _write_json(path: Path | None, data: object) -> None:
    """Write ``data`` as indented JSON to ``path`` (creating its folder); nothing when ``path`` is None."""
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")


def _config(args: argparse.Namespace):
    from stmot_ros.core.config import load_config
    cfg = load_config(args.config, base=args.preset)
    changes = _parse_sets(args.set)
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

    from stmot_ros.mot15 import DEFAULT_FRAME_RATE, MOTSequence, find_sequences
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
        with tqdm(total=len(seq.frames()), desc=seq.info.name, unit="frame", disable=args.quiet,
                  leave=False) as bar:
            run = track_sequence(seq, cfg, on_frame=lambda _f: bar.update(),
                                 skip_bad_images=args.skip_bad_images, on_bad_image=on_bad_image)
        out = save_run(run, args.output)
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


def _add_kitti_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("a KITTI tracking folder (label_02/, calib/, poses/, det/<detector>/<Class>/)")
    g.add_argument("--sequences", nargs="+", metavar="SEQ", help="these sequences, e.g. 0000 0004 (default: all)")
    g.add_argument("--detector", help="the det/ subfolder to read (default: the only one present)")
    g.add_argument("--image-size", type=_size, help="image size WIDTHxHEIGHT (default: KITTI's, by sequence)")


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


def cmd_demo(args: argparse.Namespace) -> int:
    from stmot_ros.demo import DemoOptions, run_demo
    run_demo(DemoOptions(video=not args.no_video, mot15=args.mot15,
                         **_given(args, out="output", duration="duration", size="size", seed="seed")))
    return 0


def _convert_options(args: argparse.Namespace):
    from stmot_ros.bags import ConvertOptions, parse_start_time
    start = {} if args.start_time is None else {"start_ns": parse_start_time(args.start_time)}
    return ConvertOptions(
        raw=args.raw, camera_file=args.camera, odom_csv=args.odom, skip_bad_frames=args.skip_bad_frames,
        skip_bad_images=args.skip_bad_images, overwrite=args.overwrite, verify_images=args.verify_images,
        fsync=args.fsync, **start,
        **_given(args, hfov_deg="hfov", class_id="class_id", mount_height="mount_height", pitch_deg="pitch",
                 default_frame_rate="frame_rate"))


def cmd_convert(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from stmot_ros.bags import convert
    from stmot_ros.runtime import sigterm_raises_interrupt
    options = _convert_options(args)
    if args.bench:
        return _bench_convert(args, options)
    if args.output is None:
        raise StmotError("convert: -o/--output is required (the folder that receives one bag per sequence)")
    bars: list[tqdm] = []

    def on_start(name: str, frames: int) -> None:
        if bars:
            bars.pop().close()
        bars.append(tqdm(total=frames, desc=name, unit="frame", disable=args.quiet, leave=False))

    def on_frame(_frame: int) -> None:
        bars[-1].update()

    def on_warning(text: str) -> None:
        tqdm.write(f"stmot convert: warning: {text}", file=sys.stderr)

    try:
        with sigterm_raises_interrupt():  # the bag being written is removed, as on Ctrl-C
            results = convert(args.paths, args.output, options, on_start=on_start, on_frame=on_frame,
                              on_warning=on_warning)
    finally:
        for bar in bars:
            bar.close()
    _print_table(["sequence", "frames", "skipped", "messages", "MB", "s", "MB/s", "bag"],
                 [(r.sequence, r.frames, len(r.skipped), r.messages, r.mb, r.seconds, r.mb_per_s, str(r.bag))
                  for r in results], floatfmt=["", "", "", "", ".1f", ".2f", ".1f", ""])
    skipped = sum(len(r.skipped) for r in results)
    if skipped:
        flag = "--skip-bad-frames" if args.skip_bad_frames else "--skip-bad-images"
        print(f"stmot convert: {skipped} frame(s) skipped ({flag})", file=sys.stderr)
    return 0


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


def _size(text: str) -> tuple[int, int]:
    w, sep, h = text.lower().partition("x")
    try:
        if not sep:
            raise ValueError
        return int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected WIDTHxHEIGHT, e.g. 1280x720") from None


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


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="stmot", description="Online spatiotemporal multi-object tracker")
    sub = parser.add_subparsers(dest="command", required=True)  # subcommand parsers are _Parsers too

    p = sub.add_parser("track", help="track MOTChallenge sequences, write MOTChallenge results")
    p.add_argument("paths", nargs="+", type=Path, help="sequence folder(s) or folder(s) of sequences")
    p.add_argument("-o", "--output", type=Path, required=True, help="output folder for <sequence>.txt")
    _option(p, "--frame-rate", type=float, default_of="stmot_ros.mot15:DEFAULT_FRAME_RATE",
            help="frame rate (Hz) of a sequence without seqinfo.ini (assumed with a warning when not given; "
                 "required when the folder has a calibration sidecar)")
    p.add_argument("--skip-bad-images", action="store_true",
                   help="track a frame whose image is truncated or corrupt without image features (a warning "
                        "naming the file, a count at the end) instead of failing")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    _add_kitti_args(p)
    _add_config_args(p)
    p.set_defaults(func=cmd_track)

    p = sub.add_parser("eval", help="score MOTChallenge results against ground truth (TrackEval)")
    p.add_argument("--gt", nargs="+", type=Path, required=True, help="sequence folder(s) or parent folder(s)")
    p.add_argument("--results", type=Path, required=True,
                   help="folder of <sequence>.txt results, or of recorded bags <sequence>/ (their /tracks)")
    p.add_argument("--json", type=Path, help="also write the metrics as JSON here")
    p.add_argument("--allow-incomplete", action="store_true",
                   help="score results of an incomplete recording too (warns how many frames are missing)")
    p.add_argument("--sequences", nargs="+", metavar="SEQ",
                   help="KITTI: score these sequences of the --gt folder (default: every results file's)")
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser("bench", help="tracker frames/s and per-stage time (images decoded beforehand)")
    p.add_argument("paths", nargs="*", type=Path, help="sequences (default: the shared MOT15 folder)")
    p.add_argument("--json", type=Path, help="also write the figures as JSON here")
    p.add_argument("--repeats", type=int, default=3, help="runs per setting; medians are reported")
    _add_config_args(p)
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("demo", help="the whole pipeline on a generated driving scene, through the node over DDS")
    p.add_argument("--mot15", type=Path, help="a MOT15 sequence folder instead of the synthetic scene")
    demo = "stmot_ros.demo:DemoOptions."
    _option(p, "-o", "--output", type=Path, default_of=demo + "out", help="output folder")
    _option(p, "--duration", type=float, default_of=demo + "duration", help="seconds of driving (synthetic scene)")
    _option(p, "--size", type=_size, default_of=demo + "size", help="image size WIDTHxHEIGHT (synthetic scene)")
    _option(p, "--seed", type=int, default_of=demo + "seed", help="scene seed")
    p.add_argument("--no-video", action="store_true", help="skip demo.mp4")
    p.set_defaults(func=cmd_demo)
    p = sub.add_parser("convert", help="MOTChallenge sequences -> rosbag2 bags (MCAP, vision_msgs)")
    p.add_argument("paths", nargs="+", type=Path, help="sequence folder(s) or folder(s) of sequences")
    p.add_argument("-o", "--output", type=Path, help="folder receiving one bag per sequence (with --bench: "
                   "where the benchmark writes, default the system temp folder)")
    p.add_argument("--raw", action="store_true", help="/camera/image_raw bgr8 instead of the passed-through JPEG")
    p.add_argument("--camera", type=Path, help="camera_calibration YAML (default: ideal camera from --hfov)")
    convert = "stmot_ros.bags.conversion:ConvertOptions."
    _option(p, "--hfov", type=float, default_of=convert + "hfov_deg",
            help="assumed horizontal field of view without --camera (deg)")
    _option(p, "--class-id", default_of=convert + "class_id", help="hypothesis class_id")
    p.add_argument("--odom", type=Path, help="CSV t,x,y,yaw (s since frame 1, m, rad); default stationary")
    _option(p, "--mount-height", type=float, default_of=convert + "mount_height",
            help="camera height above base_link (m)")
    _option(p, "--pitch", type=float, default_of=convert + "pitch_deg", help="camera pitch, positive looking down (deg)")
    p.add_argument("--start-time", help="stamp of frame 1: seconds since the epoch or ISO 8601 "
                   "(default 2015-01-01T00:00:00Z)")
    p.add_argument("--skip-bad-frames", action="store_true", help="warn and skip bad frames instead of failing")
    p.add_argument("--skip-bad-images", action="store_true",
                   help="warn (naming the file) and skip a frame whose image is truncated or corrupt, writing "
                        "none of its messages; other problems stay errors")
    p.add_argument("--overwrite", action="store_true", help="replace existing output bags")
    p.add_argument("--verify-images", action="store_true",
                   help="fully decode every image, failing on the damage the decoder reports (slower; "
                        "without it the headers and end marker are checked: truncation is found, damaged "
                        "image data is not)")
    p.add_argument("--fsync", action="store_true", help="flush each bag to disk before moving it into place")
    p.add_argument("--frame-rate", type=float,
                   help="frame rate (Hz) of a sequence without seqinfo.ini (required for one: the bag's stamps)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.add_argument("--bench", action="store_true", help="measure conversion speed beside a plain copy instead")
    p.add_argument("--rounds", type=int, default=5, help="with --bench: timed rounds (medians reported)")
    p.add_argument("--json", type=Path, help="with --bench: also write the figures as JSON here")
    p.set_defaults(func=cmd_convert)

    p = sub.add_parser("export", help="a Detection2DArray topic of a bag -> MOTChallenge rows")
    p.add_argument("bag", type=Path, help=BAG_HELP)
    p.add_argument("--topic", default="/tracks",
                   help="Detection2DArray topic, e.g. /ground_truth (default /tracks, what the node publishes)")
    p.add_argument("-o", "--output", type=Path, required=True, help="MOTChallenge .txt to write")
    p.add_argument("--frame-rate", type=float, help="frame rate (default: from the bag)")
    p.add_argument("--start-time", help="stamp of frame 1 (default: from the bag)")
    p.add_argument("--allow-incomplete", action="store_true",
                   help="export an incomplete recording too (writes OUT.incomplete beside it for stmot eval)")
    p.set_defaults(func=cmd_export)

    from stmot_ros.replay.cli import add_parser as add_replay_parser
    add_replay_parser(sub)

    sub.add_parser("node", help="run the tracking node (stmot_node); pass ROS arguments after --ros-args",
                   add_help=False)

    p = sub.add_parser("synth", help="generate a synthetic driving bag (and a MOTChallenge folder beside it)")
    p.add_argument("-o", "--output", type=Path, required=True,
                   help="bag folder to write (its name is the sequence name; NAME_mot/ is written beside it)")
    p.add_argument("--preset", default="default", help="default (about 20 s, realistic noise), clean (no noise), "
                   "curvy (sharper curves)")
    synth = "stmot_ros.synth.options:SynthOptions."
    _option(p, "--seed", type=int, default_of=synth + "seed", help="scene layout and noise seed")
    _option(p, "--duration", type=float, default_of=synth + "duration", help="seconds")
    _option(p, "--fps", type=float, default_of=synth + "fps", help="camera frame rate in Hz")
    _option(p, "--size", type=_size, default_of=synth + "width,height", help="image size WIDTHxHEIGHT")
    p.add_argument("--no-images", action="store_true", help="no rendering: no image topic, no img1/ (fast)")
    p.add_argument("--raw", action="store_true", help="/camera/image_raw bgr8 instead of JPEG CompressedImage")
    p.add_argument("--mot-images", dest="mot_images", action="store_true", default=None,
                   help="write NAME_mot/img1 JPEGs (the default: stmot track and eval need them)")
    p.add_argument("--no-mot-images", dest="mot_images", action="store_false", help="do not write NAME_mot/img1")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one generator option (YAML value; see stmot_ros/synth/options.py), may repeat")
    p.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_synth)

    p = sub.add_parser("info", help="summary of a bag, as ros2 bag info prints it")
    p.add_argument("bag", type=Path, help=BAG_HELP)
    p.add_argument("--check", action="store_true",
                   help="read every record (and chunk CRC) instead: OK, or the first damaged byte offset")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("reindex", help="rebuild a cut-off or damaged MCAP bag's summary and metadata.yaml "
                                       "(as ros2 bag reindex)")
    p.add_argument("bag", type=Path, help="bag folder, its .mcap file, or the hidden .NAME.partial-* folder a "
                                          "killed recording left")
    p.add_argument("-o", "--output", type=Path,
                   help="write the recovered bag to this new folder (default: in place; a hidden partial folder's "
                        "bag goes to NAME beside it)")
    p.set_defaults(func=cmd_reindex)
    return parser


_DISK_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EIO}


def _os_error_line(exc: OSError) -> str | None:
    """One line for an OSError that names a file (a path the user gave, or a file in it) or that is the disk's
    (full, quota, read-only, I/O error); None for any other (a bug, to be seen with its traceback)."""
    reason = exc.strerror or str(exc)
    if exc.filename is not None:
        where = str(exc.filename) if exc.filename2 is None else f"{exc.filename} -> {exc.filename2}"
        return f"{where}: {reason}"
    if exc.errno in _DISK_ERRNOS:
        return f"a write failed: {reason}"
    return None


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["node"]:  # everything after "node" belongs to ROS (--ros-args ...)
        from stmot_ros.node.node import main as node_main
        return node_main(argv[1:])
    from stmot_ros.runtime import reuse_large_buffers, sigterm_raises_interrupt, single_threaded_blas
    command = argv[0] if argv else "stmot"
    # SIGTERM as Ctrl-C from here on, start-up included: each command cleans up on KeyboardInterrupt
    with sigterm_raises_interrupt():
        try:
            args = build_parser().parse_args(argv)
            single_threaded_blas()
            reuse_large_buffers()
            return int(args.func(args))
        except StmotError as exc:
            print(f"stmot {command}: error: {exc}", file=sys.stderr)
            return 2
        except OSError as exc:  # what no command turned into its own error: a path or the disk, said in one line
            text = _os_error_line(exc)
            if text is None:
                raise
            print(f"stmot {command}: error: {text}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print(f"stmot {command}: interrupted", file=sys.stderr)
            # stopping a player is the normal way to end it (as ros2 bag play); other commands were cut short
            return 0 if command == "replay" else 130

if __name__ == "__main__":
    sys.exit(main())
