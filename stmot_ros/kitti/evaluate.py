"""Scoring KITTI tracking results against ``label_02`` with TrackEval's ``Kitti2DBox`` dataset class.

TrackEval's public classes do the work, driven with a config dict as :mod:`stmot_ros.evaluation` drives the
metrics for MOT15: ``trackeval.datasets.Kitti2DBox`` reads the files and applies the KITTI rules, unchanged
(classes car and pedestrian evaluated separately; Van is a distractor of car and Person_sitting of pedestrian,
as are ground-truth boxes truncated > 0 or occluded > 2: a result box matched to one is removed, and so is the
ground-truth box; a result box that matches nothing is removed when its height is <= 25 px or more than half of
it lies in a DontCare region), and ``trackeval.metrics.HOTA``, ``CLEAR`` and ``Identity`` (IoU >= 0.5) score
the sequences, which ``combine_sequences`` combines. TrackEval's ``Evaluator`` (which prints and writes files)
is not used.

The files are staged in a temporary folder laid out as ``Kitti2DBox`` expects::

    gt/evaluate_tracking.seqmap.training     "<seq> empty 000000 <num_frames>" per sequence
    gt/label_02/<seq>.txt                     the label file, blank lines dropped and Person_sitting written
                                              Person (TrackEval 1.3.0's name of that class: it cannot read
                                              "Person_sitting", which KITTI writes)
    trackers/<name>/data/<seq>.txt            the results, validated and rewritten by :func:`write_kitti_results`
"""
from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from stmot_ros.kitti.dataset import find_kitti_sequences
from stmot_ros.kitti.errors import KittiError, KittiEvaluationError
from stmot_ros.kitti.results import KittiTracks, read_kitti_results, write_kitti_results

KITTI_EVAL_CLASSES: tuple[str, ...] = ("car", "pedestrian")
"""The classes TrackEval's Kitti2DBox evaluates (its only valid ones)."""
KITTI_METRICS: tuple[str, ...] = ("HOTA", "DetA", "AssA", "LocA", "MOTA", "MOTP", "IDF1", "MT", "ML", "FP", "FN",
                                  "IDS", "Frag")
"""Metric names of every score dict; HOTA..IDF1 in percent (0-100), the others integer counts."""
PERCENT_METRICS: tuple[str, ...] = ("HOTA", "DetA", "AssA", "LocA", "MOTA", "MOTP", "IDF1")
_TRACKER = "stmot"


@dataclass
class KittiClassScores:
    """Scores of one class: ``sequences`` name -> metrics, ``combined`` over the sequences (TrackEval's
    ``combine_sequences``); ``gt_tracks``/``gt_boxes`` per sequence, the ground truth that counts (after the
    distractor rules); ``raw`` TrackEval's result dicts per sequence and metric."""

    sequences: dict[str, dict[str, float | int]]
    combined: dict[str, float | int]
    gt_tracks: dict[str, int] = field(default_factory=dict)
    gt_boxes: dict[str, int] = field(default_factory=dict)
    raw: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict, repr=False)

    def table(self) -> str:
        """Aligned text table (tabulate ``simple``): a row per sequence, a rule, COMBINED; columns
        :data:`KITTI_METRICS` (percentages with 1 decimal, counts as integers)."""
        from tabulate import SEPARATING_LINE, tabulate

        def cells(name: str, m: dict[str, float | int]) -> list[str]:
            return [name] + [f"{m[k]:.1f}" if k in PERCENT_METRICS else str(int(m[k])) for k in KITTI_METRICS]

        rows: list[Any] = [cells(n, m) for n, m in self.sequences.items()]
        rows += [SEPARATING_LINE, cells("COMBINED", self.combined)]
        return tabulate(rows, headers=["Sequence", *KITTI_METRICS], disable_numparse=True,
                        colalign=["left"] + ["right"] * len(KITTI_METRICS))


@dataclass
class KittiEvaluationReport:
    """Scores per class (keys of :data:`KITTI_EVAL_CLASSES` that were evaluated)."""

    classes: dict[str, KittiClassScores]
    warnings: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """``{"classes": {cls: {"sequences": {name: {metric: value}}, "combined": {...}}}}``, plain numbers."""
        return {"classes": {c: {"sequences": {n: dict(m) for n, m in s.sequences.items()},
                                "combined": dict(s.combined)} for c, s in self.classes.items()}}

    def table(self) -> str:
        """One table per class (:meth:`KittiClassScores.table`), each under a line naming the class."""
        return "\n\n".join(f"{c}\n{s.table()}" for c, s in self.classes.items())


def _metric_objects() -> tuple[Any, Any, Any]:
    from trackeval.metrics import CLEAR, HOTA, Identity

    return (HOTA(), CLEAR({"THRESHOLD": 0.5, "PRINT_CONFIG": False}),
            Identity({"THRESHOLD": 0.5, "PRINT_CONFIG": False}))


def _to_metrics(hota: dict[str, Any], clear: dict[str, Any], ident: dict[str, Any]) -> dict[str, float | int]:
    """Our metric dict from TrackEval's result dicts (fractions -> percent, counts -> int)."""
    return {"HOTA": 100.0 * float(np.mean(hota["HOTA"])), "DetA": 100.0 * float(np.mean(hota["DetA"])),
            "AssA": 100.0 * float(np.mean(hota["AssA"])), "LocA": 100.0 * float(np.mean(hota["LocA"])),
            "MOTA": 100.0 * float(clear["MOTA"]), "MOTP": 100.0 * float(clear["MOTP"]),
            "IDF1": 100.0 * float(ident["IDF1"]), "MT": int(clear["MT"]), "ML": int(clear["ML"]),
            "FP": int(clear["CLR_FP"]), "FN": int(clear["CLR_FN"]), "IDS": int(clear["IDSW"]),
            "Frag": int(clear["Frag"])}


def _stage_labels(src: Path, dst: Path) -> None:
    """Copy a label file for TrackEval: blank lines dropped, type Person_sitting written Person."""
    try:
        text = src.read_text(encoding="utf-8-sig")
    except OSError as e:
        raise KittiEvaluationError(f"{src}: cannot read ground truth: {e.strerror or e}") from None
    out = []
    for line in text.split("\n"):
        f = line.split()
        if not f:
            continue
        if len(f) > 2 and f[2] == "Person_sitting":
            f[2] = "Person"
        out.append(" ".join(f))
    dst.write_text("".join(s + "\n" for s in out), encoding="utf-8")


def evaluate_kitti(ground_truth: Mapping[str, tuple[Path | str, int]], results: Mapping[str, KittiTracks],
                   classes: tuple[str, ...] | list[str] = KITTI_EVAL_CLASSES) -> KittiEvaluationReport:
    """Score ``results[seq]`` against every sequence of ``ground_truth`` (seq -> (label file, number of frames)).

    Result sequences that ``ground_truth`` does not name are ignored. KittiEvaluationError naming the sequence
    when one has no results, a results frame lies outside 0..num_frames-1, a class is not car or pedestrian, or
    TrackEval refuses the staged files."""
    from trackeval.datasets import Kitti2DBox
    from trackeval.utils import TrackEvalException

    classes = [c.lower() for c in classes]
    bad = [c for c in classes if c not in KITTI_EVAL_CLASSES]
    if bad or not classes:
        raise KittiEvaluationError(f"class(es) {', '.join(bad) or 'none'}: Kitti2DBox evaluates car and pedestrian")
    if not ground_truth:
        raise KittiEvaluationError("no sequences to score")
    missing = [s for s in ground_truth if s not in results]
    if missing:
        raise KittiEvaluationError(f"no tracker results for sequence(s): {', '.join(missing)}")
    with tempfile.TemporaryDirectory(prefix="stmot-kitti-eval-") as tmp:
        gt_dir, tr_dir = Path(tmp) / "gt", Path(tmp) / "trackers"
        (gt_dir / "label_02").mkdir(parents=True)
        data_dir = tr_dir / _TRACKER / "data"
        data_dir.mkdir(parents=True)
        seqmap = []
        for seq, (label_file, num_frames) in ground_truth.items():
            tracks = results[seq]
            late = tracks.frames >= num_frames
            if late.any():
                raise KittiEvaluationError(f"sequence {seq}: results frame {int(tracks.frames[late][0])} is beyond "
                                           f"the sequence's frames 0..{num_frames - 1}")
            _stage_labels(Path(label_file), gt_dir / "label_02" / f"{seq}.txt")
            try:
                write_kitti_results(data_dir / f"{seq}.txt", tracks)
            except KittiError as e:
                raise KittiEvaluationError(f"sequence {seq}: {e}") from None
            seqmap.append(f"{seq} empty 000000 {int(num_frames):06d}\n")
        (gt_dir / "evaluate_tracking.seqmap.training").write_text("".join(seqmap), encoding="utf-8")
        config = {"GT_FOLDER": str(gt_dir), "TRACKERS_FOLDER": str(tr_dir), "OUTPUT_FOLDER": str(Path(tmp) / "out"),
                  "TRACKERS_TO_EVAL": [_TRACKER], "CLASSES_TO_EVAL": list(classes), "SPLIT_TO_EVAL": "training",
                  "INPUT_AS_ZIP": False, "PRINT_CONFIG": False, "TRACKER_SUB_FOLDER": "data"}
        try:
            dataset = Kitti2DBox(config)
            raw_by_seq = {seq: dataset.get_raw_seq_data(_TRACKER, seq) for seq in ground_truth}
            per_class = {c: {seq: dataset.get_preprocessed_seq_data(raw, c) for seq, raw in raw_by_seq.items()}
                         for c in classes}
        except TrackEvalException as e:
            raise KittiEvaluationError(f"TrackEval's Kitti2DBox refused the staged files: {e}") from None
    report: dict[str, KittiClassScores] = {}
    for c, data_by_seq in per_class.items():
        hota, clear, ident = _metric_objects()
        raw = {seq: {"HOTA": hota.eval_sequence(d), "CLEAR": clear.eval_sequence(d),
                     "Identity": ident.eval_sequence(d)} for seq, d in data_by_seq.items()}
        combined = _to_metrics(hota.combine_sequences({s: r["HOTA"] for s, r in raw.items()}),
                               clear.combine_sequences({s: r["CLEAR"] for s, r in raw.items()}),
                               ident.combine_sequences({s: r["Identity"] for s, r in raw.items()}))
        report[c] = KittiClassScores(
            sequences={s: _to_metrics(r["HOTA"], r["CLEAR"], r["Identity"]) for s, r in raw.items()},
            combined=combined, gt_tracks={s: int(d["num_gt_ids"]) for s, d in data_by_seq.items()},
            gt_boxes={s: int(d["num_gt_dets"]) for s, d in data_by_seq.items()}, raw=raw)
    return KittiEvaluationReport(report)


def evaluate_kitti_folder(kitti_root: Path | str, results_dir: Path | str, *, sequences: list[str] | None = None,
                          classes: tuple[str, ...] | list[str] = KITTI_EVAL_CLASSES) -> KittiEvaluationReport:
    """Score ``results_dir/<seq>.txt`` (KITTI results, :func:`read_kitti_results`) against ``label_02`` of every
    sequence of ``kitti_root`` (or those named). KittiEvaluationError naming the folder or file that is missing
    (no ``label_02/``, no results file) and KittiError naming the ``file:line`` that is malformed."""
    results_dir = Path(results_dir)
    if not results_dir.is_dir():
        raise KittiEvaluationError(f"{results_dir}: results folder not found")
    if not (Path(kitti_root) / "label_02").is_dir():
        raise KittiEvaluationError(f"{Path(kitti_root) / 'label_02'}: no ground truth folder to score against")
    gt: dict[str, tuple[Path, int]] = {}
    res: dict[str, KittiTracks] = {}
    for seq in find_kitti_sequences(kitti_root, sequences, with_detections=False):
        f = results_dir / f"{seq.name}.txt"
        if not f.is_file():
            raise KittiEvaluationError(f"{f}: no results for sequence {seq.name}")
        gt[seq.name] = (seq.label_file, seq.num_frames)
        res[seq.name] = read_kitti_results(f, seq.num_frames)
    return evaluate_kitti(gt, res, classes)
