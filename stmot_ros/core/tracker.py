"""The online spatiotemporal tracker: one :meth:`Tracker.step` per frame, as named steps.

clean -> calibrate -> predict -> features -> gate -> score -> assign (two passes) -> update -> leave -> spawn
-> retire -> report -> learn. Each step is a function of its own module (docs/tracker.md lists them); this module
only orders them and owns the tracks. Boxes are tlwh pixels at the edges, xywh inside the Kalman state.

Choices beyond the paper (each switchable in :class:`TrackerConfig`, scored in docs/results.md's ablation):
* a motion term, the IoU of the Kalman-predicted box with the detection, fused with the two feature terms;
* a second association pass (ByteTrack-style): detections between the low and high score thresholds (or below
  a fixed ``high_confidence``) can only extend unmatched confirmed tracks, by IoU;
* adaptive score thresholds from running quantiles of the stream's scores (detection module);
* camera-motion compensation from the images (``image_motion_compensation``) where the odometry does not give
  the motion (no camera model or ego pose, or a pose that did not change): the predicted boxes moved by the
  camera's motion between frames (:mod:`camera_motion`);
* while the images show the camera standing still, the Kalman filter takes a detection's width and height as
  measured less steadily than its centre (``std_measurement_size_still``), so the reported size follows the
  detector's jitter less;
* while the images show the camera standing still, the detections of people near it found only in part (their
  legs: beyond the detector's largest boxes) raised to the height the stream's confident boxes give a person at
  that foot row (``height_line``, :mod:`height_line`);
* ``box_width_scale``: detection boxes narrowed (or widened) about their centres before NMS, for a detector whose
  boxes are steadily wider than the objects (a lidar detector's 3D boxes projected to the image);
* early confirmation of tracks whose detections score in the top quantile of the stream;
* reporting: confirmed tracks are reported through up to ``report_max_misses`` missed frames with their
  predicted box (``report_max_misses_still`` while the images show the camera standing still), and at most
  ``report_misses_per_hit`` missed frames per association they have had (a young track is more often a false
  detection), and not while the mean score of their detections is below a stream quantile;
* the colour cosine is rescaled from [``spatial_floor``, 1] to [0, 1], because histograms of different people
  are already alike.

Learning (the feature histories and ILDA taking in the frame's matches and new tracks, and letting go of the
retired ones) comes after the report, since the report does not depend on it: a caller may publish the frame's
tracks first and call :meth:`Tracker.learn` afterwards (``step(frame, learn=False)``), so that the learning
overlaps with the next frame's transport. The next step learns first if it was not called; either way the
tracker's results are the same.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Callable, Iterator

import numpy as np

from stmot_ros.core import camera_motion, safe_exit
from stmot_ros.core import kalman_filter as kf
from stmot_ros.core.appearance import color_histograms
from stmot_ros.core.association import Assignment, assign, by_iou
from stmot_ros.core.calibration import CameraModel, EgoPose, within_safe_distance, world_positions_and_distances
from stmot_ros.core.config import TrackerConfig
from stmot_ros.core.detection import Detections, ScoreQuantiles, clean
from stmot_ros.core.ego_motion import compensate, ground_velocity, moving_feet, velocity_trust
from stmot_ros.core.ground_position import size_prior_arrays
from stmot_ros.core.height_line import FORGET_AFTER_MOVING, HeightLine, near_camera
from stmot_ros.core.ilda import IncrementalLDA
from stmot_ros.core.optical_flow import FlowField, grid_scale, horn_schunck, to_flow_grey
from stmot_ros.core.similarity import fused_similarity
from stmot_ros.core.track import FeatureModel, Track, TrackExit, TrackOutput, TrackSnapshot, TrackState

STAGES = ("clean", "predict", "flow", "features", "assignment", "update")


@dataclass(frozen=True)
class FrameInput:
    """One frame for the tracker.

    ``detections``: boxes tlwh pixels + scores. ``image``: BGR uint8 (H, W, 3), needed by the spatial and
    temporal features (without it they are skipped for this frame). ``camera`` and ``ego_pose``: when both are
    given, detections are placed in the world (eqs. 2-3) and those beyond ``safe_distance`` eliminated; when
    either is missing that step is skipped. ``camera_motion``: the camera's motion since the last frame as a
    caller estimated it from the images (:class:`~stmot_ros.core.multiclass.MultiClassTracker` does it once for
    its classes), applied as given; None lets the tracker estimate it itself when ``image_motion_compensation``
    asks for it (:func:`camera_motion_of`).
    """

    detections: Detections
    image: np.ndarray | None = None
    camera: CameraModel | None = None
    ego_pose: EgoPose | None = None
    camera_motion: camera_motion.CameraMotion | None = None


@dataclass
class _Candidates:
    """The frame's cleaned detections with their per-detection features and world positions."""

    dets: Detections
    high: np.ndarray            # bool (M,): may start tracks / enter the first pass
    world_xy: np.ndarray | None  # (M, 2) metres or None
    spatial: np.ndarray | None  # (M, D) colour histograms
    temporal: np.ndarray | None  # (M, B) HOFs
    foot_xy: np.ndarray | None = None  # (M, 2) metres: the box feet on the ground (eqs. 2-3), or None


@dataclass
class _Learning:
    """A frame's learning, in the order it is applied: the first-pass matches' features, an ILDA solve, the new
    tracks' features, the retired tracks' ILDA classes removed (indices are rows of ``cand``)."""

    cand: _Candidates
    matched: list[tuple[Track, int]]
    solve: bool
    spawned: list[tuple[Track, int]]
    retired: list[int]


@dataclass
class _Predicted:
    """Kalman predictions of all live tracks for this frame, stacked in ``self.tracks`` order.

    ``mean`` (N, 8) / ``cov`` (N, 8, 8) xywh state; ``boxes`` (N, 4) tlwh; ``misses`` (N,) unassociated frames
    before this one (N of eq. 4).
    """

    mean: np.ndarray
    cov: np.ndarray
    boxes: np.ndarray
    misses: np.ndarray

    @staticmethod
    def empty() -> _Predicted:
        return _Predicted(np.zeros((0, 8)), np.zeros((0, 8, 8)), np.zeros((0, 4)), np.zeros(0))


class Tracker:
    """Online multi-object tracker. Not thread-safe; one instance per camera stream."""

    def __init__(self, config: TrackerConfig) -> None:
        self.config = config
        self._kalman, self._kalman_still = _kalman_params(config)
        self.stage_seconds: dict[str, float] = {s: 0.0 for s in STAGES}
        self.reset()

    def reconfigure(self, config: TrackerConfig) -> None:
        """Switch to ``config`` mid-stream, keeping the tracks when the state layout allows it.

        Changes of the feature layout (histogram bins or stripes, ILDA components), the score window or the
        flow grid reset the tracker; every other change takes effect from the next frame.
        """
        self.learn()  # the last frame's learning under the settings it was matched with
        old, self.config = self.config, config
        self._kalman, self._kalman_still = _kalman_params(config)
        layout = ("hist_bins_hue", "hist_bins_sat", "hist_bins_val", "hist_stripes", "ilda_components",
                  "ilda_regularization", "score_window", "flow_width", "feature_history", "hof_bins")
        if any(getattr(old, k) != getattr(config, k) for k in layout):
            self.reset()
        else:
            if old.image_motion_width != config.image_motion_width:
                self._camera_motion = camera_motion.ImageMotion(config.image_motion_width)
            if old.height_line_window != config.height_line_window:
                self._height_line = HeightLine(config.height_line_window)
            elif config.height_line and not old.height_line:  # the camera may have moved while it was off
                self._height_line.clear()

    def reset(self) -> None:
        """Forget every track and all stream statistics (e.g. when time jumps backwards)."""
        cfg = self.config
        self.tracks: list[Track] = []
        self.frame_count = 0
        self._next_id = 1
        self._scores = ScoreQuantiles(cfg.score_window)
        self._height_line = HeightLine(cfg.height_line_window)
        self._moving_frames = 0  # frames in a row the camera was not still (the height line forgets after a few)
        self._ilda = IncrementalLDA(cfg.feature_dim, cfg.ilda_components, cfg.ilda_regularization)
        self._prev_grey: np.ndarray | None = None
        self._prev_flow: np.ndarray | None = None
        self._prev_pose: EgoPose | None = None
        self._camera_motion = camera_motion.ImageMotion(cfg.image_motion_width)
        self._camera_still = False  # the last frame's camera motion from the images moved no corner noticeably
        self._pose: EgoPose | None = None
        self._outside: tuple[np.ndarray, np.ndarray] = (np.zeros((0, 4)), np.zeros((0, 2)))
        self.exits: list[TrackExit] = []  # tracks that left the safe-distance circle in the last frame
        self.last_snapshots: list[TrackSnapshot] = []  # every live track at the end of the last frame
        self._learning: _Learning | None = None  # the last frame's learning, until learn() applies it

    # ------------------------------------------------------------------ the frame loop
    def step(self, frame: FrameInput, learn: bool = True) -> list[TrackOutput]:
        """Process one frame; returns the confirmed tracks associated in it. ``learn=False`` leaves the
        frame's learning to :meth:`learn` (see the module docstring)."""
        self.learn()
        self.frame_count += 1
        self._pose = frame.ego_pose
        self.exits = []
        with self._timed("clean"):
            dets, high = clean(frame.detections, self._scores, self.config, self._near_camera(frame))
            dets, high, world, foot = self._calibrate(dets, high, frame)
        with self._timed("predict"):
            before = self._prev_pose
            ego = self._ego_motion(frame)
            pred = self._predict(self._image_motion(frame, before) or ego)
        with self._timed("flow"):
            flow = self._flow(frame.image)
        with self._timed("features"):
            cand = self._features(dets, high, world, frame.image, flow)
            cand.foot_xy = foot
        with self._timed("assignment"):
            first, second, to_learn = self._associate(cand, pred)
        with self._timed("update"):
            self._learning = todo = _Learning(cand, [], False, [], [])
            self._update(pred, cand, first, second, to_learn, todo)
            self._leave(pred, first, second)
            self._spawn(cand, first, todo)
            self._retire(todo)
        self.last_snapshots = self.snapshots()
        if learn:
            self.learn()
        return self._report(self.last_snapshots)

    def learn(self) -> None:
        """Apply the last frame's learning to the appearance models (nothing when it was applied already)."""
        todo, self._learning = self._learning, None
        if todo is None:
            return
        with self._timed("update"):
            for t, d in todo.matched:
                self._add_features(t, todo.cand, d)
            if todo.solve:
                self._ilda.solve()
            for t, d in todo.spawned:
                self._add_features(t, todo.cand, d)
            for track_id in todo.retired:
                self._ilda.remove_class(track_id)

    def _timed(self, stage: str) -> _StageTimer:
        return _StageTimer(self.stage_seconds, stage)

    # ------------------------------------------------------------------ 1. clean (detection.clean)
    def _near_camera(self, frame: FrameInput) -> Callable[[Detections], Detections] | None:
        """While the camera stands still (judged on the last frame's image motion: this step comes before the
        frame's own estimate): the frame's detections with those of people near the camera found in part
        raised to the height-against-foot-row line, which the confident boxes then teach
        (:func:`height_line.near_camera`); None when ``height_line`` is off, without an image (its height, and
        the stillness, come from it) or while the camera moves; a camera that moved for
        :data:`~height_line.FORGET_AFTER_MOVING` frames in a row may look at other ground, so the line is
        forgotten then."""
        cfg = self.config
        if not cfg.height_line or frame.image is None:
            return None
        if not self._camera_still:
            self._moving_frames += 1
            if self._moving_frames >= FORGET_AFTER_MOVING:
                self._height_line.clear()
            return None
        self._moving_frames = 0
        image_height = frame.image.shape[0]

        def adjust(dets: Detections) -> Detections:
            boxes = near_camera(self._height_line, dets.boxes, dets.scores,
                                self._scores.quantile(cfg.height_line_score_quantile), image_height,
                                cfg.height_line_ratio, cfg.height_line_min_fraction)
            return Detections(boxes, dets.scores, dets.labels)
        return adjust

    # ------------------------------------------------------------------ 2. calibrate
    def _calibrate(self, dets: Detections, high: np.ndarray,
                   frame: FrameInput) -> tuple[Detections, np.ndarray, np.ndarray | None, np.ndarray | None]:
        """Eqs. 2-3 and the safe-distance circle: the kept detections, their high flags, world positions and
        box feet on the ground (the same as the positions unless ``size_priors`` places them otherwise);
        skipped (None, None) without a camera model or ego pose."""
        if frame.camera is None or frame.ego_pose is None:
            return dets, high, None, None
        heights = footprints = None
        if self.config.size_priors and dets.labels is not None:
            heights, footprints = size_prior_arrays(dets.labels)
        world, dist = world_positions_and_distances(dets.boxes, frame.camera, frame.ego_pose, heights_m=heights,
                                                    footprints_m=footprints)
        foot = world if heights is None else world_positions_and_distances(dets.boxes, frame.camera,
                                                                           frame.ego_pose)[0]
        keep = within_safe_distance(dist, self.config.safe_distance)
        placed = ~keep & np.isfinite(world).all(axis=1)  # beyond the circle, but on the ground
        self._outside = (dets.boxes[placed], world[placed])
        return dets.select(keep), high[keep], world[keep], foot[keep]

    # ------------------------------------------------------------------ 3. predict
    def _ego_motion(self, frame: FrameInput) -> Callable[[np.ndarray], np.ndarray] | None:
        """What the vehicle's motion since the last frame does to the predicted boxes (beyond the paper; see
        :mod:`~stmot_ros.core.ego_motion`): a function of the predicted means, or None without camera model and
        ego poses of both frames, or with compensation off."""
        if frame.ego_pose is None or frame.camera is None:
            self._prev_pose = None
            return None
        before, self._prev_pose = self._prev_pose, frame.ego_pose
        cfg, cam, now = self.config, frame.camera, frame.ego_pose
        if before is None or not cfg.ego_motion_compensation:
            return None
        if not cfg.ego_motion_translation:  # the heading term alone, for every track
            return lambda mean: compensate(mean, np.full((len(mean), 2), np.nan), cam, before, now)
        feet = np.array([t.foot_xy if t.foot_xy is not None else _NAN2 for t in self.tracks],
                        dtype=np.float64).reshape(-1, 2)
        if cfg.ego_motion_velocity_gain <= 0.0 or cfg.ego_motion_velocity_distance <= 0.0:
            return lambda mean: compensate(mean, feet, cam, before, now)  # every object standing
        vel = np.array([t.foot_velocity if t.foot_velocity is not None else _NAN2 for t in self.tracks],
                       dtype=np.float64).reshape(-1, 2)
        # the pose (x, y, t) at which each foot was measured: its velocity is trusted by the distance from the
        # vehicle there and moves it from that stamp (no pose: no trust)
        measured = np.array([(t.world_pose.x, t.world_pose.y, t.world_pose.t) if t.world_pose is not None
                             else (np.nan, np.nan, now.t) for t in self.tracks], dtype=np.float64).reshape(-1, 3)
        trust = velocity_trust(np.hypot(*(feet - measured[:, :2]).T), cfg.ego_motion_velocity_distance)
        feet0, feet1 = moving_feet(feet, vel, measured[:, 2], trust, before, now)
        return lambda mean: compensate(mean, feet0, cam, before, now, feet1)

    def _learn_ground_velocity(self, t: Track, foot: np.ndarray | None) -> None:
        """Update the track's ground velocity with its foot measured now (before ``foot_xy`` and ``world_pose``
        are set to it); a frame without a foot on the ground forgets it, and so does a gain of 0 (a velocity
        learnt before would be stale when the gain is raised again)."""
        if foot is None or not np.isfinite(foot).all() or self.config.ego_motion_velocity_gain <= 0.0:
            t.foot_velocity = None  # no foot to follow, or not learning: start again from the next one
            return
        t.foot_velocity = ground_velocity(t.foot_velocity, t.foot_xy, _stamp(t.world_pose), foot,
                                          _stamp(self._pose), self.config.ego_motion_velocity_gain)

    def _image_motion(self, frame: FrameInput, before: EgoPose | None) -> Callable[[np.ndarray], np.ndarray] | None:
        """Where the odometry tells nothing of the camera's motion since the last frame (pose ``before``): the
        camera's motion from the images (beyond the paper; see :func:`camera_motion_of`), as a function of the
        predicted means; None when off, for a frame without image, or when no estimate could be made."""
        motion = camera_motion_of(self.config, frame, self._camera_motion, before)
        transform = None if motion is None else motion.transform
        self._camera_still = transform is not None and frame.image is not None and camera_motion.is_still(
            transform, frame.image.shape[1], frame.image.shape[0], self.config.still_camera_motion)
        if transform is None:
            return None
        return lambda mean: camera_motion.apply(mean, transform)

    def _predict(self, ego: Callable[[np.ndarray], np.ndarray] | None = None) -> _Predicted:
        if not self.tracks:
            return _Predicted.empty()
        mean, cov = kf.predict(np.stack([t.mean for t in self.tracks]),
                               np.stack([t.cov for t in self.tracks]), self._kalman)
        if ego is not None:
            mean = ego(mean)
        misses = np.empty(len(self.tracks))
        for i, t in enumerate(self.tracks):
            misses[i] = t.misses
            t.mean, t.cov = mean[i], cov[i]
            t.age += 1
            t.misses += 1
        return _Predicted(mean, cov, kf.xywh_to_tlwh(mean[:, :4]), misses)

    # ------------------------------------------------------------------ 5-6. features
    def _flow(self, image: np.ndarray | None) -> FlowField | None:
        cfg = self.config
        if not cfg.temporal or image is None:
            return None
        grey = to_flow_grey(image, cfg.flow_width)
        prev = self._prev_grey
        self._prev_grey = grey
        if prev is None or prev.shape != grey.shape:
            self._prev_flow = None
            return None
        flow = horn_schunck(prev, grey, cfg.flow_alpha, cfg.flow_iterations, init=self._prev_flow)
        self._prev_flow = flow
        return FlowField.from_flow(flow, grid_scale(image.shape, grey.shape), cfg.hof_bins)

    def _features(self, dets: Detections, high: np.ndarray, world: np.ndarray | None,
                  image: np.ndarray | None, flow: FlowField | None) -> _Candidates:
        cfg = self.config
        spatial = temporal = None
        if cfg.spatial and image is not None and len(dets):
            spatial = color_histograms(image, dets.boxes, cfg.hist_bins, stripes=cfg.hist_stripes)
        if flow is not None and len(dets):
            temporal = flow.hof(dets.boxes)
        return _Candidates(dets, high, world, spatial, temporal)

    # ------------------------------------------------------------------ 4 + 7. gate, score, assign
    def _associate(self, cand: _Candidates,
                   pred: _Predicted) -> tuple[Assignment, tuple[Assignment, np.ndarray] | None, np.ndarray]:
        """First pass: fused similarity, all tracks vs high detections. Second: confirmed leftovers vs low, IoU.
        Also which first-pass matches update their track's feature models (``association_rule``: with 'gate'
        every match, below-threshold pairs being rejected; with 'paper' every feasible pair matches and only
        those at or above the threshold update)."""
        cfg = self.config
        high_idx = np.flatnonzero(cand.high)
        similarity = self._similarity(cand, high_idx, pred)
        paper = cfg.association_rule == "paper"
        first = assign(similarity, 0.0 if paper else cfg.match_threshold)  # feasible similarities are >= 0
        learn = similarity[first.matches[:, 0], first.matches[:, 1]] >= cfg.match_threshold if paper else \
            np.ones(len(first.matches), dtype=bool)
        if not cfg.second_pass:
            return first, None, learn
        low_idx = np.flatnonzero(~cand.high)
        rest = [i for i in first.unmatched_tracks if self.tracks[i].is_confirmed]
        if not len(low_idx) or not rest:
            return first, None, learn
        rest_idx = np.asarray(rest, dtype=np.int64)
        second = by_iou(pred.boxes[rest_idx], cand.dets.boxes[low_idx], cfg.second_pass_iou).of_tracks(rest_idx)
        return first, (second, low_idx), learn

    def _similarity(self, cand: _Candidates, det_idx: np.ndarray, pred: _Predicted) -> np.ndarray:
        """Fused (tracks, det_idx) similarity with search-circle gating (eq. 4): the tracks' feature models
        gathered for :func:`similarity.fused_similarity`."""
        cfg = self.config
        if not self.tracks or not len(det_idx):
            return np.zeros((len(self.tracks), len(det_idx)))
        spatial = temporal = None
        if cfg.spatial and cand.spatial is not None:
            models = np.stack([t.spatial.mean if t.spatial is not None else np.zeros(cfg.feature_dim)
                               for t in self.tracks])
            spatial = (models, cand.spatial[det_idx], self._ilda.feature_weights(cfg.ilda_blend))
        if cfg.temporal and cand.temporal is not None:
            uniform = np.full(cfg.hof_bins, 1.0 / cfg.hof_bins)
            temporal = (np.stack([t.temporal.mean if t.temporal is not None else uniform for t in self.tracks]),
                        cand.temporal[det_idx])
        return fused_similarity(cfg, pred.mean, pred.boxes, pred.misses, cand.dets.boxes[det_idx], spatial,
                                temporal)

    # ------------------------------------------------------------------ update, spawn, retire
    def _update(self, pred: _Predicted, cand: _Candidates, first: Assignment,
                second: tuple[Assignment, np.ndarray] | None, learn: np.ndarray, todo: _Learning) -> None:
        """Kalman-correct every matched track in one batch; the first-pass matches flagged in ``learn`` are to
        update features/ILDA (:meth:`learn`)."""
        high_idx = np.flatnonzero(cand.high)
        ti, di = first.matches[:, 0], high_idx[first.matches[:, 1]]
        n_first = len(ti)
        if second is not None and len(second[0].matches):
            ti = np.concatenate([ti, second[0].matches[:, 0]])
            di = np.concatenate([di, second[1][second[0].matches[:, 1]]])
        if not len(ti):
            return
        mean, cov = kf.update(pred.mean[ti], pred.cov[ti], kf.tlwh_to_xywh(cand.dets.boxes[di]),
                              self._kalman_still if self._camera_still else self._kalman)
        scores = cand.dets.scores[di].tolist()
        for k, (i, d) in enumerate(zip(ti.tolist(), di.tolist())):
            t = self.tracks[i]
            t.mean, t.cov = mean[k], cov[k]
            t.hits += 1
            t.misses = 0
            t.score = scores[k]
            t.score_sum += t.score
            t.last_box = cand.dets.boxes[d]
            if cand.world_xy is not None:
                foot = None if cand.foot_xy is None else cand.foot_xy[d]
                self._learn_ground_velocity(t, foot)
                t.world_xy, t.world_pose, t.world_box = cand.world_xy[d], self._pose, cand.dets.boxes[d]
                t.foot_xy = foot
            if t.state is TrackState.TENTATIVE and self._confirmable(t):
                t.state = TrackState.CONFIRMED
            if k < n_first and learn[k]:
                todo.matched.append((t, d))
        todo.solve = bool(learn.any()) and cand.spatial is not None

    def _confirmable(self, t: Track) -> bool:
        """``min_hits`` associations, or ``fast_confirm_hits`` of a mean score above the fast-confirm quantile."""
        cfg = self.config
        if t.hits >= cfg.min_hits:
            return True
        return cfg.fast_confirm_quantile < 1.0 and t.hits >= cfg.fast_confirm_hits and \
            t.mean_score >= self._scores.quantile(cfg.fast_confirm_quantile)

    def _add_features(self, track: Track, cand: _Candidates, d: int) -> None:
        cfg = self.config
        if cand.spatial is not None:
            if track.spatial is None:
                track.spatial = FeatureModel(cand.spatial[d], cfg.feature_history)
            else:
                track.spatial.add(cand.spatial[d])
            self._ilda.update(track.track_id, cand.spatial[d])
        if cand.temporal is not None:
            if track.temporal is None:
                track.temporal = FeatureModel(cand.temporal[d], cfg.feature_history)
            else:
                track.temporal.add(cand.temporal[d])

    def _spawn(self, cand: _Candidates, first: Assignment, todo: _Learning) -> None:
        """Unmatched high-score detections of the first pass start tentative tracks."""
        high_idx = np.flatnonzero(cand.high)
        new = high_idx[first.unmatched_detections]
        if not len(new):
            return
        mean, cov = kf.initiate(kf.tlwh_to_xywh(cand.dets.boxes[new]), self._kalman)
        for k, d in enumerate(new):
            score = float(cand.dets.scores[d])
            t = Track(self._next_id, mean[k], cov[k], score, last_box=cand.dets.boxes[d], score_sum=score)
            self._next_id += 1
            if self._confirmable(t):
                t.state = TrackState.CONFIRMED
            if cand.world_xy is not None:
                t.world_xy, t.world_pose, t.world_box = cand.world_xy[d], self._pose, cand.dets.boxes[d]
                t.foot_xy = None if cand.foot_xy is None else cand.foot_xy[d]
            todo.spawned.append((t, d))
            self.tracks.append(t)

    def _leave(self, pred: _Predicted, first: Assignment, second: tuple[Assignment, np.ndarray] | None) -> None:
        """End the confirmed tracks whose object is now detected beyond the safe distance (unmatched by both
        passes, matched to a detection the circle eliminated: :func:`safe_exit.leaving`), recording each
        crossing of the circle in :attr:`exits`."""
        boxes, world = self._outside
        if not len(boxes) or self._pose is None:
            return
        matched = set(first.matches[:, 0].tolist())
        if second is not None:
            matched |= set(second[0].matches[:, 0].tolist())
        idx = np.array([i for i, t in enumerate(self.tracks) if t.is_confirmed and i not in matched
                        and t.world_xy is not None and t.world_pose is not None], dtype=np.int64)
        cfg = self.config
        for i, exit_ in safe_exit.leaving(self.tracks, idx, pred.boxes[idx], boxes, world, self._pose,
                                          cfg.exit_gate, cfg.second_pass_iou, cfg.safe_distance):
            self.exits.append(exit_)
            self.tracks[i].state = TrackState.DELETED

    def _retire(self, todo: _Learning) -> None:
        cfg = self.config
        alive: list[Track] = []
        for t in self.tracks:
            limit = cfg.max_age if t.is_confirmed else cfg.max_age_tentative
            if t.misses > limit or t.state is TrackState.DELETED:
                t.state = TrackState.DELETED
                todo.retired.append(t.track_id)
            else:
                alive.append(t)
        self.tracks = alive

    def _report(self, snapshots: list[TrackSnapshot]) -> list[TrackOutput]:
        return [s.output() for s in snapshots if s.confirmed and s.misses <= s.report_misses and s.reportable]

    def snapshots(self) -> list[TrackSnapshot]:
        """Every live track as it stands now, tentative ones included (what :mod:`fixed_lag` reports from);
        :attr:`last_snapshots` holds them as :meth:`step` left them."""
        cfg = self.config
        floor = self._scores.quantile(cfg.report_score_quantile) if cfg.report_score_quantile > 0 else -np.inf
        return [TrackSnapshot(t.track_id, t.last_box if cfg.report_detection_box and t.misses == 0
                              else t.box_tlwh(), t.score, t.world_xy, t.misses, t.is_confirmed,
                              t.mean_score >= floor, report_misses=report_misses(cfg, t.hits, self._camera_still))
                for t in self.tracks]

    def live_tracks(self) -> Iterator[Track]:
        """Tracks not yet removed (tentative and confirmed)."""
        return iter(self.tracks)


_NAN2 = (np.nan, np.nan)


def _kalman_params(cfg: TrackerConfig) -> tuple[kf.KalmanParams, kf.KalmanParams]:
    """The filter's noise while the camera moves (or its motion is unknown) and while it stands still."""
    moving = kf.KalmanParams(cfg.std_position, cfg.std_velocity, cfg.std_measurement)
    return moving, dataclasses.replace(moving, std_measurement_size=cfg.std_measurement_size_still)


def _stamp(pose: EgoPose | None) -> float | None:
    """The pose's stamp (s), or None without a pose."""
    return None if pose is None else pose.t


def report_misses(cfg: TrackerConfig, hits: int, still: bool = False) -> int:
    """The missed frames through which a confirmed track with ``hits`` associations is reported: at most
    ``report_max_misses`` (``report_max_misses_still`` while the camera stands ``still``), and
    ``report_misses_per_hit`` per association (when that is not 0)."""
    most = cfg.report_max_misses_still if still else cfg.report_max_misses
    if cfg.report_misses_per_hit <= 0:
        return most
    return min(most, math.floor(cfg.report_misses_per_hit * hits + 1e-9))


def camera_motion_of(config: TrackerConfig, frame: FrameInput, estimator: camera_motion.ImageMotion,
                     before: EgoPose | None) -> camera_motion.CameraMotion | None:
    """The camera's motion since the last frame: ``frame.camera_motion`` when a caller gave it, else estimated
    by ``estimator`` when compensation is on, an image feature has the images read (spatial or temporal: the
    offline runner reads no images otherwise, and the node must track as it does), the frame has an image, and
    the odometry does not give the motion: no camera model or ego pose, or an ego pose exactly that of the last
    frame (``before``; a standing vehicle, or the placeholder odometry `stmot convert` writes for a
    MOTChallenge sequence, which has none). Otherwise None, and the estimator forgets its image, which would not
    be the one before the next frame it sees."""
    if frame.camera_motion is not None:
        return frame.camera_motion
    pose = frame.ego_pose
    moved = frame.camera is not None and pose is not None and before is not None and \
        (before.x, before.y, before.yaw) != (pose.x, pose.y, pose.yaw)
    if not (config.image_motion_compensation and (config.spatial or config.temporal) and frame.image is not None
            and not moved):
        estimator.reset()
        return None
    return camera_motion.CameraMotion(estimator.estimate(frame.image, frame.detections.boxes))


class _StageTimer:
    """Adds the wall time of a ``with`` block to ``totals[stage]`` (seconds)."""

    __slots__ = ("_totals", "_stage", "_t0")

    def __init__(self, totals: dict[str, float], stage: str) -> None:
        self._totals, self._stage, self._t0 = totals, stage, 0.0

    def __enter__(self) -> None:
        self._t0 = time.perf_counter()

    def __exit__(self, *exc: object) -> None:
        self._totals[self._stage] += time.perf_counter() - self._t0
