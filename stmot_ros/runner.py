"""Run the tracker over MOTChallenge sequences: the library behind ``stmot track`` and ``stmot bench``.

Typed functions with no printing; the CLI adds progress bars and tables. Output problems (``-o`` a file, no
permission, disk full, ``<sequence>.txt`` a folder) raise OutputError naming the path; results are written
atomically (:func:`stmot_ros.mot15.write_mot_results`), so a failed sequence leaves the earlier ones intact.
"""
from __future__ import annotations

import os
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from stmot_ros.core.config import TrackerConfig
from stmot_ros.core.fixed_lag import FixedLagOutput
from stmot_ros.core.multiclass import MultiClassTracker
from stmot_ros.core.track import TrackExit, TrackOutput
from stmot_ros.core.tracker import STAGES, FrameInput, Tracker
from stmot_ros.errors import DatasetError, ImageError, OutputError
from stmot_ros.mot15 import MOTSequence, write_mot_results
from stmot_ros.sidecar import Sidecar, load_sidecar


def needs_images(cfg: TrackerConfig) -> bool:
    """True when the config uses an image feature (spatial or temporal)."""
    return cfg.spatial or cfg.temporal


@dataclass(frozen=True)
class TrackRun:
    """Result of tracking one sequence: MOTChallenge rows (K, 7) frame,id,x,y,w,h,score and timing;
    ``bad_images`` the (frame, reason) of images tracked without image features (``skip_bad_images``);
    ``exits`` the (frame, exit) of each track that left the safe-distance circle; ``calibrated`` whether frames
    carried a camera model and ego poses (from a sidecar)."""

    name: str
    rows: np.ndarray
    frames: int
    tracker_seconds: float
    total_seconds: float
    bad_images: tuple[tuple[int, str], ...] = ()
    exits: tuple[tuple[int, TrackExit], ...] = ()
    calibrated: bool = False

    @property
    def fps(self) -> float:
        """Tracker-only frames per second (image decoding excluded)."""
        return self.frames / self.tracker_seconds if self.tracker_seconds > 0 else float("inf")


def track_sequence(seq: MOTSequence, cfg: TrackerConfig,
                   on_frame: Callable[[int], None] | None = None,
                   images: dict[int, np.ndarray] | None = None, calibrate: bool = True,
                   skip_bad_images: bool = False,
                   on_bad_image: Callable[[int, str], None] | None = None) -> TrackRun:
    """Track every frame of ``seq``; images are decoded on the fly unless ``images`` holds them already.

    With ``calibrate`` and a calibration sidecar in the folder (:mod:`stmot_ros.sidecar`), frames carry the
    camera model and ego pose, so the tracker places detections in the world and applies the safe distance;
    the sidecar's odometry is placed in time by the frame rate, so a sequence whose frame rate was assumed
    (no ``seqinfo.ini``, none given) raises DatasetError then. An image that is truncated, corrupt or
    undecodable raises ImageError naming the file, or with ``skip_bad_images`` that frame is tracked without
    image features (motion only), ``on_bad_image(frame, reason)`` is called and the run lists it. The tracker
    is the node's (:class:`~stmot_ros.core.multiclass.MultiClassTracker`; MOTChallenge detections are unlabelled,
    one class), so that the node over a bag of the sequence gives these rows.
    """
    tracker = MultiClassTracker(cfg)
    lagged: FixedLagOutput[int] = FixedLagOutput.for_config(cfg)
    use_images = needs_images(cfg)
    side = _sidecar(seq) if calibrate else None
    rows: list[tuple[float, ...]] = []
    bad: list[tuple[int, str]] = []
    exits: list[tuple[int, TrackExit]] = []
    tracker_time = 0.0
    t_start = time.perf_counter()
    for frame in seq.frames():
        image = None
        if use_images and images is not None:
            image = images[frame]
        elif use_images:
            try:
                image = seq.read_image(frame)
            except ImageError as e:
                if not skip_bad_images:
                    raise
                bad.append((frame, str(e)))
                if on_bad_image is not None:
                    on_bad_image(frame, str(e))
        t0 = time.perf_counter()
        camera, pose = (side.camera, side.pose(frame)) if side is not None else (None, None)
        tracker.step(FrameInput(seq.detections[frame], image, camera, pose))
        due = lagged.push(frame, tracker.last_snapshots)
        tracker_time += time.perf_counter() - t0
        exits += [(frame, e) for e in tracker.exits]
        _add_rows(rows, due)
        if on_frame is not None:
            on_frame(frame)
    _add_rows(rows, lagged.flush())
    total = time.perf_counter() - t_start
    arr = np.array(rows, dtype=np.float64).reshape(-1, 7)
    return TrackRun(seq.info.name, arr, len(seq.frames()), tracker_time, total, tuple(bad), tuple(exits),
                    side is not None)


def _sidecar(seq: MOTSequence) -> Sidecar | None:
    side = load_sidecar(seq.info.path, seq.info.frame_rate)
    if side is not None and seq.info.frame_rate_assumed:
        raise DatasetError(f"{seq.info.path / 'seqinfo.ini'}: missing, and the frame rate places the odometry "
                           f"of {seq.info.path / 'odom.csv'} in time: give the frame rate (--frame-rate)")
    return side


def _add_rows(rows: list[tuple[float, ...]], due: list[tuple[int, list[TrackOutput]]]) -> None:
    for frame, outputs in due:
        for o in outputs:
            rows.append((frame, o.track_id, *o.box, o.score))


def prepare_output(out_dir: Path) -> None:
    """Create the results folder ``out_dir`` (and its parents) and check that files can be made in it, so
    that a bad ``-o`` fails before any tracking. OutputError naming the folder otherwise."""
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"{out_dir}: is a file, not a folder to write <sequence>.txt results into")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(f"{out_dir}: cannot create the results folder: {e.strerror or e}") from e
    if not os.access(out_dir, os.W_OK | os.X_OK):
        raise OutputError(f"{out_dir}: no permission to write in the results folder")


def results_path(out_dir: Path, name: str) -> Path:
    """``out_dir/<name>.txt``; OutputError when something other than a file is in its place."""
    path = out_dir / f"{name}.txt"
    if path.exists() and not path.is_file():
        raise OutputError(f"{path}: is a folder (or not a regular file), not a results file")
    return path


def save_run(run: TrackRun, out_dir: Path, exits: bool = False) -> Path:
    """Write ``out_dir/<sequence>.txt`` in MOTChallenge format atomically, and with ``exits`` its exits
    (:mod:`stmot_ros.exits`); returns the results path. OutputError naming the path when one cannot be
    written (the previous file, if any, is left as it was)."""
    prepare_output(out_dir)
    path = results_path(out_dir, run.name)
    write_mot_results(path, run.rows)
    from stmot_ros.bags.completeness import remove_sidecar  # here: stmot_ros.bags loads rosbags
    remove_sidecar(path)  # these results are whole: an incomplete marker of earlier results does not apply
    if exits:
        from stmot_ros.exits import exits_path, write_exits
        write_exits(exits_path(out_dir, run.name), run.exits)
    return path


@dataclass(frozen=True)
class BenchResult:
    """Median tracker frames/s and per-stage milliseconds per frame (stages of the all-features run).

    ``fps``: spatial and temporal features both on (the most expensive setting); ``fps_config``: the config
    as given; ``fps_no_features``: both image features off (motion only, no image needed).
    """

    fps: float
    fps_config: float
    fps_no_features: float
    stages_ms: dict[str, float]

    def to_json(self) -> dict[str, object]:
        return {"fps": self.fps, "fps_config": self.fps_config, "fps_no_features": self.fps_no_features,
                "stages_ms": self.stages_ms}


def bench_sequence(seq: MOTSequence, cfg: TrackerConfig, repeats: int = 3) -> BenchResult:
    """Time the tracker on ``seq`` with images decoded beforehand; medians over ``repeats`` runs."""
    images = {f: seq.read_image(f) for f in seq.frames()}
    dets = {f: seq.detections[f] for f in seq.frames()}
    n = len(seq.frames())

    def one(c: TrackerConfig) -> tuple[float, dict[str, float]]:
        imgs = images if needs_images(c) else None
        tracker = Tracker(c)
        lagged: FixedLagOutput[int] = FixedLagOutput.for_config(c)
        t0 = time.perf_counter()
        for f in seq.frames():
            tracker.step(FrameInput(dets[f], None if imgs is None else imgs[f]))
            lagged.push(f, tracker.last_snapshots)
        elapsed = time.perf_counter() - t0
        return n / elapsed, {s: 1000.0 * tracker.stage_seconds[s] / n for s in STAGES}

    full_cfg = cfg.replace(spatial=True, temporal=True)
    bare_cfg = cfg.replace(spatial=False, temporal=False, motion=True)
    full, given, bare = [], [], []
    for _ in range(repeats):  # interleaved, so drifts in machine load hit every setting alike
        full.append(one(full_cfg))
        given.append(one(cfg)[0])
        bare.append(one(bare_cfg)[0])
    stages = {s: statistics.median(r[1][s] for r in full) for s in STAGES}
    return BenchResult(statistics.median(r[0] for r in full), statistics.median(given),
                       statistics.median(bare), stages)
