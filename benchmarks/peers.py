"""Side-by-side benchmark of our tracker and re-implemented peers (SORT, IOU tracker, ByteTrack) on MOT15.

    .venv/bin/python benchmarks/peers.py [--mot15 DIR] [--seqs A B] [--json OUT] [--markdown OUT] [--repeats 3]

All trackers see the same public detections (``det/det.txt``, ACF on these sequences) in the same run. For each
peer: (a) its published defaults, with score thresholds converted to detector units by **score / 100** (ACF
scores lie in about -0.3..127, the papers' thresholds assume [0, 1]); (b) a fixed 20-setting grid over its main
knobs in detector units, reporting the best setting for HOTA, MOTA and IDF1 separately (that is tuning on the
test sequences, so an optimistic bound for the peer). Metrics are combined over the sequences (TrackEval via
``stmot_ros.evaluation``). Speed: tracker-only frames/s per sequence, detections pre-loaded, median of
``--repeats`` interleaved runs, for every peer at its defaults and for our tracker with image features off.
Our default preset (image features on) is scored from one ``track_sequence`` run (images decoded on the fly,
decoding excluded from its fps).
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import itertools  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

sys.path[0] = str(Path(__file__).resolve().parents[1])  # repo root, so that benchmarks.peers is the package

from benchmarks.peers import bytetrack, iou_tracker, sort  # noqa: E402
from benchmarks.peers.common import Frame, PeerOutput, rows_from_outputs  # noqa: E402
from stmot_ros.cli import default_mot15  # noqa: E402
from stmot_ros.core.config import preset  # noqa: E402
from stmot_ros.core.fixed_lag import FixedLagOutput  # noqa: E402
from stmot_ros.core.tracker import FrameInput, Tracker  # noqa: E402
from stmot_ros.evaluation import evaluate  # noqa: E402
from stmot_ros.mot15 import MOTSequence, find_sequences, read_mot_file  # noqa: E402
from stmot_ros.runner import track_sequence  # noqa: E402

SCORE_SCALE = 100.0  # defaults: a [0, 1] threshold t of a paper becomes t * 100 in ACF units
METRICS = ("HOTA", "MOTA", "IDF1")
RunFn = Callable[[list[Frame], dict[str, Any], float], list[list[PeerOutput]]]


@dataclass(frozen=True)
class Peer:
    """A peer tracker: ``run(frames, settings, frame_rate)``, its defaults (detector units) and a 20-point grid."""

    name: str
    run: RunFn
    defaults: dict[str, Any]
    grid: list[dict[str, Any]] = field(default_factory=list)


def _sort(frames: list[Frame], s: dict[str, Any], frame_rate: float) -> list[list[PeerOutput]]:
    return sort.run(frames, sort.SortParams(**s))


def _iou(frames: list[Frame], s: dict[str, Any], frame_rate: float) -> list[list[PeerOutput]]:
    return iou_tracker.run(frames, iou_tracker.IOUParams(**s))


def _byte(frames: list[Frame], s: dict[str, Any], frame_rate: float) -> list[list[PeerOutput]]:
    return bytetrack.run(frames, bytetrack.ByteParams(**s, frame_rate=frame_rate))


def peers() -> list[Peer]:
    """The three peers with defaults and grids; every score threshold in ACF detector units."""
    sort_grid = [{"score_threshold": st, "iou_threshold": it, "max_age": ma, "min_hits": mh}
                 for st, it, (ma, mh) in itertools.product([-np.inf, 10.0, 20.0, 30.0, 40.0], [0.3, 0.2],
                                                           [(1, 3), (3, 2)])]
    iou_grid = [{"sigma_l": sl, "sigma_h": sh, "sigma_iou": si, "t_min": tm}
                for (sl, sh), si, tm in itertools.product([(0.0, 30.0), (0.0, 50.0), (0.0, 70.0), (10.0, 50.0),
                                                           (20.0, 60.0)], [0.3, 0.5], [2, 5])]
    byte_grid = [{"track_thresh": tt, "new_track_thresh": tt + 10.0, "low_thresh": lt, "match_thresh": mt}
                 for tt, lt, mt in itertools.product([20.0, 30.0, 40.0, 50.0, 60.0], [0.0, 10.0], [0.8, 0.7])]
    return [
        Peer("SORT", _sort, {"score_threshold": -np.inf, "iou_threshold": 0.3, "max_age": 1, "min_hits": 3},
             sort_grid),
        Peer("IOU tracker", _iou, {"sigma_l": 0.0 * SCORE_SCALE, "sigma_h": 0.5 * SCORE_SCALE,
                                   "sigma_iou": 0.5, "t_min": 2}, iou_grid),
        Peer("ByteTrack", _byte, {"track_thresh": 0.6 * SCORE_SCALE, "new_track_thresh": 0.7 * SCORE_SCALE,
                                  "low_thresh": 0.1 * SCORE_SCALE, "match_thresh": 0.8, "track_buffer": 30},
             byte_grid),
    ]


def label(settings: dict[str, Any]) -> str:
    """Compact ``key=value`` text of a setting (``-inf`` shown as ``off``)."""
    short = {"score_threshold": "score>=", "iou_threshold": "iou", "max_age": "age", "min_hits": "hits",
             "sigma_l": "σl", "sigma_h": "σh", "sigma_iou": "σiou", "t_min": "tmin", "track_thresh": "high",
             "new_track_thresh": "new", "low_thresh": "low", "match_thresh": "match", "track_buffer": "buffer"}
    parts = []
    for k, v in settings.items():
        v = "off" if isinstance(v, float) and np.isinf(v) else f"{v:g}" if isinstance(v, float) else str(v)
        parts.append(f"{short.get(k, k)}{'' if short.get(k, '').endswith('=') else '='}{v}")
    return " ".join(parts) or "defaults"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mot15", type=Path, default=None, help="MOT15 folder (default: STMOT_MOT15 or ../shared/mot15)")
    ap.add_argument("--seqs", nargs="*", default=None, help="sequence names (default: all found)")
    ap.add_argument("--json", type=Path, help="write every result (all grid points, timings) here")
    ap.add_argument("--markdown", type=Path, help="write the Markdown table here")
    ap.add_argument("--repeats", type=int, default=3, help="timing runs per tracker and sequence (median)")
    args = ap.parse_args()
    t_start = time.perf_counter()
    seqs = [MOTSequence.open(p) for p in find_sequences([args.mot15 or default_mot15()])]
    if args.seqs:
        seqs = [s for s in seqs if s.info.name in args.seqs]
    names = [s.info.name for s in seqs]
    gts = {s.info.name: (read_mot_file(s.info.path / "gt" / "gt.txt", "gt", s.info.length), s.info.length)
           for s in seqs}
    dets = {s.info.name: [s.detections[f] for f in s.frames()] for s in seqs}
    frames = {n: [(d.boxes, d.scores) for d in ds] for n, ds in dets.items()}
    rate = {s.info.name: s.info.frame_rate for s in seqs}

    def score(rows: dict[str, np.ndarray]) -> dict[str, Any]:
        return evaluate(gts, rows).to_json()

    def run_peer(peer: Peer, settings: dict[str, Any]) -> dict[str, Any]:
        rows = {n: rows_from_outputs(peer.run(frames[n], settings, rate[n])) for n in names}
        return {"peer": peer.name, "settings": {k: (None if isinstance(v, float) and np.isinf(v) else v)
                                                for k, v in settings.items()}, "label": label(settings),
                **score(rows)}

    def run_ours(cfg: Any, n: str) -> tuple[float, np.ndarray]:
        tracker = Tracker(cfg)
        lagged: FixedLagOutput[int] = FixedLagOutput.for_config(cfg)
        out = []
        t0 = time.perf_counter()
        for f, d in enumerate(dets[n], start=1):
            tracker.step(FrameInput(d))
            out.extend(lagged.push(f, tracker.last_snapshots))
        out.extend(lagged.flush())
        elapsed = time.perf_counter() - t0
        rows = [(f, o.track_id, *o.box, o.score) for f, outs in out for o in outs]
        return elapsed, np.array(rows, dtype=np.float64).reshape(-1, 7)

    # ---- speed: tracker-only, detections pre-loaded, interleaved repeats, median
    bare = preset("default").replace(spatial=False, temporal=False)
    peer_list = peers()
    times: dict[str, dict[str, list[float]]] = {p.name: {n: [] for n in names} for p in peer_list}
    times["ours (no image features)"] = {n: [] for n in names}
    bare_rows: dict[str, np.ndarray] = {}
    for _ in range(args.repeats):
        for n in names:
            for p in peer_list:
                t0 = time.perf_counter()
                p.run(frames[n], p.defaults, rate[n])
                times[p.name][n].append(time.perf_counter() - t0)
            elapsed, bare_rows[n] = run_ours(bare, n)
            times["ours (no image features)"][n].append(elapsed)
    fps = {k: {n: len(frames[n]) / statistics.median(v[n]) for n in names} for k, v in times.items()}

    # ---- accuracy
    results: list[dict[str, Any]] = []
    table: list[tuple[str, str, dict[str, Any], dict[str, float] | None, str | None]] = []
    for p in peer_list:
        d = run_peer(p, p.defaults) | {"kind": "defaults"}
        results.append(d)
        table.append((p.name, "defaults: " + label(p.defaults), d["combined"], fps[p.name], None))
        grid = []
        for s in p.grid:
            r = run_peer(p, s) | {"kind": "grid"}
            grid.append(r)
            c = r["combined"]
            print(f"{p.name:12s} HOTA {c['HOTA']:5.1f} MOTA {c['MOTA']:5.1f} IDF1 {c['IDF1']:5.1f} | {r['label']}",
                  flush=True)
        results.extend(grid)
        for m in METRICS:
            best = max(grid, key=lambda r: r["combined"][m])
            table.append((p.name, f"best {m} of {len(grid)}: {best['label']}", best["combined"], None, m))
    ours_bare = score(bare_rows) | {"peer": "ours", "kind": "no image features"}
    runs = {s.info.name: track_sequence(s, preset("default")) for s in seqs}
    ours = score({n: r.rows for n, r in runs.items()}) | {"peer": "ours", "kind": "default preset"}
    ours_fps = {n: r.fps for n, r in runs.items()}
    results += [ours_bare, ours]
    table.append(("ours", "default preset (colour feature on; fps of 1 run)", ours["combined"], ours_fps, None))
    table.append(("ours", "default preset, image features off", ours_bare["combined"],
                  fps["ours (no image features)"], None))

    head = ("| peer | setting | HOTA | MOTA | IDF1 | IDS | FP | FN | " + " | ".join(f"fps {n}" for n in names) + " |")
    lines = [head, "|" + "---|" * (8 + len(names))]
    for peer_name, setting, c, f, best in table:
        vals = [f"**{c[m]:.1f}**" if m == best else f"{c[m]:.1f}" for m in METRICS]
        fcells = [f"{f[n]:.0f}" if f else "" for n in names]
        lines.append(f"| {peer_name} | {setting} | {' | '.join(vals)} | {c['IDS']} | {c['FP']} | {c['FN']} | "
                     + " | ".join(fcells) + " |")
    ratio = {n: fps["ours (no image features)"][n] / fps["SORT"][n] for n in names}
    lines.append("")
    lines.append("Speed ratio, ours (image features off) / SORT, tracker-only fps: "
                 + ", ".join(f"{n} {ratio[n]:.2f}x" for n in names) + ".")
    md = "\n".join(lines) + "\n"
    print()
    print(md)
    elapsed = time.perf_counter() - t_start
    print(f"total {elapsed:.0f} s")
    if args.json:
        args.json.write_text(json.dumps({"results": results, "fps": fps, "ours_default_fps": ours_fps,
                                         "fps_ratio_ours_no_features_to_sort": ratio,
                                         "score_scale_for_defaults": SCORE_SCALE, "seconds": elapsed},
                                        indent=1) + "\n")
    if args.markdown:
        args.markdown.write_text(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
