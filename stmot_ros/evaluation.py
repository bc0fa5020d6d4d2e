"""Scoring MOTChallenge-format tracker results against ground truth with TrackEval's metric classes.

The metrics are computed by ``trackeval.metrics.HOTA``, ``CLEAR`` and ``Identity`` (the PyPI ``trackeval``
package, a packaging of Jonathon Luiten's TrackEval) on data dicts built here, the way
``MotChallenge2DBox.get_preprocessed_seq_data`` builds them for the MOT15 benchmark: no distractor
preprocessing, every gt row whose flag (column 7) is non-zero counts, similarity is the IoU of tlwh boxes and
CLEAR/Identity match at IoU >= 0.5. TrackEval's file-based dataset and evaluator classes are not used.

Arrays: gt rows are ``(frame, id, x, y, w, h, flag, ...)`` and result rows ``(frame, id, x, y, w, h, score,
...)``; boxes are tlwh in pixels, frames are 1-based, extra columns are ignored.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from trackeval.metrics import CLEAR, HOTA, Identity

from stmot_ros.errors import DatasetError, EvaluationError, StmotError

METRICS: tuple[str, ...] = ("HOTA", "MOTA", "MOTP", "IDF1", "MT", "ML", "FP", "FN", "IDS", "Frag")
# HOTA's factors (detection, association, localisation accuracy; percent), reported beside METRICS
HOTA_PARTS: tuple[str, ...] = ("DetA", "AssA", "LocA")
"""Metric names of :class:`SequenceScores`, in the column order of the paper's Table I."""
PERCENT_METRICS: tuple[str, ...] = ("HOTA", "MOTA", "MOTP", "IDF1")
"""Metrics reported as percentages (0-100 floats); the others are integer counts."""
_EPS = np.finfo(float).eps


def _metric_objects() -> tuple[HOTA, CLEAR, Identity]:
    """Fresh TrackEval metric instances (CLEAR/Identity threshold 0.5, no config printing)."""
    return (HOTA(), CLEAR({"THRESHOLD": 0.5, "PRINT_CONFIG": False}),
            Identity({"THRESHOLD": 0.5, "PRINT_CONFIG": False}))


@dataclass
class SequenceScores:
    """Scores of one sequence.

    ``metrics`` maps each name of :data:`METRICS` to a value: HOTA/MOTA/MOTP/IDF1 in percent (0-100 floats,
    HOTA averaged over TrackEval's 19 alpha thresholds, MOTP = mean IoU of CLEAR matches), MT/ML as numbers of
    gt trajectories, FP/FN/IDS/Frag as integer counts. ``raw`` holds TrackEval's per-metric result dicts
    (keyed ``"HOTA"``, ``"CLEAR"``, ``"Identity"``) from which sequences are combined.
    """

    metrics: dict[str, float | int]
    num_frames: int
    num_gt_dets: int
    num_gt_ids: int
    num_tracker_dets: int
    num_tracker_ids: int
    raw: dict[str, dict[str, Any]] = field(default_factory=dict, repr=False)


@dataclass
class EvaluationReport:
    """Per-sequence and combined scores; ``combined`` is TrackEval's ``combine_sequences`` over raw stats."""

    sequences: dict[str, dict[str, float | int]]
    combined: dict[str, float | int]
    warnings: list[str] = field(default_factory=list)  # e.g. incomplete results scored with allow_incomplete

    def to_json(self) -> dict[str, dict]:
        """``{"sequences": {name: {metric: value}}, "combined": {metric: value}}`` with plain Python numbers."""
        return {"sequences": {name: dict(m) for name, m in self.sequences.items()},
                "combined": dict(self.combined)}

    def table(self) -> str:
        """Aligned text table (tabulate's ``simple`` format): one row per sequence, then a rule and COMBINED;
        columns ``Sequence`` and :data:`METRICS` (percentages with 1 decimal, counts as integers)."""
        from tabulate import SEPARATING_LINE, tabulate

        def cells(name: str, m: dict[str, float | int]) -> list[str]:
            return [name] + [f"{m[k]:.1f}" if k in PERCENT_METRICS else str(int(m[k])) for k in METRICS]

        rows: list[Any] = [cells(name, m) for name, m in self.sequences.items()]
        rows += [SEPARATING_LINE, cells("COMBINED", self.combined)]
        return tabulate(rows, headers=["Sequence", *METRICS], disable_numparse=True,
                        colalign=["left"] + ["right"] * len(METRICS))


def _as_rows(arr: np.ndarray, min_cols: int, what: str, name: str) -> np.ndarray:
    """``arr`` as a float64 (N, >=min_cols) array; an empty array of any shape becomes (0, min_cols)."""
    a = np.asarray(arr, dtype=np.float64)
    if a.size == 0:
        return np.zeros((0, min_cols))
    if a.ndim == 1:
        a = a[np.newaxis, :]
    if a.ndim != 2 or a.shape[1] < min_cols:
        raise EvaluationError(f"{name}: {what} must have rows of at least {min_cols} columns, got shape {a.shape}")
    if not np.isfinite(a[:, :6]).all():
        raise EvaluationError(f"{name}: {what} has non-finite frame/id/box values")
    return a


def _check_frames_ids(a: np.ndarray, num_frames: int, what: str, name: str) -> None:
    """Frames must be integers in 1..num_frames, ids integers, and no id may repeat within a frame."""
    frames, ids = a[:, 0], a[:, 1]
    bad = (frames != np.round(frames)) | (frames < 1) | (frames > num_frames)
    if bad.any():
        i = int(np.argmax(bad))
        raise EvaluationError(f"{name}: {what} row {i + 1} has frame {frames[i]:g} outside the sequence's "
                              f"frames 1..{num_frames}")
    if (ids != np.round(ids)).any():
        i = int(np.argmax(ids != np.round(ids)))
        raise EvaluationError(f"{name}: {what} row {i + 1} has non-integer id {ids[i]:g}")
    pairs = a[:, :2].astype(np.int64)
    uniq, counts = np.unique(pairs, axis=0, return_counts=True)
    if (counts > 1).any():
        f, i = uniq[int(np.argmax(counts > 1))]
        raise EvaluationError(f"{name}: {what} has id {i} more than once in frame {f}")


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU matrix (len(a), len(b)) of tlwh boxes, as TrackEval's ``_calculate_box_ious`` (degenerate boxes -> 0)."""
    a0, a1 = a[:, None, :2], a[:, None, :2] + a[:, None, 2:4]
    b0, b1 = b[None, :, :2], b[None, :, :2] + b[None, :, 2:4]
    wh = np.maximum(np.minimum(a1, b1) - np.maximum(a0, b0), 0.0)
    inter = wh[..., 0] * wh[..., 1]
    area_a, area_b = a[:, 2] * a[:, 3], b[:, 2] * b[:, 3]
    union = area_a[:, None] + area_b[None, :] - inter
    inter[area_a <= _EPS, :] = 0.0
    inter[:, area_b <= _EPS] = 0.0
    ok = union > _EPS
    inter[~ok] = 0.0
    return inter / np.where(ok, union, 1.0)


def _split_by_frame(a: np.ndarray, num_frames: int) -> tuple[list[np.ndarray], list[np.ndarray], int]:
    """Per frame 1..num_frames: ids relabelled to 0..K-1, and tlwh boxes; plus K (number of distinct ids)."""
    a = a[np.argsort(a[:, 0], kind="stable")]
    uniq, labels = np.unique(a[:, 1].astype(np.int64), return_inverse=True)
    bounds = np.searchsorted(a[:, 0], np.arange(1, num_frames + 2), side="left")
    ids = [labels[bounds[t]:bounds[t + 1]].astype(int) for t in range(num_frames)]
    boxes = [a[bounds[t]:bounds[t + 1], 2:6] for t in range(num_frames)]
    return ids, boxes, len(uniq)


def _to_metrics(hota: dict[str, Any], clear: dict[str, Any], ident: dict[str, Any]) -> dict[str, float | int]:
    """Our metric dict from TrackEval result dicts (fractions -> percent, counts -> int)."""
    return {"HOTA": 100.0 * float(np.mean(hota["HOTA"])), "MOTA": 100.0 * float(clear["MOTA"]),
            "MOTP": 100.0 * float(clear["MOTP"]), "IDF1": 100.0 * float(ident["IDF1"]),
            "MT": int(clear["MT"]), "ML": int(clear["ML"]), "FP": int(clear["CLR_FP"]),
            "FN": int(clear["CLR_FN"]), "IDS": int(clear["IDSW"]), "Frag": int(clear["Frag"]),
            "DetA": 100.0 * float(np.mean(hota["DetA"])), "AssA": 100.0 * float(np.mean(hota["AssA"])),
            "LocA": 100.0 * float(np.mean(hota["LocA"]))}


def score_sequence(gt: np.ndarray, results: np.ndarray, num_frames: int, *,
                   name: str = "sequence") -> SequenceScores:
    """Score one sequence; ``name`` is only used in error messages. See the module docstring for array layouts.

    Raises EvaluationError when a frame lies outside 1..num_frames, ids are not integers or repeat in a frame.
    """
    if int(num_frames) != num_frames or num_frames < 1:
        raise EvaluationError(f"{name}: num_frames must be a positive integer, got {num_frames!r}")
    num_frames = int(num_frames)
    g = _as_rows(gt, 7, "ground truth", name)
    r = _as_rows(results, 6, "results", name)
    _check_frames_ids(g, num_frames, "ground truth", name)
    _check_frames_ids(r, num_frames, "results", name)
    g = g[g[:, 6].astype(np.int64) != 0]  # TrackEval: zero_marked = flag cast to int
    gt_ids, gt_boxes, num_gt_ids = _split_by_frame(g, num_frames)
    tr_ids, tr_boxes, num_tr_ids = _split_by_frame(r, num_frames)
    data = {"num_timesteps": num_frames, "seq": name,
            "num_gt_dets": len(g), "num_tracker_dets": len(r), "num_gt_ids": num_gt_ids,
            "num_tracker_ids": num_tr_ids, "gt_ids": gt_ids, "tracker_ids": tr_ids,
            "gt_dets": gt_boxes, "tracker_dets": tr_boxes,
            "similarity_scores": [box_iou(gb, tb) for gb, tb in zip(gt_boxes, tr_boxes)]}
    hota, clear, ident = _metric_objects()
    raw = {"HOTA": hota.eval_sequence(data), "CLEAR": clear.eval_sequence(data),
           "Identity": ident.eval_sequence(data)}
    return SequenceScores(metrics=_to_metrics(raw["HOTA"], raw["CLEAR"], raw["Identity"]),
                          num_frames=num_frames, num_gt_dets=len(g), num_gt_ids=num_gt_ids,
                          num_tracker_dets=len(r), num_tracker_ids=num_tr_ids, raw=raw)


def evaluate_sequence(gt: np.ndarray, results: np.ndarray, num_frames: int) -> dict[str, float | int]:
    """Metrics of one sequence (keys :data:`METRICS`); see :func:`score_sequence`."""
    return score_sequence(gt, results, num_frames).metrics


def combine(scores: dict[str, SequenceScores]) -> dict[str, float | int]:
    """TrackEval's ``combine_sequences`` over the raw per-sequence stats (sums and TP-weighted averages)."""
    if not scores:
        raise EvaluationError("no sequences to combine")
    hota, clear, ident = _metric_objects()
    return _to_metrics(hota.combine_sequences({n: s.raw["HOTA"] for n, s in scores.items()}),
                       clear.combine_sequences({n: s.raw["CLEAR"] for n, s in scores.items()}),
                       ident.combine_sequences({n: s.raw["Identity"] for n, s in scores.items()}))


def evaluate(gt_by_seq: dict[str, tuple[np.ndarray, int]],
             res_by_seq: dict[str, np.ndarray]) -> EvaluationReport:
    """Score every sequence of ``gt_by_seq`` (name -> (gt array, num_frames)) against ``res_by_seq[name]``.

    Result sequences absent from ``gt_by_seq`` are ignored. Raises EvaluationError naming the sequence when a gt
    sequence has no results or a result frame lies outside the sequence.
    """
    missing = [name for name in gt_by_seq if name not in res_by_seq]
    if missing:
        raise EvaluationError(f"no tracker results for sequence(s): {', '.join(missing)}")
    scores = {name: score_sequence(gt, res_by_seq[name], num_frames, name=name)
              for name, (gt, num_frames) in gt_by_seq.items()}
    return EvaluationReport(sequences={n: s.metrics for n, s in scores.items()}, combined=combine(scores))


def load_results(path: Path | str, num_frames: int) -> np.ndarray:
    """Read a MOTChallenge results file into (N, 7) float64 rows ``frame, id, x, y, w, h, score``.

    Uses ``stmot_ros.mot15.read_mot_file``; its DatasetError (naming ``file:line``, e.g. a frame beyond
    ``num_frames``) is re-raised as EvaluationError with the same message.
    """
    from stmot_ros.mot15 import read_mot_file  # imported here: evaluation on arrays needs no file reader

    try:
        return read_mot_file(path, kind="results", num_frames=num_frames)
    except DatasetError as e:
        raise EvaluationError(str(e)) from e


def _load_gt(gt_file: Path, num_frames: int, name: str) -> np.ndarray:
    """The gt rows of ``gt_file``; EvaluationError when no box of it counts (empty, or every flag 0), since
    every score against no ground truth is meaningless (TrackEval gives MOTA = -FP * 100)."""
    from stmot_ros.mot15 import read_mot_file

    gt = read_mot_file(gt_file, kind="gt", num_frames=num_frames)
    if len(gt) == 0:
        raise EvaluationError(f"{gt_file}: empty ground truth (no rows) for sequence {name}: nothing to score "
                              f"against")
    if not (gt[:, 6].astype(np.int64) != 0).any():
        raise EvaluationError(f"{gt_file}: every one of its {len(gt)} rows has flag (column 7) 0, which is "
                              f"ignored: no ground truth for sequence {name} to score against")
    return gt


def _load_sequence_results(results_dir: Path, name: str, num_frames: int, allow_incomplete: bool,
                           warnings: list[str], topic: str) -> np.ndarray:
    """``results_dir/<name>.txt`` (refused when its ``.incomplete`` sidecar marks it, unless
    ``allow_incomplete``), else the ``topic`` of the recorded bag ``results_dir/<name>/`` (refused when the
    recording is incomplete, unless ``allow_incomplete``)."""
    from stmot_ros.bags.completeness import read_sidecar
    from stmot_ros.bags.writer import is_bag

    res_file = results_dir / f"{name}.txt"
    bag = results_dir / name
    if res_file.is_file():
        info = read_sidecar(res_file)
        if info is not None:
            if not allow_incomplete:
                raise EvaluationError(f"{res_file}: results of an incomplete recording ({info.reason}): "
                                      f"{info.counts()}; pass --allow-incomplete to score them anyway")
            warnings.append(f"{res_file}: results of an incomplete recording ({info.reason}): {info.counts()}")
        return load_results(res_file, num_frames)
    if is_bag(bag):
        from stmot_ros.bags.export import read_recording_rows

        try:
            rows, _count, _clock, _remap, info = read_recording_rows(bag, topic, allow_incomplete=allow_incomplete)
        except StmotError as e:  # BagError: a damaged or incomplete bag, a missing topic
            raise EvaluationError(str(e)) from None
        if info is not None:
            warnings.append(f"{bag}: an incomplete recording ({info.reason}): {info.counts()} on {topic}")
        return rows
    raise EvaluationError(f"{res_file}: no results for sequence {name} (neither {name}.txt nor a recorded bag "
                          f"{name}/ in {results_dir})")


def evaluate_folders(gt_paths: list[Path], results_dir: Path, *, allow_incomplete: bool = False,
                     topic: str = "/tracks") -> EvaluationReport:
    """Score the results of every sequence found under ``gt_paths`` against its gt.

    Each gt path is a MOTChallenge sequence folder or a folder of them. A sequence's results are
    ``results_dir/<sequence>.txt`` or, when there is none, the ``topic`` of the recorded bag
    ``results_dir/<sequence>/`` (``stmot replay --record``). Results of an incomplete recording (the bag's
    ``stmot.complete: "false"``, or the ``.txt.incomplete`` sidecar ``stmot export --allow-incomplete``
    writes) are refused unless ``allow_incomplete``; then :attr:`EvaluationReport.warnings` says how many
    frames are missing. A sequence without ``gt/gt.txt``, with an empty one, or without results raises
    :class:`EvaluationError` naming the file.
    """
    from stmot_ros.mot15 import MOTSequence, find_sequences

    gt_by_seq: dict[str, tuple[np.ndarray, int]] = {}
    res_by_seq: dict[str, np.ndarray] = {}
    warnings: list[str] = []
    if not Path(results_dir).is_dir():
        raise EvaluationError(f"{results_dir}: results folder not found")
    try:
        for seq_dir in find_sequences(gt_paths):
            info = MOTSequence.open(seq_dir).info
            gt_file = seq_dir / "gt" / "gt.txt"
            if not gt_file.is_file():
                raise EvaluationError(f"{gt_file}: no ground truth for sequence {info.name}")
            gt_by_seq[info.name] = (_load_gt(gt_file, info.length, info.name), info.length)
            res_by_seq[info.name] = _load_sequence_results(Path(results_dir), info.name, info.length,
                                                           allow_incomplete, warnings, topic)
    except DatasetError as e:
        raise EvaluationError(str(e)) from e
    report = evaluate(gt_by_seq, res_by_seq)
    report.warnings.extend(warnings)
    return report
