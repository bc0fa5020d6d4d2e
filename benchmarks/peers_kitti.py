"""Side-by-side benchmark of our tracker and its peers (SORT, ByteTrack, norfair) on KITTI tracking, 2D boxes.

    .venv/bin/python benchmarks/peers_kitti.py [--kitti DIR] [--sequences 0000 ...] [--preset default vehicle]
                                               [--json OUT] [--markdown OUT] [--out DIR] [--repeats 3]

Every tracker sees the same detections: the PointRCNN boxes of ``det/pointrcnn/<Class>/`` in camera-2 pixels,
one tracker per class (Car, Pedestrian, Cyclist), as :mod:`stmot_ros.kitti.tracking` runs ours. The peers get
the scores (logits) mapped to [0, 1] by the logistic function (:mod:`benchmarks.peers.scores`); ours takes the
raw scores and, from the calibration and poses, the camera and the ego motion (no images: none are shared).
Each peer runs with its defaults and with each setting of its grid (:mod:`benchmarks.peers.registry`, 25 each);
its results are written as KITTI tracking files (:func:`stmot_ros.kitti.results.write_kitti_results`, ids made
unique over the classes as ours are) and scored by TrackEval's Kitti2DBox
(:func:`stmot_ros.kitti.evaluate.evaluate_kitti_folder`) for car and pedestrian. The best setting per class and
metric is picked on these sequences (an optimistic bound for the peer). Our rows come from the presets named by
``--preset`` through :func:`stmot_ros.kitti.tracking.track_kitti_sequence`, run now, so they follow the tracker.

Speed: tracker-only frames/s on one sequence (``--fps-sequence``, default 0020, 837 frames, the most objects),
all three classes, detections pre-loaded, median of ``--repeats`` interleaved runs, for each of our presets and
every peer at its defaults in the same run.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

if not __package__:  # run as a script: the repo root first, so that benchmarks.peers is the package
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from benchmarks.outputs import exit_code, finish  # noqa: E402
from benchmarks.peers import norfair_peer  # noqa: E402
from benchmarks.peers.common import Frame, rows_from_outputs  # noqa: E402
from benchmarks.peers.registry import Peer, label, peers  # noqa: E402
from benchmarks.peers.scores import POINTRCNN_MAP, ScoreMap  # noqa: E402
from stmot_ros.core.config import FIELD_SPECS, load_config  # noqa: E402
from stmot_ros.core.detection import cross_class_keep, scale_widths  # noqa: E402
from stmot_ros.kitti.dataset import KITTI_CLASSES, KittiDetections, KittiSequence, find_kitti_sequences  # noqa: E402
from stmot_ros.kitti.evaluate import KITTI_EVAL_CLASSES, evaluate_kitti_folder  # noqa: E402
from stmot_ros.kitti.results import KittiTracks, write_kitti_results  # noqa: E402
from stmot_ros.kitti.tracking import track_kitti_sequence  # noqa: E402

METRICS = ("HOTA", "MOTA", "IDF1")
GOAL_MARGIN = 5.0  # issue 14: our HOTA per class at least the best peer's + 5
DETECTOR_CONFIG = Path(__file__).resolve().parents[1] / "config" / "kitti_pointrcnn.yaml"


def default_kitti() -> Path:
    """``STMOT_KITTI``, else ``../shared/kitti`` beside the checkout."""
    env = os.environ.get("STMOT_KITTI")
    return Path(env) if env else Path(__file__).resolve().parents[2] / "shared" / "kitti"


def frames_by_class(seq: KittiSequence, score_map: ScoreMap, class_nms_iou: float = 1.0,
                    min_confidence: float = -math.inf,
                    width_scales: dict[str, float] | None = None) -> dict[str, list[Frame]]:
    """Class -> the frames of ``seq``'s detections of that class, (boxes tlwh px, mapped scores), KITTI frame k at
    index k; with ``class_nms_iou`` < 1, after the cross-class suppression our tracker applies at that IoU among
    the detections scoring at least ``min_confidence`` (raw) (:func:`stmot_ros.core.detection.cross_class_keep`,
    once per frame for all classes); a class in ``width_scales`` gets its box widths scaled about their centres
    (after the suppression, as our tracker's ``box_width_scale``)."""
    assert seq.detections is not None
    out: dict[str, list[Frame]] = {c: [] for c in KITTI_CLASSES}
    for det in seq.detections:
        if class_nms_iou < 1.0:
            keep = cross_class_keep(det.boxes, det.scores, det.classes, class_nms_iou, det.scores >= min_confidence)
            det = KittiDetections(det.boxes[keep], det.scores[keep], det.classes[keep])
        for cls, frames in out.items():
            d = det.of_class(cls)
            scale = (width_scales or {}).get(cls, 1.0)
            frames.append((d.boxes if scale == 1.0 else scale_widths(d.boxes, scale), score_map(d.scores)))
    return out


def class_frames(seq: KittiSequence, cls: str, score_map: ScoreMap, class_nms_iou: float = 1.0,
                 min_confidence: float = -math.inf) -> list[Frame]:
    """The frames of ``seq``'s ``cls`` detections (see :func:`frames_by_class`)."""
    return frames_by_class(seq, score_map, class_nms_iou, min_confidence)[cls]


def peer_tracks(peer: Peer, settings: dict[str, Any], frames_by_class: dict[str, list[Frame]],
                frame_rate: float) -> KittiTracks:
    """One sequence tracked by ``peer`` class by class; each class's ids shifted past the previous classes'."""
    parts, next_id = [], 0
    for cls, frames in frames_by_class.items():
        part = KittiTracks.from_mot_rows(rows_from_outputs(peer.run(frames, settings, frame_rate)), cls)
        if len(part):
            part = KittiTracks(part.frames, part.ids - part.ids.min() + next_id, part.classes, part.boxes,
                               part.scores)
            next_id = int(part.ids.max()) + 1
        parts.append(part)
    return KittiTracks.concat(parts)


def score_tracks(root: Path, names: list[str], tracks: dict[str, KittiTracks],
                 out_dir: Path | None = None) -> dict[str, dict[str, Any]]:
    """Write ``tracks`` as KITTI results (in ``out_dir``, or a temporary folder) and score them with Kitti2DBox:
    class -> {"combined": metrics, "sequences": {seq: metrics}}."""
    with tempfile.TemporaryDirectory(prefix="stmot-peers-kitti-") as tmp:
        folder = out_dir or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for n in names:
            write_kitti_results(folder / f"{n}.txt", tracks[n])
        report = evaluate_kitti_folder(root, folder, sequences=names)
    return report.to_json()["classes"]


def markdown(rows: list[tuple[str, str, dict[str, Any], str | None]], cls: str) -> list[str]:
    """The table of one class: | tracker | setting | HOTA | MOTA | IDF1 | IDS | FP | FN |, the best bold."""
    lines = [f"**{cls}**", "", "| tracker | setting | HOTA | MOTA | IDF1 | IDS | FP | FN |",
             "|---|---|---|---|---|---|---|---|"]
    for who, setting, scores, best in rows:
        c = scores[cls]["combined"]
        vals = [f"**{c[m]:.1f}**" if m == best else f"{c[m]:.1f}" for m in METRICS]
        lines.append(f"| {who} | {setting} | {' | '.join(vals)} | {c['IDS']} | {c['FP']} | {c['FN']} |")
    return lines


def run(args: argparse.Namespace) -> int:
    t_start = time.perf_counter()
    root = args.kitti or default_kitti()
    configs = {name: load_config(args.config, base=name) for name in args.preset}  # bad ones fail before work
    seqs = find_kitti_sequences(root, args.sequences)
    names = [s.name for s in seqs]
    min_conf = load_config(args.config).min_confidence  # what our tracker drops first: the suppression's input
    frames = {s.name: frames_by_class(s, POINTRCNN_MAP, args.class_nms_iou, min_conf, args.box_width_scale)
              for s in seqs}
    if not norfair_peer.available():
        print("norfair is not installed (pip install norfair): its rows are left out", file=sys.stderr)
    peer_list = peers("kitti")
    results: list[dict[str, Any]] = []

    def run_peer(p: Peer, settings: dict[str, Any], kind: str) -> dict[str, Any]:
        tracks = {s.name: peer_tracks(p, settings, frames[s.name], s.frame_rate) for s in seqs}
        out_dir = args.out / p.name / "defaults" if args.out and kind == "defaults" else None
        r = {"peer": p.name, "kind": kind, "settings": settings, "label": label(settings),
             "classes": score_tracks(root, names, tracks, out_dir)}
        c, pd = r["classes"]["car"]["combined"], r["classes"]["pedestrian"]["combined"]
        print(f"{p.name:10s} car HOTA {c['HOTA']:5.1f} MOTA {c['MOTA']:5.1f} IDF1 {c['IDF1']:5.1f} | ped HOTA "
              f"{pd['HOTA']:5.1f} MOTA {pd['MOTA']:5.1f} IDF1 {pd['IDF1']:5.1f} | {kind}: {r['label']}", flush=True)
        return r

    # ---- accuracy: peers (defaults + grid), then ours from the presets
    table: dict[str, list[tuple[str, str, dict[str, Any], str | None]]] = {c: [] for c in KITTI_EVAL_CLASSES}
    for p in peer_list:
        d = run_peer(p, p.defaults, "defaults")
        grid = [run_peer(p, s, "grid") for s in p.grid]
        results += [d, *grid]
        for cls in KITTI_EVAL_CLASSES:
            table[cls].append((p.title, "defaults: " + d["label"], d["classes"], None))
            for m in METRICS:
                b = max(grid, key=lambda r: r["classes"][cls]["combined"][m])
                table[cls].append((p.title, f"best {cls} {m} of {len(grid)}: {b['label']}", b["classes"], m))
    ours: dict[str, dict[str, Any]] = {}
    for name in args.preset:
        tracks = {s.name: track_kitti_sequence(s, configs[name]) for s in seqs}
        out_dir = args.out / f"ours-{name}" if args.out else None
        ours[name] = {"peer": "ours", "kind": f"{name} preset", "settings": {"preset": name,
                                                                              "config": str(args.config)},
                      "classes": score_tracks(root, names, tracks, out_dir)}
        results.append(ours[name])
        for cls in KITTI_EVAL_CLASSES:
            table[cls].append(("ours", f"`{name}` preset + {args.config.name} (raw scores, camera and poses)",
                               ours[name]["classes"], None))

    # ---- speed: tracker-only on one sequence, all classes, interleaved repeats, median
    fps: dict[str, float] = {}
    fps_seq = next((s for s in seqs if s.name == args.fps_sequence), None)
    if fps_seq is not None:
        times: dict[str, list[float]] = {}
        for _ in range(args.repeats):
            for p in peer_list:
                t0 = time.perf_counter()
                for cls_frames in frames[fps_seq.name].values():
                    p.run(cls_frames, p.defaults, fps_seq.frame_rate)
                times.setdefault(p.name, []).append(time.perf_counter() - t0)
            for name in args.preset:
                cfg = configs[name]
                t0 = time.perf_counter()
                track_kitti_sequence(fps_seq, cfg)
                times.setdefault(f"ours {name}", []).append(time.perf_counter() - t0)
        fps = {k: fps_seq.num_frames / statistics.median(v) for k, v in times.items()}

    # ---- summary: best peer per class and metric, our margins
    best: dict[str, dict[str, tuple[str, float]]] = {}
    for cls in KITTI_EVAL_CLASSES:
        best[cls] = {}
        for m in METRICS:
            r = max((r for r in results if r["peer"] != "ours"), key=lambda r: r["classes"][cls]["combined"][m])
            best[cls][m] = (r["peer"], float(r["classes"][cls]["combined"][m]))
    suppressed = f"; peers' detections after cross-class suppression at IoU {args.class_nms_iou} among those " \
        f"scoring >= {min_conf} (raw)" if args.class_nms_iou < 1 else ""
    if args.box_width_scale:
        suppressed += "; peers' box widths scaled about their centres: " + ", ".join(
            f"{c} {v}" for c, v in args.box_width_scale.items())
    lines = [f"KITTI tracking, sequences {', '.join(names)}; Kitti2DBox, combined; peers' scores mapped by "
             f"{POINTRCNN_MAP.describe()}{suppressed}.", ""]
    for cls in KITTI_EVAL_CLASSES:
        lines += markdown(table[cls], cls) + [""]
    for cls in KITTI_EVAL_CLASSES:
        lines.append(f"Best peer, {cls}: " + ", ".join(f"{m} {v:.1f} ({p})" for m, (p, v) in best[cls].items())
                     + "; " + "; ".join(f"ours `{n}` " + ", ".join(
                         f"{o['classes'][cls]['combined'][m] - best[cls][m][1]:+.1f} {m}" for m in METRICS)
                         for n, o in ours.items())
                     + f" (goal: HOTA >= {best[cls]['HOTA'][1] + GOAL_MARGIN:.1f}).")
    if fps:
        lines.append(f"Tracker-only frames/s on {fps_seq.name} ({fps_seq.num_frames} frames, 3 classes, median of "
                     f"{args.repeats}): " + ", ".join(f"{k} {v:.0f}" for k, v in fps.items()) + ".")
    finish(lines, t_start, args.markdown, args.json, {
        "sequences": names, "results": results, "best_peer": best, "fps": fps, "fps_sequence": args.fps_sequence,
        "score_map": POINTRCNN_MAP.describe(), "peers_class_nms_iou": args.class_nms_iou,
        "peers_box_width_scale": args.box_width_scale})
    return 0


def width_scales(ap: argparse.ArgumentParser, items: list[str]) -> dict[str, float]:
    """``CLASS=SCALE`` items -> {class: scale}; a bad item ends the command (exit code 2) naming it."""
    out: dict[str, float] = {}
    for item in items:
        cls, sep, value = item.partition("=")
        try:
            scale = float(value) if sep else math.nan
        except ValueError:
            scale = math.nan
        spec = FIELD_SPECS["box_width_scale"]
        if cls not in KITTI_CLASSES or not spec.low <= scale <= spec.high or cls in out:
            ap.error(f"--box-width-scale: {item!r} is not CLASS=SCALE with CLASS one of {', '.join(KITTI_CLASSES)} "
                     f"(each once) and SCALE in [{spec.low}, {spec.high}]")
        out[cls] = scale
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kitti", type=Path, default=None, help="KITTI tracking folder (default: STMOT_KITTI or "
                                                              "../shared/kitti)")
    ap.add_argument("--sequences", nargs="*", default=None, help="sequence names (default: all)")
    ap.add_argument("--preset", nargs="+", default=["default"], help="our presets to run (default: default)")
    ap.add_argument("--config", type=Path, default=DETECTOR_CONFIG,
                    help="our tracker's settings in the detector's units, on top of each preset (default: "
                         "config/kitti_pointrcnn.yaml)")
    ap.add_argument("--json", type=Path, help="write every result (all grid points, timings) here")
    ap.add_argument("--markdown", type=Path, help="write the Markdown tables here")
    ap.add_argument("--out", type=Path, help="also keep the KITTI results of each peer's defaults and of ours here")
    ap.add_argument("--repeats", type=int, default=3, help="timing runs per tracker (median)")
    ap.add_argument("--fps-sequence", default="0020", help="sequence of the speed figures (default 0020)")
    ap.add_argument("--class-nms-iou", type=float, default=1.0,
                    help="give the peers the cross-class suppression of our tracker (class_nms_iou) at this IoU, "
                         "among the detections at or above --config's min_confidence (default 1: off)")
    ap.add_argument("--box-width-scale", nargs="+", default=[], metavar="CLASS=SCALE",
                    help="give the peers our tracker's box-width correction (box_width_scale) for these classes, "
                         "e.g. pedestrian=0.64 (default: none)")
    args = ap.parse_args(argv)
    if not 0.0 <= args.class_nms_iou <= 1.0:
        ap.error(f"--class-nms-iou: {args.class_nms_iou} is outside [0, 1]")
    args.box_width_scale = width_scales(ap, args.box_width_scale)
    return exit_code("peers_kitti", lambda: run(args))


if __name__ == "__main__":
    sys.exit(main())
