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

This module is the entry point: the parser (:func:`build_parser`), the small helpers the commands share, and
the error handling of :func:`main`. The commands themselves are in :mod:`stmot_ros.commands`: ``tracking``
(track, eval, bench), ``bags`` (convert, export, info, reindex) and ``generate`` (synth, demo); replay's in
:mod:`stmot_ros.replay.cli`, the node's in :mod:`stmot_ros.node.node`.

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
    p.add_argument("--config", type=Path, help="YAML file of tracker settings, on top of the preset (a nested "
                                                 "class_overrides section merges into the preset's, class by class)")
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


def _add_kitti_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("a KITTI tracking folder (label_02/, calib/, poses/, det/<detector>/<Class>/)")
    g.add_argument("--sequences", nargs="+", metavar="SEQ", help="these sequences, e.g. 0000 0004 (default: all)")
    g.add_argument("--detector", help="the det/ subfolder to read (default: the only one present)")
    g.add_argument("--image-size", type=_size, help="image size WIDTHxHEIGHT (default: KITTI's, by sequence)")


def _size(text: str) -> tuple[int, int]:
    w, sep, h = text.lower().partition("x")
    try:
        if not sep:
            raise ValueError
        return int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected WIDTHxHEIGHT, e.g. 1280x720") from None


def build_parser() -> argparse.ArgumentParser:
    from stmot_ros.commands import bags, generate, tracking  # light: each imports what it runs when it runs

    parser = _Parser(prog="stmot", description="Online spatiotemporal multi-object tracker")
    sub = parser.add_subparsers(dest="command", required=True)  # subcommand parsers are _Parsers too

    p = sub.add_parser("track", help="track MOTChallenge sequences (MOTChallenge results) or a KITTI tracking "
                                     "folder (KITTI results)")
    p.add_argument("paths", nargs="+", type=Path,
                   help="sequence folder(s), folder(s) of sequences, or one KITTI tracking folder")
    p.add_argument("-o", "--output", type=Path, required=True, help="output folder for <sequence>.txt")
    _option(p, "--frame-rate", type=float, default_of="stmot_ros.mot15:DEFAULT_FRAME_RATE",
            help="frame rate (Hz) of a sequence without seqinfo.ini (assumed with a warning when not given; "
                 "required when the folder has a calibration sidecar)")
    p.add_argument("--skip-bad-images", action="store_true",
                   help="track a frame whose image is truncated or corrupt without image features (a warning "
                        "naming the file, a count at the end) instead of failing")
    p.add_argument("--exits", action="store_true",
                   help="also write <sequence>.exits.csv: each track that left the safe-distance circle, with "
                        "its interpolated crossing time, point and box (eq. 1; needs calibration)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    _add_kitti_args(p)
    _add_config_args(p)
    p.set_defaults(func=tracking.cmd_track)

    p = sub.add_parser("eval", help="score MOTChallenge or KITTI results against ground truth (TrackEval)")
    p.add_argument("--gt", nargs="+", type=Path, required=True, help="sequence folder(s) or parent folder(s)")
    p.add_argument("--results", type=Path, required=True,
                   help="folder of <sequence>.txt results, or of recorded bags <sequence>/ (their /tracks)")
    p.add_argument("--json", type=Path, help="also write the metrics as JSON here")
    p.add_argument("--allow-incomplete", action="store_true",
                   help="score results of an incomplete recording too (warns how many frames are missing)")
    p.add_argument("--sequences", nargs="+", metavar="SEQ",
                   help="KITTI: score these sequences of the --gt folder (default: every results file's)")
    p.set_defaults(func=tracking.cmd_eval)

    p = sub.add_parser("bench", help="tracker frames/s and per-stage time (images decoded beforehand)")
    p.add_argument("paths", nargs="*", type=Path, help="sequences (default: the shared MOT15 folder)")
    p.add_argument("--json", type=Path, help="also write the figures as JSON here")
    p.add_argument("--repeats", type=int, default=3, help="runs per setting; medians are reported")
    _add_config_args(p)
    p.set_defaults(func=tracking.cmd_bench)

    p = sub.add_parser("demo", help="the whole pipeline on a generated driving scene, through the node over DDS")
    p.add_argument("--mot15", type=Path, help="a MOT15 sequence folder instead of the synthetic scene")
    demo = "stmot_ros.demo:DemoOptions."
    _option(p, "-o", "--output", type=Path, default_of=demo + "out", help="output folder")
    _option(p, "--duration", type=float, default_of=demo + "duration", help="seconds of driving (synthetic scene)")
    _option(p, "--size", type=_size, default_of=demo + "size", help="image size WIDTHxHEIGHT (synthetic scene)")
    _option(p, "--seed", type=int, default_of=demo + "seed", help="scene seed")
    p.add_argument("--no-video", action="store_true", help="skip demo.mp4")
    p.set_defaults(func=generate.cmd_demo)
    p = sub.add_parser("convert", help="MOTChallenge sequences or a KITTI tracking folder -> rosbag2 bags (MCAP, "
                                       "vision_msgs)")
    p.add_argument("paths", nargs="+", type=Path,
                   help="sequence folder(s), folder(s) of sequences, or one KITTI tracking folder")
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
    _add_kitti_args(p)
    p.set_defaults(func=bags.cmd_convert)

    p = sub.add_parser("export", help="a Detection2DArray topic of a bag -> MOTChallenge rows")
    p.add_argument("bag", type=Path, help=BAG_HELP)
    p.add_argument("--topic", default="/tracks",
                   help="Detection2DArray topic, e.g. /ground_truth (default /tracks, what the node publishes)")
    p.add_argument("-o", "--output", type=Path, required=True, help="MOTChallenge .txt to write")
    p.add_argument("--frame-rate", type=float, help="frame rate (default: from the bag)")
    p.add_argument("--start-time", help="stamp of frame 1 (default: from the bag)")
    p.add_argument("--allow-incomplete", action="store_true",
                   help="export an incomplete recording too (writes OUT.incomplete beside it for stmot eval)")
    p.set_defaults(func=bags.cmd_export)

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
    p.set_defaults(func=generate.cmd_synth)

    p = sub.add_parser("info", help="summary of a bag, as ros2 bag info prints it")
    p.add_argument("bag", type=Path, help=BAG_HELP)
    p.add_argument("--check", action="store_true",
                   help="read every record (and chunk CRC) instead: OK, or the first damaged byte offset")
    p.set_defaults(func=bags.cmd_info)

    p = sub.add_parser("reindex", help="rebuild a cut-off or damaged MCAP bag's summary and metadata.yaml "
                                       "(as ros2 bag reindex)")
    p.add_argument("bag", type=Path, help="bag folder, its .mcap file, or the hidden .NAME.partial-* folder a "
                                          "killed recording left")
    p.add_argument("-o", "--output", type=Path,
                   help="write the recovered bag to this new folder (default: in place; a hidden partial folder's "
                        "bag goes to NAME beside it)")
    p.set_defaults(func=bags.cmd_reindex)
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
