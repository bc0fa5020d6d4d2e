"""The `paper` preset on MOT15 with each reading of the paper swapped for its alternative (docs/fidelity.md).

    .venv/bin/python benchmarks/paper_readings.py [--mot15 DIR] [--json paper_readings.json]

Where the paper is vague the tracker makes one reading; this runs the ``paper`` preset as shipped and then with
one reading at a time replaced by the alternative, on the shared MOT15 sequences (images decoded once), and
prints combined HOTA, MOTA and IDF1 per row. The alternatives that are tracker settings are set as such; the
others are swapped in here only, by subclassing the tracker (they are not options of the product):

* ``ilda: projected subspace``: compare colour histograms by the cosine of their ILDA projections X W (clipped
  at 0) instead of weighting each histogram bin by the diagonal form of the ILDA directions;
* ``hs: zero start``: Horn-Schunck starts every frame from zero flow instead of the previous frame's flow;
* ``eq. 6: -ln form``: the Bhattacharyya distance as -ln(sum sqrt(p q)) instead of the Hellinger form
  sqrt(1 - sum sqrt(p q));
* ``eq. 6: with the Gaussian's prefactor``: the similarity times 1 / (sqrt(2 pi) sigma);
* ``eq. 4: no cap``: the search radius grows without ``search_radius_max``;
* settings: the gate rule, half the ILDA weighting, two stripes, and the 2-stripe gate preset of before.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator
from unittest import mock

import numpy as np

from stmot_ros.cli import default_mot15
from stmot_ros.core import multiclass, similarity, tracker as tracker_module
from stmot_ros.core.config import TrackerConfig, preset
from stmot_ros.evaluation import evaluate
from stmot_ros.mot15 import MOTSequence, find_sequences, read_mot_file
from stmot_ros.runner import track_sequence


class ProjectedLDA(tracker_module.Tracker):
    """The spatial term as the cosine of the ILDA projections (plain cosine until ILDA has a projection)."""

    def _similarity(self, cand: Any, det_idx: np.ndarray, pred: Any) -> np.ndarray:
        ilda = self._ilda
        plain = similarity.cosine_similarity

        def projected(models: np.ndarray, dets: np.ndarray, _weights: np.ndarray) -> np.ndarray:
            if ilda.projection is None:
                return plain(models, dets)
            return np.clip(plain(ilda.transform(models), ilda.transform(dets)), 0.0, 1.0)
        with mock.patch.object(similarity, "cosine_similarity", projected):
            return super()._similarity(cand, det_idx, pred)


class ZeroStartFlow(tracker_module.Tracker):
    """Horn-Schunck from zero flow on every frame."""

    def _flow(self, image: np.ndarray | None) -> Any:
        self._prev_flow = None
        return super()._flow(image)


def _log_bhattacharyya(a: np.ndarray, b: np.ndarray, sigma: float) -> np.ndarray:
    coeff = np.sqrt(np.clip(a, 0, None)) @ np.sqrt(np.clip(b, 0, None)).T
    d = -np.log(np.clip(coeff, 1e-12, None))
    return np.exp(-d * d / (2.0 * sigma * sigma))


def _with_prefactor(a: np.ndarray, b: np.ndarray, sigma: float) -> np.ndarray:
    return PLAIN_BHATTACHARYYA(a, b, sigma) / (math.sqrt(2.0 * math.pi) * sigma)


PLAIN_BHATTACHARYYA = similarity.bhattacharyya_similarity


@contextmanager
def swapped(tracker_class: type | None = None, bhattacharyya: Callable[..., np.ndarray] | None = None
            ) -> Iterator[None]:
    """The tracker class the runner's multi-class tracker builds, and eq. 6's function, for one run."""
    with mock.patch.object(multiclass, "Tracker", tracker_class or tracker_module.Tracker), \
            mock.patch.object(similarity, "bhattacharyya_similarity", bhattacharyya or PLAIN_BHATTACHARYYA):
        yield


def rows(paper: TrackerConfig) -> list[tuple[str, TrackerConfig, dict[str, Any]]]:
    """(name, config, swaps) of each run: the preset, then one reading replaced at a time."""
    return [
        ("paper preset as shipped", paper, {}),
        ("ilda: projected subspace (not diagonal weights)", paper, {"tracker_class": ProjectedLDA}),
        ("ilda: half weighting (ilda_blend 0.5)", paper.replace(ilda_blend=0.5), {}),
        ("hs: zero start (not warm-started)", paper, {"tracker_class": ZeroStartFlow}),
        ("eq. 6: -ln form (not Hellinger)", paper, {"bhattacharyya": _log_bhattacharyya}),
        ("eq. 6: with the Gaussian's prefactor", paper, {"bhattacharyya": _with_prefactor}),
        ("eq. 4: no cap on the search radius", paper.replace(search_radius_max=100.0), {}),
        ("colour: two stripes per box (hist_stripes 2)", paper.replace(hist_stripes=2), {}),
        ("threshold as a gate (association_rule gate)", paper.replace(association_rule="gate"), {}),
        ("the preset before: gate, ilda_blend 0.5, 2 stripes", paper.replace(
            association_rule="gate", ilda_blend=0.5, hist_stripes=2), {}),
    ]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mot15", type=Path, default=None)
    ap.add_argument("--json", type=Path, help="write every result here")
    args = ap.parse_args()
    seqs = [MOTSequence.open(p) for p in find_sequences([args.mot15 or default_mot15()])]
    gts = {s.info.name: (read_mot_file(s.info.path / "gt" / "gt.txt", "gt", s.info.length), s.info.length)
           for s in seqs}
    images = {s.info.name: {f: s.read_image(f) for f in s.frames()} for s in seqs}
    results = []
    for name, cfg, swaps in rows(preset("paper")):
        t0 = time.perf_counter()
        with swapped(**swaps):
            runs = {s.info.name: track_sequence(s, cfg, images=images[s.info.name]) for s in seqs}
        c = evaluate(gts, {n: r.rows for n, r in runs.items()}).combined
        print(f"| {name} | {c['HOTA']:.1f} | {c['MOTA']:.1f} | {c['IDF1']:.1f} | ({time.perf_counter() - t0:.0f} s)",
              flush=True)
        results.append({"name": name, "HOTA": c["HOTA"], "MOTA": c["MOTA"], "IDF1": c["IDF1"]})
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
