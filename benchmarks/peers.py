"""Side-by-side benchmark of our tracker and its peers (SORT, IOU tracker, ByteTrack, norfair) on MOT15.

    .venv/bin/python benchmarks/peers.py [--mot15 DIR] [--seqs A B] [--json OUT] [--markdown OUT] [--repeats 3]

All trackers see the same public detections (``det/det.txt``, ACF on these sequences) in the same run. The peers
get the scores mapped to [0, 1] by ``clip(score / 100, 0, 1)`` (:mod:`benchmarks.peers.scores`; our tracker takes
raw scores). For each peer: (a) its published defaults, (b) a grid of about 25 settings over its main knobs
(:mod:`benchmarks.peers.registry`), reporting the best setting for HOTA, MOTA and IDF1 separately (that is
tuning on the test sequences, so an optimistic bound for the peer). The IOU tracker decides whether to keep a
track when the track ends, so it is labelled offline. Metrics are combined over the sequences (TrackEval via
``stmot_ros.evaluation``). Speed: tracker-only frames/s per sequence, detections pre-loaded, median of
``--repeats`` interleaved runs, for every peer at its defaults and for our tracker with image features off; our
presets with image features on are scored from one ``track_sequence`` run each (decoding excluded from its fps).
The last lines state the best peer per metric (online peers, and all peers) and our margins over them.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

sys.path[0] = str(Path(__file__).resolve().parents[1])  # repo root, so that benchmarks.peers is the package

from benchmarks.outputs import finish  # noqa: E402
from benchmarks.peers import norfair_peer  # noqa: E402
from benchmarks.peers.common import rows_from_outputs  # noqa: E402
from benchmarks.peers.registry import Peer, label, peers  # noqa: E402
from benchmarks.peers.scores import ACF_MAP, map_frames  # noqa: E402
from stmot_ros.cli import default_mot15  # noqa: E402
from stmot_ros.core.config import preset  # noqa: E402
from stmot_ros.core.fixed_lag import FixedLagOutput  # noqa: E402
from stmot_ros.core.tracker import FrameInput, Tracker  # noqa: E402
from stmot_ros.evaluation import evaluate  # noqa: E402
from stmot_ros.mot15 import MOTSequence, find_sequences, read_mot_file  # noqa: E402
from stmot_ros.runner import track_sequence  # noqa: E402

METRICS = ("HOTA", "MOTA", "IDF1")
OURS_PRESETS = ("default", "near-online")
TableRow = tuple[str, str, dict[str, Any], dict[str, float] | None, str | None]


def margins(ours: dict[str, Any], best: dict[str, tuple[str, float]]) -> str:
    """"+a HOTA, +b MOTA, +c IDF1" of ``ours`` over ``best`` (metric -> (peer, value))."""
    return ", ".join(f"{ours[m] - best[m][1]:+.1f} {m}" for m in METRICS)


def best_peers(results: list[dict[str, Any]], online_only: bool) -> dict[str, tuple[str, float]]:
    """Per metric, (peer title, value) of the best peer row (defaults or grid)."""
    rows = [r for r in results if r["peer"] != "ours" and (r["online"] or not online_only)]
    out = {}
    for m in METRICS:
        r = max(rows, key=lambda r: r["combined"][m])
        out[m] = (r["title"], float(r["combined"][m]))
    return out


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
    frames = {n: map_frames([(d.boxes, d.scores) for d in ds], ACF_MAP) for n, ds in dets.items()}
    rate = {s.info.name: s.info.frame_rate for s in seqs}
    if not norfair_peer.available():
        print("norfair is not installed (pip install norfair): its rows are left out", file=sys.stderr)

    def score(rows: dict[str, np.ndarray]) -> dict[str, Any]:
        return evaluate(gts, rows).to_json()

    def run_peer(peer: Peer, settings: dict[str, Any], kind: str) -> dict[str, Any]:
        rows = {n: rows_from_outputs(peer.run(frames[n], settings, rate[n])) for n in names}
        return {"peer": peer.name, "title": peer.title, "online": peer.online, "kind": kind,
                "settings": settings, "label": label(settings), **score(rows)}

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
    peer_list = peers("mot15")
    bare_name = "ours (no image features)"
    times: dict[str, dict[str, list[float]]] = {p.name: {n: [] for n in names} for p in peer_list}
    times[bare_name] = {n: [] for n in names}
    bare_rows: dict[str, np.ndarray] = {}
    for _ in range(args.repeats):
        for n in names:
            for p in peer_list:
                t0 = time.perf_counter()
                p.run(frames[n], p.defaults, rate[n])
                times[p.name][n].append(time.perf_counter() - t0)
            elapsed, bare_rows[n] = run_ours(bare, n)
            times[bare_name][n].append(elapsed)
    fps = {k: {n: len(frames[n]) / statistics.median(v[n]) for n in names} for k, v in times.items()}

    # ---- accuracy
    results: list[dict[str, Any]] = []
    table: list[TableRow] = []
    for p in peer_list:
        d = run_peer(p, p.defaults, "defaults")
        results.append(d)
        table.append((p.title, "defaults: " + label(p.defaults), d["combined"], fps[p.name], None))
        grid = []
        for s in p.grid:
            r = run_peer(p, s, "grid")
            grid.append(r)
            c = r["combined"]
            print(f"{p.name:12s} HOTA {c['HOTA']:5.1f} MOTA {c['MOTA']:5.1f} IDF1 {c['IDF1']:5.1f} | {r['label']}",
                  flush=True)
        results.extend(grid)
        for m in METRICS:
            best = max(grid, key=lambda r: r["combined"][m])
            table.append((p.title, f"best {m} of {len(grid)}: {best['label']}", best["combined"], None, m))
    ours: dict[str, dict[str, Any]] = {}
    ours_fps: dict[str, dict[str, float]] = {}
    for name in OURS_PRESETS:
        runs = {s.info.name: track_sequence(s, preset(name)) for s in seqs}
        ours[name] = score({n: r.rows for n, r in runs.items()}) | {"peer": "ours", "kind": f"{name} preset",
                                                                    "online": name != "near-online"}
        ours_fps[name] = {n: r.fps for n, r in runs.items()}
        results.append(ours[name])
        note = "online" if name != "near-online" else "each frame reported 5 frames late"
        table.append(("ours", f"{name} preset ({note}; colour feature on; fps of 1 run)", ours[name]["combined"],
                      ours_fps[name], None))
    ours_bare = score(bare_rows) | {"peer": "ours", "kind": "default preset, image features off", "online": True}
    results.append(ours_bare)
    table.append(("ours", "default preset, image features off", ours_bare["combined"], fps[bare_name], None))

    head = ("| peer | setting | HOTA | MOTA | IDF1 | IDS | FP | FN | " + " | ".join(f"fps {n}" for n in names) + " |")
    lines = [head, "|" + "---|" * (8 + len(names))]
    for peer_name, setting, c, f, best in table:
        vals = [f"**{c[m]:.1f}**" if m == best else f"{c[m]:.1f}" for m in METRICS]
        fcells = [f"{f[n]:.0f}" if f else "" for n in names]
        lines.append(f"| {peer_name} | {setting} | {' | '.join(vals)} | {c['IDS']} | {c['FP']} | {c['FN']} | "
                     + " | ".join(fcells) + " |")
    ratio = {n: fps[bare_name][n] / fps["SORT"][n] for n in names}
    best_online, best_all = best_peers(results, True), best_peers(results, False)
    lines += ["", "Speed ratio, ours (image features off) / SORT, tracker-only fps: "
              + ", ".join(f"{n} {ratio[n]:.2f}x" for n in names) + "."]
    for title, best in (("online peer", best_online), ("peer, offline included", best_all)):
        lines.append(f"Best {title}: " + ", ".join(f"{m} {v:.1f} ({p})" for m, (p, v) in best.items())
                     + "; ours `default` " + margins(ours["default"]["combined"], best)
                     + ", `near-online` " + margins(ours["near-online"]["combined"], best) + ".")
    finish(lines, t_start, args.markdown, args.json, {
        "results": results, "fps": fps, "ours_fps": ours_fps, "fps_ratio_ours_no_features_to_sort": ratio,
        "best_online_peer": best_online, "best_peer": best_all, "score_map": ACF_MAP.describe()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
