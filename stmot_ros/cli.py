"""``stmot``: one command line with subcommands (a thin layer over the library functions).

    stmot track PATH... -o OUT_DIR [--preset default|near-online|vehicle|paper] [--config YAML] [--set k=v]
    stmot eval --gt PATH... --results OUT_DIR [--json FILE]
    stmot bench [PATH...] [--json FILE] [--repeats N]
    stmot demo [--mot15 SEQ] [-o DIR]                 # a generated drive through the node over DDS, scored
    stmot convert PATH... -o BAGS_DIR [--raw] [...]   # MOTChallenge -> rosbag2 (MCAP) bags
    stmot export BAG [--topic /tracks] -o FILE.txt    # Detection2DArray topic -> MOTChallenge rows
    stmot info BAG                                    # what ros2 bag info prints
    stmot replay BAG [--rate R] [--lockstep] [--record OUT --record-topics T...]   # ros2 bag play/record
    stmot node --ros-args ...                         # the tracking node (stmot_node)
    stmot synth -o bags/NAME [--preset clean] [--seed N] [--duration S] [...]   # synthetic driving bag

Options whose default belongs to a library dataclass (:func:`_option`) take it from there; result tables are
printed with tabulate (:func:`_print_table`).
"""
from __future__ import annotations

import argparse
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

    from stmot_ros.mot15 import MOTSequence, find_sequences
    from stmot_ros.runner import save_run, track_sequence
    cfg = _config(args)
    summary = []
    for path in find_sequences(args.paths):
        seq = MOTSequence.open(path, **_given(args, default_frame_rate="frame_rate"))
        with tqdm(total=len(seq.frames()), desc=seq.info.name, unit="frame", disable=args.quiet,
                  leave=False) as bar:
            run = track_sequence(seq, cfg, on_frame=lambda _f: bar.update())
        out = save_run(run, args.output)
        summary.append((run.name, run.frames, len(run.rows), run.fps, str(out)))
    _print_table(["sequence", "frames", "boxes", "tracker fps", "output"], summary)
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    from stmot_ros.evaluation import evaluate_folders
    report = evaluate_folders(args.gt, args.results)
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
        overwrite=args.overwrite, verify_images=args.verify_images, fsync=args.fsync, **start,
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
        print(f"stmot convert: {skipped} frame(s) skipped (--skip-bad-frames)", file=sys.stderr)
    return 0


def _bench_convert(args: argparse.Namespace, options) -> int:
    from stmot_ros.bags.bench import bench_convert
    from stmot_ros.mot15 import find_sequences
    results = {}
    rows = []
    for path in find_sequences(args.paths):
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
                       start_ns=parse_start_time(args.start_time) if args.start_time is not None else None)
    print(f"{res.topic}: {res.messages} messages -> {res.rows} rows in {res.path} "
          f"({res.clock.frame_rate:g} Hz, start {res.clock.start_ns} ns, from {res.clock.source})")
    for ident, num in res.remapped_ids.items():
        print(f"stmot export: warning: id {ident!r} is not an integer; written as {num}", file=sys.stderr)
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    from stmot_ros.bags import bag_info
    sys.stdout.write(bag_info(args.bag).format())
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
            help="frame rate (Hz) when seqinfo.ini is missing")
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
    p.add_argument("--overwrite", action="store_true", help="replace existing output bags")
    p.add_argument("--verify-images", action="store_true", help="fully decode every image (slower)")
    p.add_argument("--fsync", action="store_true", help="flush each bag to disk before moving it into place")
    _option(p, "--frame-rate", type=float, default_of=convert + "default_frame_rate",
            help="frame rate (Hz) when seqinfo.ini is missing")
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
    p.set_defaults(func=cmd_info)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["node"]:  # everything after "node" belongs to ROS (--ros-args ...)
        from stmot_ros.node.node import main as node_main
        return node_main(argv[1:])
    args = build_parser().parse_args(argv)
    from stmot_ros.runtime import reuse_large_buffers, single_threaded_blas
    single_threaded_blas()
    reuse_large_buffers()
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
