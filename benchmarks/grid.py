"""Score many tracker settings on MOT15 sequences in one process (images decoded once, kept in memory).

    .venv/bin/python benchmarks/grid.py [--mot15 DIR] [--seqs A B] SETTINGS.jsonl
    .venv/bin/python benchmarks/grid.py --set key=value ...

Each line of SETTINGS.jsonl is a JSON object of overrides on the default preset (``{"preset": "paper"}`` picks
the base). Prints one line per setting: combined HOTA, MOTA, IDF1 and per-sequence MOTA; with ``--json`` also
writes every result. Used to choose the defaults and to produce the ablation table in the README.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import yaml

from stmot_ros.cli import default_mot15
from stmot_ros.core.config import preset
from stmot_ros.evaluation import evaluate
from stmot_ros.mot15 import MOTSequence, find_sequences, read_mot_file
from stmot_ros.runner import needs_images, track_sequence


def markdown_table(results: list[dict]) -> str:
    """Combined HOTA/MOTA/IDF1/IDS/FP/FN and per-sequence MOTA of each named setting, as Markdown."""
    seqs = list(results[0]["sequences"]) if results else []
    head = "| setting | HOTA | MOTA | IDF1 | IDS | FP | FN | " + " | ".join(f"MOTA {s}" for s in seqs) + " |"
    lines = [head, "|" + "---|" * (7 + len(seqs))]
    for r in results:
        c = r["combined"]
        per = " | ".join(f"{r['sequences'][s]['MOTA']:.1f}" for s in seqs)
        lines.append(f"| {r['name']} | {c['HOTA']:.1f} | {c['MOTA']:.1f} | {c['IDF1']:.1f} | {c['IDS']} | "
                     f"{c['FP']} | {c['FN']} | {per} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("settings", nargs="?", type=Path, help="JSON-lines file of overrides")
    ap.add_argument("--set", action="append", default=[], help="one override KEY=VALUE (a single setting)")
    ap.add_argument("--mot15", type=Path, default=None)
    ap.add_argument("--seqs", nargs="*", default=None, help="sequence names (default: all found)")
    ap.add_argument("--json", type=Path, help="write all results here")
    ap.add_argument("--markdown", type=Path, help="write a Markdown table (rows named by a 'name' key)")
    args = ap.parse_args()
    if args.settings:
        settings = [json.loads(line) for line in args.settings.read_text().splitlines() if line.strip()]
    else:
        settings = [{k: yaml.safe_load(v) for k, v in (s.split("=", 1) for s in args.set)}]
    seqs = [MOTSequence.open(p) for p in find_sequences([args.mot15 or default_mot15()])]
    if args.seqs:
        seqs = [s for s in seqs if s.info.name in args.seqs]
    gts = {s.info.name: (read_mot_file(s.info.path / "gt" / "gt.txt", "gt", s.info.length), s.info.length)
           for s in seqs}
    images: dict[str, dict[int, object]] = {}
    results = []
    for overrides in settings:
        overrides = dict(overrides)
        name = overrides.pop("name", json.dumps(overrides))
        base = overrides.pop("preset", "default")
        cfg = preset(base).replace(**overrides)
        if needs_images(cfg) and not images:
            images = {s.info.name: {f: s.read_image(f) for f in s.frames()} for s in seqs}
        t0 = time.perf_counter()
        runs = {s.info.name: track_sequence(s, cfg, images=images.get(s.info.name)) for s in seqs}
        report = evaluate(gts, {n: r.rows for n, r in runs.items()})
        c = report.combined
        per = " ".join(f"{n[:8]}={report.sequences[n]['MOTA']:.1f}/{report.sequences[n]['IDF1']:.1f}"
                       for n in report.sequences)
        print(f"HOTA {c['HOTA']:5.1f} MOTA {c['MOTA']:5.1f} IDF1 {c['IDF1']:5.1f} IDS {c['IDS']:4d} "
              f"FP {c['FP']:5d} FN {c['FN']:5d} | {per} | {time.perf_counter() - t0:.1f}s | "
              f"{json.dumps(overrides)}", flush=True)
        results.append({"name": name, "preset": base, "overrides": overrides, **report.to_json(),
                        "fps": {n: r.fps for n, r in runs.items()}})
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n")
    if args.markdown:
        args.markdown.write_text(markdown_table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
