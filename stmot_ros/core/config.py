"""The tracker's one configuration: a typed, validated, frozen dataclass, loadable from YAML.

Every number the frame loop uses lives here, with its unit and valid range in :data:`FIELD_SPECS`, so the
ROS node can declare each field once as a parameter with a description and a range. These presets ship:

* ``default`` — the best purely online settings on the shared MOT15 sequences (``output_lag`` = 0: every frame
  is reported at once, as a vehicle needs); the field defaults. ``online`` is another name for it.
* ``near-online`` — the default's association with the output of each frame held back ``output_lag`` = 5
  frames, so that confirmed tracks are back-filled and short misses interpolated (see :mod:`fixed_lag`); for
  offline work and for users who accept the delay.
* ``vehicle`` — a camera on a moving car with several classes: tuned on the synthetic driving scene and the
  shared KITTI sequences (ego motion, safe distance 80 m, class size priors, per-class confirmation).
* ``paper``   — the paper's steps taken literally (docs/fidelity.md): one association pass over the fused spatial
  (fully ILDA-weighted colour histogram) and temporal (HOF) similarities inside the Kalman search circle, the
  threshold deciding which matches update the feature models (``association_rule: paper``), a fixed confidence
  threshold, none of the additions (no IoU term, second pass, adaptive thresholds, ego-motion compensation).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

import yaml

from stmot_ros.core.appearance import histogram_dim
from stmot_ros.errors import ConfigError


@dataclass(frozen=True)
class FieldSpec:
    """Description and closed range [low, high] of one config field (None bound = open)."""

    description: str
    low: float | None = None
    high: float | None = None


@dataclass(frozen=True)
class TrackerConfig:
    """All tunable values of :class:`stmot_ros.core.tracker.Tracker`. Units are in :data:`FIELD_SPECS`."""

    # 1. detection clean-up
    min_confidence: float = -1e9
    high_confidence: float = -1e9
    adaptive_confidence: bool = True
    high_score_quantile: float = 0.2
    low_score_quantile: float = 0.0
    score_window: int = 500
    nms_iou: float = 0.4
    class_nms_iou: float = 1.0
    min_box_height: float = 0.0
    box_width_scale: float = 1.0
    height_line: bool = True
    height_line_ratio: float = 0.8
    height_line_min_fraction: float = 0.5
    height_line_window: int = 400
    height_line_score_quantile: float = 0.5
    # 2. time and space calibration
    safe_distance: float = 50.0
    ego_motion_compensation: bool = True
    ego_motion_translation: bool = True
    ego_motion_velocity_gain: float = 0.2
    ego_motion_velocity_distance: float = 20.0
    size_priors: bool = False
    image_motion_compensation: bool = True
    image_motion_width: int = 320
    exit_gate: float = 3.0
    # 3. Kalman filter (constant velocity on centre x, y, width, height; noise relative to box height)
    std_position: float = 0.02
    std_velocity: float = 0.004
    std_measurement: float = 0.15
    std_measurement_size_still: float = 0.45
    # 4. search area: radius = (base + growth * N) * predicted box height, capped at radius_max * height
    search_radius_base: float = 1.5
    search_radius_growth: float = 0.25
    search_radius_max: float = 3.0
    # 5-6. features
    spatial: bool = True
    temporal: bool = False
    motion: bool = True
    hist_bins_hue: int = 8
    hist_bins_sat: int = 4
    hist_bins_val: int = 4
    hist_stripes: int = 2
    feature_history: int = 10
    ilda_components: int = 8
    ilda_regularization: float = 0.1
    ilda_blend: float = 0.5
    spatial_floor: float = 0.9
    flow_width: int = 160
    flow_alpha: float = 0.1
    flow_iterations: int = 20
    hof_bins: int = 8
    hof_sigma: float = 0.5
    # 7. fusion and assignment
    weight_spatial: float = 0.35
    weight_temporal: float = 0.1
    weight_motion: float = 0.65
    match_threshold: float = 0.3
    association_rule: str = "gate"
    second_pass: bool = True
    second_pass_iou: float = 0.4
    min_hits: int = 4
    fast_confirm_hits: int = 1
    fast_confirm_quantile: float = 0.9
    max_age: int = 15
    max_age_tentative: int = 0
    report_max_misses: int = 2
    report_max_misses_still: int = 6
    still_camera_motion: float = 0.005
    report_misses_per_hit: float = 0.25
    report_detection_box: bool = False
    report_score_quantile: float = 0.35
    output_lag: int = 0
    # 8. classes: settings that differ by class id, a YAML mapping {class_id: {field: value}} kept as its text
    class_overrides: str = ""

    def __post_init__(self) -> None:
        validate(self)

    def replace(self, **changes: Any) -> TrackerConfig:
        """A copy with ``changes`` applied and validated."""
        return from_mapping({**to_mapping(self), **changes})

    def for_class(self, label: str | None) -> TrackerConfig:
        """The settings for detections of class ``label``: this config with the class's overrides applied
        (itself when the class has none, or for unlabelled detections)."""
        overrides = class_overrides(self.class_overrides).get(label) if label is not None else None
        if not overrides:
            return self
        return from_mapping({**to_mapping(self), "class_overrides": "", **overrides},
                            source=f"class_overrides of {label!r}")

    @property
    def hist_bins(self) -> tuple[int, int, int]:
        """(hue, saturation, value) bin counts of the colour histogram."""
        return (self.hist_bins_hue, self.hist_bins_sat, self.hist_bins_val)

    @property
    def feature_dim(self) -> int:
        """Length of one colour histogram (joint hue x saturation, then value; per stripe)."""
        return histogram_dim(self.hist_bins, stripes=self.hist_stripes)


FIELD_SPECS: dict[str, FieldSpec] = {
    "min_confidence": FieldSpec("Detections scoring below this are dropped before anything else (detector units)."),
    "high_confidence": FieldSpec(
        "Detections scoring below this (detector units) are 'low': they may only extend a confirmed track in the "
        "second pass, never start one (ByteTrack's use of low scores; with second_pass off they are unused). The "
        "high threshold is the larger of this and the quantile or min_confidence; the default leaves it to those."),
    "adaptive_confidence": FieldSpec(
        "Derive the high/low score thresholds from running quantiles of the scores seen so far (per stream), "
        "because score scales differ between detectors and scenes; when false, min_confidence and "
        "high_confidence set them."),
    "high_score_quantile": FieldSpec(
        "Quantile of recent scores above which a detection is 'high' (first pass, may start tracks).", 0.0, 1.0),
    "low_score_quantile": FieldSpec(
        "Quantile of recent scores below which a detection is discarded; between low and high it may only "
        "extend an existing track in the second pass.", 0.0, 1.0),
    "score_window": FieldSpec("Number of most recent detection scores the quantiles are taken over.", 1, 1e6),
    "nms_iou": FieldSpec("Non-maximum suppression IoU threshold; 1 disables NMS.", 0.0, 1.0),
    "class_nms_iou": FieldSpec(
        "Detections of different classes that overlap above this IoU are taken for one object: the one with the "
        "lower score is dropped before tracking (a detector with a model per class may report a cyclist as a "
        "pedestrian too). Only detections at or above their class's min_confidence and min_box_height take part; "
        "1 disables it.",
        0.0, 1.0),
    "min_box_height": FieldSpec("Detections lower than this (pixels) are dropped.", 0.0, 1e5),
    "box_width_scale": FieldSpec(
        "Each detection box's width is multiplied by this about its centre before NMS and tracking, so tracks are "
        "matched and reported with the scaled boxes; for a detector whose boxes are wider than the objects by a "
        "steady factor (a lidar detector's 3D boxes projected to the image: PointRCNN's pedestrians are 1.56 times "
        "their labelled width on KITTI). The cross-class suppression compares the boxes as detected. 1 leaves the "
        "boxes as they are.",
        0.1, 10.0),
    "height_line": FieldSpec(
        "Raise detections of people near a standing camera that the detector found only in part (their legs) to "
        "a whole person's height at that foot row. While the camera stands still, a line of box height against "
        "foot row is learnt (Theil-Sen) from the confident detections; before NMS a box under "
        "height_line_ratio of the line is raised to it where the line exceeds both height_line_min_fraction of "
        "the image and the tallest box it learnt from (bottom row and centre kept, width scaled). Needs images "
        "(spatial or temporal) and image_motion_compensation: stillness comes from the previous frame's image "
        "motion (still_camera_motion). Forgotten after 5 moving frames in a row (stmot_ros.core.height_line)."),
    "height_line_ratio": FieldSpec(
        "A box under this fraction of the height line's height at its foot row is raised to it (where "
        "height_line_min_fraction and the tallest taught box allow).", 0.0, 1.0),
    "height_line_min_fraction": FieldSpec(
        "Boxes are raised only where the height line's height exceeds this fraction of the image height (and "
        "the tallest box the line was taught by): near the camera; farther away the detector finds whole "
        "people, and those who stand shorter than the line keep their boxes.", 0.0, 1.0),
    "height_line_window": FieldSpec(
        "Number of most recent confident detections the height line is fitted to: first fitted once 50 have "
        "come, then refitted every 5 frames that bring confident detections; the fit's cost grows as the square "
        "of this.", 50, 2000),
    "height_line_score_quantile": FieldSpec(
        "Detections scoring at or above this quantile of the stream's recent scores teach the height line "
        "(those inside the image: the feet above its lower edge, the top below its upper one).", 0.0, 1.0),
    "safe_distance": FieldSpec(
        "Radius (m) of the safe-distance circle around the vehicle; detections placed farther are eliminated "
        "(only when a camera model and ego pose are available).", 0.0, 1e5),
    "image_motion_compensation": FieldSpec("Where the odometry gives no motion (no camera model or ego pose, or "
                                           "a pose that did not change): estimate the camera's motion between "
                                           "frames from the images (corners outside the detections followed by "
                                           "optical flow, a similarity fitted) and move the predicted boxes by "
                                           "it. Uses the images only when an image feature (spatial or temporal) "
                                           "has them read."),
    "image_motion_width": FieldSpec("Width (pixels) of the grey image the camera motion is estimated on.", 32, 4096),
    "exit_gate": FieldSpec("Largest world displacement (m) between a track's last position inside the safe "
                           "distance and a detection outside it for the track to end there.", 0.0, 1000.0),
    "ego_motion_compensation": FieldSpec(
        "Shift Kalman predictions by fx times the heading change from odometry between frames (beyond the "
        "paper; needs camera model and ego pose)."),
    "size_priors": FieldSpec(
        "Place a labelled detection by its box height and its class's known size (height, and the footprint's "
        "centre; stmot_ros.core.ground_position.KITTI_SIZE_PRIORS) where the class has one, instead of by the "
        "box foot alone (eqs. 2-3): on KITTI the median distance error of cars within 40 m falls from 13 % to "
        "5 % (docs/calibration.md)."),
    "ego_motion_translation": FieldSpec(
        "With ego_motion_compensation, also move and scale each track's predicted box by the vehicle's "
        "translation, projecting its last world foot point from the previous and the current pose (static "
        "for one step, or moving at its ground velocity: ego_motion_velocity_gain); false keeps the heading "
        "shift alone."),
    "ego_motion_velocity_gain": FieldSpec(
        "With ego_motion_translation, each track's box foot moves over a step at its own ground velocity "
        "instead of standing: the foot's displacement between associations over the time between them (the "
        "first taken whole; one faster than 50 m/s is a jump of the box and ignored), blended into the "
        "track's velocity with this weight per association; 0 takes every object as standing. Taken as "
        "standing, a car driving ahead at the vehicle's speed is predicted to come closer every frame "
        "(docs/kitti.md).", 0.0, 1.0),
    "ego_motion_velocity_distance": FieldSpec(
        "Distance (m) from the vehicle, where the foot was measured, within which a track's ground velocity "
        "is applied: fully at the vehicle, linearly less with distance, not from here on (a ground "
        "position's error grows as the square of the distance; the rest of an object's apparent motion is "
        "left to the Kalman velocity); 0 takes every object as standing.", 0.0, 1000.0),
    "std_position": FieldSpec("Kalman process/initial std of position and size, as a fraction of box height.",
                              1e-6, 10.0),
    "std_velocity": FieldSpec("Kalman process std of velocity, fraction of box height per frame.", 1e-6, 10.0),
    "std_measurement": FieldSpec("Kalman measurement std of a detection's centre, and of its width and height "
                                 "unless the camera stands still (std_measurement_size_still), fraction of box "
                                 "height.", 1e-6, 10.0),
    "std_measurement_size_still": FieldSpec(
        "While the camera stands still (see still_camera_motion), the Kalman measurement std of a detection's "
        "width and height, fraction of box height (std_measurement applies to them otherwise): a detector may "
        "place a box's centre more steadily than its extent, and on a standing camera most boxes (people "
        "walking) change size slowly, so a larger value lets the filtered size follow each detection less than "
        "the filtered position does. A moving camera grows and shrinks boxes from frame to frame, and so do "
        "objects driving towards or away from it; the vehicle preset keeps std_measurement.",
        1e-6, 10.0),
    "search_radius_base": FieldSpec("Search circle radius when just associated, in predicted box heights.",
                                    0.0, 100.0),
    "search_radius_growth": FieldSpec("Growth of the search radius per unassociated frame, in box heights.",
                                      0.0, 100.0),
    "search_radius_max": FieldSpec("Cap on the search radius, in box heights.", 0.0, 100.0),
    "spatial": FieldSpec("Use the spatial feature (ILDA-weighted colour histogram) in association."),
    "temporal": FieldSpec("Use the temporal feature (histogram of Horn-Schunck optical flow) in association."),
    "motion": FieldSpec("Use the motion term (IoU of the Kalman-predicted box) in association."),
    "hist_bins_hue": FieldSpec("Hue bins of the colour histogram.", 1, 180),
    "hist_bins_sat": FieldSpec("Saturation bins of the colour histogram.", 1, 256),
    "hist_bins_val": FieldSpec("Value bins of the colour histogram.", 1, 256),
    "hist_stripes": FieldSpec("Horizontal bands per box with a histogram each (2 = upper/lower body).", 1, 8),
    "feature_history": FieldSpec("Frames over which a track's spatial/temporal model is averaged.", 1, 10000),
    "ilda_components": FieldSpec("Discriminant directions ILDA keeps.", 1, 1000),
    "ilda_regularization": FieldSpec("Ridge added to the within-class scatter, relative to its mean trace.",
                                     0.0, 1e6),
    "ilda_blend": FieldSpec("Mix of ILDA weights into the histogram weighting: 0 = plain histogram, 1 = pure "
                            "ILDA weights.", 0.0, 1.0),
    "spatial_floor": FieldSpec("Cosine similarity mapped to 0 in the spatial term; [floor, 1] is rescaled to "
                               "[0, 1] so the term separates look-alikes.", 0.0, 0.99),
    "flow_width": FieldSpec("Width (pixels) of the grey image Horn-Schunck runs on.", 16, 4096),
    "flow_alpha": FieldSpec("Horn-Schunck smoothness weight (intensity units 0..1).", 1e-6, 1e3),
    "flow_iterations": FieldSpec("Horn-Schunck iterations per frame.", 1, 1000),
    "hof_bins": FieldSpec("Direction bins of the histogram of optical flow over [0, 2 pi).", 2, 360),
    "hof_sigma": FieldSpec("Width of the Gaussian applied to the HOF Bhattacharyya distance (eq. 6).", 1e-3, 10.0),
    "weight_spatial": FieldSpec("Fusion weight of the spatial similarity.", 0.0, 1e3),
    "weight_temporal": FieldSpec("Fusion weight of the temporal similarity.", 0.0, 1e3),
    "weight_motion": FieldSpec("Fusion weight of the motion (IoU) similarity.", 0.0, 1e3),
    "match_threshold": FieldSpec("The threshold on an assigned pair's fused similarity; what it does is set by "
                                 "association_rule.", 0.0, 1.0),
    "association_rule": FieldSpec(
        "What match_threshold means. 'gate': pairs below it are rejected (a track and a detection so unlike "
        "are not the same object) and every match updates the track's feature models. 'paper', the paper's "
        "literal rule: every pair the Hungarian algorithm assigns inside the search circle is the track's "
        "result, and only pairs at or above the threshold update its feature models (spatial, temporal, "
        "ILDA)."),
    "second_pass": FieldSpec("Second association pass: low-score detections to unmatched tracks by IoU."),
    "second_pass_iou": FieldSpec("Minimum IoU for a second-pass match.", 0.0, 1.0),
    "min_hits": FieldSpec("Associations needed before a track is confirmed and reported.", 1, 1000),
    "fast_confirm_hits": FieldSpec("Associations after which a confidently detected track is confirmed early.",
                                   1, 1000),
    "fast_confirm_quantile": FieldSpec(
        "A tentative track whose mean detection score reaches this quantile of the stream's recent scores is "
        "confirmed after fast_confirm_hits associations instead of min_hits; 1 disables.", 0.0, 1.0),
    "max_age": FieldSpec("Unassociated frames after which a confirmed track is removed.", 0, 100000),
    "max_age_tentative": FieldSpec("Unassociated frames after which a tentative track is removed.", 0, 100000),
    "report_max_misses": FieldSpec(
        "Confirmed tracks keep being reported with their Kalman-predicted box for up to this many "
        "unassociated frames (covers short detector misses); 0 reports only associated tracks. While the camera "
        "stands still, report_max_misses_still takes its place.", 0, 100000),
    "report_max_misses_still": FieldSpec(
        "While the camera stands still (see still_camera_motion), confirmed tracks are reported with their "
        "predicted box for up to this many unassociated frames instead of report_max_misses (the per-association "
        "limit still applies): in a standing scene a missed object is mostly occluded, not gone.", 0, 100000),
    "still_camera_motion": FieldSpec(
        "The camera counts as standing still in a frame when its motion estimated from the images "
        "(image_motion_compensation) moves no image corner by more than this fraction of the image height; "
        "without such an estimate (odometry, no image, too few corners) it counts as moving. 0: never still. "
        "While still, report_max_misses_still, std_measurement_size_still and height_line apply.",
        0.0, 1.0),
    "report_misses_per_hit": FieldSpec(
        "A confirmed track is reported through at most this many unassociated frames per association it has had "
        "(rounded down, and never more than report_max_misses, or report_max_misses_still while the camera stands "
        "still): a long-established track is bridged longer "
        "than a young one, which is more often a false detection; 0 applies report_max_misses to every track.",
        0.0, 1000.0),
    "report_detection_box": FieldSpec(
        "Report an associated track with its detection's box rather than the Kalman-filtered box."),
    "report_score_quantile": FieldSpec(
        "A confirmed track is reported only while the mean score of its detections is at least this quantile "
        "of the stream's recent scores (suppresses persistent false detections); 0 disables.", 0.0, 1.0),
    "output_lag": FieldSpec(
        "Frames by which the output is held back so that what follows can amend it (near-online): tracks are "
        "reported from their first frame once confirmed and short misses are interpolated; 0 is online.",
        0, 300),
    "class_overrides": FieldSpec(
        "Settings that differ by class, as a YAML mapping of class id to tracker fields, e.g. "
        "'{pedestrian: {min_hits: 2}}'; a class not named uses the other fields. Each class is tracked "
        "separately: a detection never extends a track of another class."),
}


ASSOCIATION_RULES = ("gate", "paper")
"""The readings of match_threshold (see its FieldSpec)."""

CLASS_WIDE = frozenset({"class_overrides", "class_nms_iou", "output_lag", "spatial", "temporal",
                        "image_motion_compensation", "image_motion_width", "still_camera_motion"})
"""Fields a class cannot override: one output lag per stream, whether images are read at all, the camera's
motion estimated from them and whether it stands still (one camera), and the cross-class suppression, which
compares the classes."""


def _parse_overrides(text: str) -> tuple[tuple[str, tuple[tuple[str, Any], ...]], ...]:
    try:
        data = yaml.safe_load(text) if text.strip() else {}
    except yaml.YAMLError as exc:
        raise ConfigError(f"class_overrides: not valid YAML: {' '.join(str(exc).split())}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise ConfigError(f"class_overrides: expected a mapping of class id to a mapping of settings, got {text!r}")
    known = {f.name for f in fields(TrackerConfig)}
    for label, values in data.items():
        if not isinstance(label, str):  # YAML 1.1 reads 01 as 1 and off as false: the class would never match
            raise ConfigError(f"class_overrides: class id {label!r} is not text (quote it, e.g. '{label}')")
        unknown = [k for k in values if k not in known]
        if unknown:
            raise ConfigError(f"class_overrides: class {label!r}: unknown tracker setting {unknown[0]!r}")
        wide = [k for k in values if k in CLASS_WIDE]
        if wide:
            raise ConfigError(f"class_overrides: class {label!r}: {wide[0]} is one setting for all classes")
    return tuple((str(label), tuple(values.items())) for label, values in data.items())


def class_overrides(text: str) -> dict[str, dict[str, Any]]:
    """The per-class settings of a ``class_overrides`` text: class id -> {field: value}. ConfigError when the
    text is not such a mapping."""
    return {label: dict(values) for label, values in _parse_overrides(text)}


def _overrides_text(value: Any) -> Any:
    """A mapping given for ``class_overrides`` (a YAML config file's nested section) as its canonical text."""
    if isinstance(value, Mapping):
        return yaml.safe_dump({str(k): dict(v) if isinstance(v, Mapping) else v for k, v in value.items()},
                              default_flow_style=True, sort_keys=True).strip() if value else ""
    return value


def validate(cfg: TrackerConfig) -> None:
    """Raise :class:`ConfigError` naming the first field whose type or range is wrong."""
    for f in fields(cfg):
        value = getattr(cfg, f.name)
        spec = FIELD_SPECS[f.name]
        kind = type(f.default)
        if kind is bool:
            if not isinstance(value, bool):
                raise ConfigError(f"{f.name}: expected true/false, got {value!r}")
            continue
        if kind is str:
            if not isinstance(value, str):
                raise ConfigError(f"{f.name}: expected text, got {value!r}")
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{f.name}: expected a number, got {value!r}")
        if kind is int and not float(value).is_integer():
            raise ConfigError(f"{f.name}: expected an integer, got {value!r}")
        if not math.isfinite(float(value)):
            raise ConfigError(f"{f.name}: must be finite, got {value!r}")
        if spec.low is not None and value < spec.low or spec.high is not None and value > spec.high:
            raise ConfigError(f"{f.name}: {value!r} is outside [{spec.low}, {spec.high}]")
    if cfg.association_rule not in ASSOCIATION_RULES:
        raise ConfigError(f"association_rule: {cfg.association_rule!r} is not one of {', '.join(ASSOCIATION_RULES)}")
    if cfg.low_score_quantile > cfg.high_score_quantile:
        raise ConfigError("low_score_quantile must not exceed high_score_quantile")
    if cfg.search_radius_max < cfg.search_radius_base:
        raise ConfigError("search_radius_max must be at least search_radius_base")
    if not (cfg.spatial or cfg.temporal or cfg.motion):
        raise ConfigError("at least one of spatial, temporal, motion must be enabled")
    active = (cfg.weight_spatial if cfg.spatial else 0) + (cfg.weight_temporal if cfg.temporal else 0) + \
        (cfg.weight_motion if cfg.motion else 0)
    if active <= 0:
        raise ConfigError("the enabled similarity terms have zero total weight")
    for label in class_overrides(cfg.class_overrides):  # each class's settings must be valid on their own
        cfg.for_class(label)


def to_mapping(cfg: TrackerConfig) -> dict[str, Any]:
    """The config as a plain dict (field name -> value)."""
    return dataclasses.asdict(cfg)


def from_mapping(values: Mapping[str, Any], source: str = "config") -> TrackerConfig:
    """Build a config from a mapping; unknown keys and bad values raise :class:`ConfigError` naming ``source``.

    Integers are accepted for float fields (``-p x:=30``) and converted; int fields accept integral floats.
    """
    known = {f.name: f for f in fields(TrackerConfig)}
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        if key not in known:
            raise ConfigError(f"{source}: unknown tracker setting {key!r}")
        if key == "class_overrides":
            value = _overrides_text(value)
        kind = type(known[key].default)
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        elif kind is int and isinstance(value, float) and value.is_integer():
            value = int(value)
        kwargs[key] = value
    try:
        return TrackerConfig(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None


PRESETS: dict[str, dict[str, Any]] = {
    "default": {},  # online: the field defaults
    "online": {},   # another name of default
    # backfilling confirmed tracks makes a stricter confirmation free: min_hits 6 without the fast path
    "near-online": {"output_lag": 5, "min_hits": 6, "fast_confirm_quantile": 1.0},
    "vehicle": {
        # a camera on a moving car, several classes: tuned on the synthetic driving scene (stmot synth) and
        # on the shared KITTI sequences; scores in docs/synth.md and docs/kitti.md. Image motion is fast
        # (ego motion), boxes are tight. The detector's score threshold is not here: it is in the detector's
        # units (e.g. config/kitti_pointrcnn.yaml)
        "safe_distance": 80.0,  # the stopping distance from about 100 km/h; 50 m drops cars a camera tracks
        "size_priors": True,  # place labelled boxes by class height and footprint (docs/calibration.md)
        "nms_iou": 0.6,  # cars parked in a row overlap in the image
        "class_nms_iou": 0.5,  # a cyclist reported as a pedestrian too is one object (docs/kitti.md)
        "std_position": 0.05,
        "std_velocity": 0.05,
        # a standing vehicle's neighbours drive towards and away from it: their boxes grow and shrink as on a
        # moving camera, so the size follows the detections while the vehicle stands too (not measured: no
        # standing drive with images is shared; on every frame of KITTI, 0.45 costs cars 0.6 HOTA)
        "std_measurement_size_still": 0.15,
        # the height line is a standing camera's over people; a standing vehicle's cars are cut by each other
        # and by the image's edges, and no shared drive has images to measure it on
        "height_line": False,
        "min_hits": 2,
        "high_score_quantile": 0.0,
        "low_score_quantile": 0.0,
        "fast_confirm_quantile": 1.0,
        "report_score_quantile": 0.0,
        "report_max_misses": 0,
        "report_max_misses_still": 0,  # a standing vehicle's cars are not bridged longer either
        "report_detection_box": True,
        # pedestrians are detected less steadily than cars: confirm later, bridge short misses; a car detected
        # more confidently than 70 % of the car detections so far is confirmed at its first frame
        "class_overrides": {"pedestrian": {"min_hits": 3, "report_max_misses": 2, "report_max_misses_still": 2},
                            "car": {"fast_confirm_quantile": 0.7}},
    },
    "paper": {
        # the paper's steps as it states them (docs/fidelity.md): one fixed confidence threshold, NMS, the
        # Kalman search circle, one colour histogram per box weighted fully by ILDA, HOF, the fused spatial and
        # temporal similarity, one Hungarian pass whose threshold decides whether the models are updated.
        # None of the additions: no motion (IoU) term, second pass, adaptive thresholds, colour rescaling,
        # stripes, early confirmation, report gating, ego- or camera-motion compensation, height line. What the
        # paper leaves open (histogram bins, Kalman noise, threshold, track birth and death) keeps the values below.
        "min_confidence": 20.0,
        "adaptive_confidence": False,
        "nms_iou": 0.35,
        "ego_motion_compensation": False,
        "ego_motion_translation": False,
        "image_motion_compensation": False,
        "std_position": 0.02,
        "std_velocity": 0.004,
        "std_measurement": 0.15,
        "std_measurement_size_still": 0.15,
        "height_line": False,
        "search_radius_base": 1.5,
        "search_radius_growth": 0.25,
        "search_radius_max": 3.0,
        "spatial": True,
        "temporal": True,
        "motion": False,
        "hist_stripes": 1,
        "ilda_blend": 1.0,
        "weight_spatial": 0.5,
        "weight_temporal": 0.5,
        "weight_motion": 0.0,
        "spatial_floor": 0.0,
        "second_pass": False,
        "match_threshold": 0.8,
        "association_rule": "paper",
        "min_hits": 3,
        "max_age": 10,
        "max_age_tentative": 1,
        "fast_confirm_quantile": 1.0,
        "report_max_misses": 0,
        "report_max_misses_still": 0,
        "report_score_quantile": 0.0,
        "report_detection_box": False,
    },
}


def preset(name: str) -> TrackerConfig:
    """The named preset (a key of :data:`PRESETS`: ``default``, ``online``, ``near-online``, ``vehicle`` or
    ``paper``)."""
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}")
    return from_mapping(PRESETS[name], source=f"preset {name}")


def load_config(path: str | Path | None = None, base: str = "default") -> TrackerConfig:
    """Load a YAML file of tracker settings on top of preset ``base``.

    The file is a mapping of field names to values, either at top level or under ``tracker:``; a ROS parameter
    file (``<node>: ros__parameters: ...``) is accepted too, keeping only tracker fields. A nested
    ``class_overrides`` section is merged into the preset's, class by class and setting by setting (a detector's
    file can add a class's box setting and keep the preset's confirmation settings of that class; an empty
    section changes nothing); given as one quoted string, as a ROS parameter is, it replaces them (``''``
    clears them).
    """
    cfg = preset(base)
    if path is None:
        return cfg
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from None
    if data is None:
        return cfg
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of tracker settings")
    if "tracker" in data and isinstance(data["tracker"], dict):
        data = data["tracker"]
    else:
        for value in data.values():
            if isinstance(value, dict) and "ros__parameters" in value:
                known = {f.name for f in fields(TrackerConfig)}
                data = {k: v for k, v in value["ros__parameters"].items() if k in known}
                break
    sections = data.get("class_overrides")
    if isinstance(sections, Mapping) and all(isinstance(v, Mapping) for v in sections.values()):
        merged: dict[str, dict[str, Any]] = dict(class_overrides(cfg.class_overrides))
        for label, values in sections.items():
            if not isinstance(label, str):  # YAML 1.1 reads 01 as 1 and off as false
                raise ConfigError(f"{path}: class_overrides: class id {label!r} is not text (quote it, e.g. "
                                  f"'{label}')")
            merged[label] = {**merged.get(label, {}), **values}
        data = {**data, "class_overrides": merged}
    return from_mapping({**to_mapping(cfg), **data}, source=str(path))
