"""Settings of the synthetic driving scene (:class:`SynthOptions`) and its presets.

Units: s, m, m/s, deg for angles given in degrees (``*_deg``), rad otherwise, px for image sizes, Hz for rates.
Every field is validated against the range in :data:`RANGES`; a bad value raises :class:`SynthError` naming it.

Presets (:func:`preset`):

* ``default`` - 20 s, a road with straights and curves, realistic odometry noise (white + drift) and a
  realistic detector (box noise, misses growing with distance and occlusion, false positives).
* ``clean`` - the same scene family with every noise off: odometry exact, boxes exact, no false positives,
  an object is detected exactly when at least ``det_vis_min`` of it is visible.
* ``curvy`` - shorter straights and sharper, longer curves (heading rate up to the 20 deg/s limit).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from typing import Any

from msg_adapters.common import NS_PER_S
from stmot_ros.bags.conversion import DEFAULT_START_NS  # frame 1 at 2015-01-01T00:00:00Z, as stmot convert
from stmot_ros.synth.errors import SynthError


@dataclass(frozen=True)
class SynthOptions:
    """Everything that decides the generated bag; the same options give byte-identical output."""

    name: str = "synth"                 # sequence name (seqinfo.ini, custom_data)
    seed: int = 0                       # scene layout, trajectory, textures, noise
    duration: float = 20.0              # s; frames = round(duration * fps)
    fps: float = 20.0                   # camera frame rate, Hz
    width: int = 1280                   # image size, px
    height: int = 720
    hfov_deg: float = 60.0              # ideal pinhole: fx = fy = (width/2)/tan(hfov/2), principal point centred
    mount_height: float = 1.5           # camera above the ground under base_link, m (mount_x = mount_y = 0)
    pitch_deg: float = 3.0              # camera pitch, positive looking down
    start_ns: int = DEFAULT_START_NS    # stamp of frame 1, ns since the epoch
    images: bool = True                 # render images (False: no image topic, no img1/)
    raw: bool = False                   # /camera/image_raw bgr8 instead of /camera/image_raw/compressed JPEG
    jpeg_quality: int = 90              # cv2.imencode quality (deterministic)
    mot_images: bool = True             # also write the JPEGs to NAME_mot/img1 (stmot track/eval need them)
    # ego vehicle and road
    speed_min: float = 5.0              # m/s, the ego speed stays within [speed_min, speed_max]
    speed_max: float = 15.0
    max_yaw_rate_deg: float = 20.0      # deg/s, bound on speed * curvature
    straight_min: float = 30.0          # m, length of straight parts
    straight_max: float = 120.0
    curve_min_deg: float = 20.0         # total heading change of one curve
    curve_max_deg: float = 90.0
    yaw0_deg: float | None = None       # heading at frame 1; None: chosen so that the heading crosses +-180 deg
    # scene density
    walkers: float = 14.0               # pedestrians walking on the sidewalks, per 100 m of road
    standing: float = 3.0               # pedestrians standing, per 100 m
    crossings: float = 2.0              # groups of 1-3 pedestrians crossing the road, per 100 m
    parked_cars: float = 5.0            # per 100 m (both sides)
    oncoming_cars: float = 10.0         # cars in the other lane, per minute
    lead_car: float = 0.7               # probability of a car ahead in the ego lane
    lead_gap_offset: float = 0.0        # m added to the lead car's mean gap (24-32 m)
    lead_gap_swing: float = 0.0         # m added to the amplitude of its slow gap oscillation (3-8 m)
    trees: float = 8.0                  # street trees and lamp posts, per 100 m and side
    buildings: float = 0.75             # fraction of the sidewalk edges lined with facades
    # odometry (nav_msgs/Odometry on /odom)
    odom_rate: float = 50.0             # Hz
    odom_offset: float = 0.007          # s, phase of the odometry clock against the frame clock
    odom_pos_noise: float = 0.02        # m, white noise per axis
    odom_yaw_noise: float = 0.002       # rad, white noise
    odom_pos_drift: float = 0.01        # m/sqrt(s), random walk per axis
    odom_yaw_drift: float = 0.0005      # rad/sqrt(s), random walk
    odom_speed_noise: float = 0.05      # m/s, white noise on twist.linear.x
    odom_yaw_rate_noise: float = 0.005  # rad/s, white noise on twist.angular.z
    # simulated detector (/detections, det/det.txt)
    det_box_noise: float = 0.05         # std of the box centre (fraction of w, h) and of log(w), log(h)
    det_miss: float = 0.04              # base miss probability of a fully visible, large object
    det_height50: float = 18.0          # px, box height at which the detection probability halves (0: off)
    det_vis_min: float = 0.15           # visibility below which an object is never detected
    det_vis_full: float = 0.6           # visibility above which occlusion does not lower the probability
    det_fp_rate: float = 1.0            # false positives per frame (Poisson mean)
    det_score_noise: float = 0.08       # std of the score noise
    det_latency: float = 0.03           # s, log time of /detections and /ground_truth after the image stamp
    gt_min_visibility: float = 0.1      # ground truth: objects more visible than this (fraction) ...
    gt_max_distance: float = 100.0      # ... and at most this far from base_link (m); the detector sees these

    def __post_init__(self) -> None:
        validate(self)

    @property
    def frames(self) -> int:
        """Number of frames: ``max(1, round(duration * fps))``."""
        return max(1, round(self.duration * self.fps))

    @property
    def pitch(self) -> float:
        """Camera pitch in rad (positive looking down)."""
        return math.radians(self.pitch_deg)

    def replace(self, **changes: Any) -> SynthOptions:
        """A validated copy with ``changes``; unknown names raise SynthError."""
        unknown = sorted(set(changes) - {f.name for f in fields(self)})
        if unknown:
            raise SynthError(f"unknown synth option(s): {', '.join(unknown)}")
        return dataclasses.replace(self, **changes)

    def to_json(self) -> dict[str, Any]:
        """The options as a JSON-able mapping (field order)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


_INF = math.inf
RANGES: dict[str, tuple[float, float]] = {
    "duration": (0.05, 3600.0), "fps": (1.0, 120.0), "width": (32, 4096), "height": (32, 4096),
    "hfov_deg": (10.0, 150.0), "mount_height": (0.3, 5.0), "pitch_deg": (-30.0, 30.0), "jpeg_quality": (1, 100),
    "speed_min": (1.0, 40.0), "speed_max": (1.0, 40.0), "max_yaw_rate_deg": (0.0, 90.0),
    "straight_min": (0.0, 1000.0), "straight_max": (0.0, 1000.0), "curve_min_deg": (1.0, 180.0),
    "curve_max_deg": (1.0, 180.0), "yaw0_deg": (-360.0, 360.0),
    "walkers": (0.0, 100.0), "standing": (0.0, 100.0), "crossings": (0.0, 20.0), "parked_cars": (0.0, 40.0),
    "oncoming_cars": (0.0, 120.0), "lead_car": (0.0, 1.0), "lead_gap_offset": (0.0, 200.0),
    "lead_gap_swing": (0.0, 100.0), "trees": (0.0, 40.0), "buildings": (0.0, 1.0),
    "odom_rate": (1.0, 1000.0), "odom_offset": (0.0, 1.0), "odom_pos_noise": (0.0, 10.0),
    "odom_yaw_noise": (0.0, 1.0), "odom_pos_drift": (0.0, 10.0), "odom_yaw_drift": (0.0, 1.0),
    "odom_speed_noise": (0.0, 10.0), "odom_yaw_rate_noise": (0.0, 1.0),
    "det_box_noise": (0.0, 1.0), "det_miss": (0.0, 1.0), "det_height50": (0.0, 1000.0), "det_vis_min": (0.0, 1.0),
    "det_vis_full": (0.0, 1.0), "det_fp_rate": (0.0, 100.0), "det_score_noise": (0.0, 1.0),
    "det_latency": (0.0, 1.0), "gt_min_visibility": (0.0, 1.0),
    "gt_max_distance": (1.0, 1000.0),
}
_INTS = {"seed", "width", "height", "jpeg_quality", "start_ns"}
_BOOLS = {"images", "raw", "mot_images"}


def validate(o: SynthOptions) -> None:
    """SynthError naming the first field that is out of range or of the wrong type."""
    for f in fields(o):
        v = getattr(o, f.name)
        if f.name in _BOOLS:
            if not isinstance(v, bool):
                raise SynthError(f"synth option {f.name}={v!r}: expected true or false")
            continue
        if f.name == "name":
            if not isinstance(v, str) or not v or "/" in v or "\x00" in v or v in (".", ".."):
                raise SynthError(f"synth option name={v!r}: expected a non-empty name without '/'")
            continue
        if v is None and f.name == "yaw0_deg":
            continue
        if f.name in _INTS:
            if isinstance(v, bool) or not isinstance(v, int):
                raise SynthError(f"synth option {f.name}={v!r}: expected an integer")
        elif isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise SynthError(f"synth option {f.name}={v!r}: expected a finite number")
        lo, hi = RANGES.get(f.name, (-_INF, _INF))
        if not lo <= v <= hi:
            raise SynthError(f"synth option {f.name}={v!r}: must be in [{lo:g}, {hi:g}]")
    if o.seed < 0:
        raise SynthError(f"synth option seed={o.seed}: must be >= 0")
    if not 0 <= o.start_ns < 2**31 * NS_PER_S - round(o.duration * NS_PER_S) - 10 * NS_PER_S:
        raise SynthError(f"synth option start_ns={o.start_ns}: must leave the whole run inside ROS time")
    for lo, hi in (("speed_min", "speed_max"), ("straight_min", "straight_max"), ("curve_min_deg", "curve_max_deg"),
                   ("det_vis_min", "det_vis_full")):
        if getattr(o, lo) > getattr(o, hi):
            raise SynthError(f"synth options {lo}={getattr(o, lo)} > {hi}={getattr(o, hi)}")


_CLEAN = {
    "odom_pos_noise": 0.0, "odom_yaw_noise": 0.0, "odom_pos_drift": 0.0, "odom_yaw_drift": 0.0,
    "odom_speed_noise": 0.0, "odom_yaw_rate_noise": 0.0,
    "det_box_noise": 0.0, "det_miss": 0.0, "det_height50": 0.0, "det_vis_min": 0.25, "det_vis_full": 0.25,
    "det_fp_rate": 0.0, "det_score_noise": 0.0,
}
PRESETS: dict[str, dict[str, Any]] = {
    "default": {},
    "clean": _CLEAN,
    "curvy": {"straight_min": 10.0, "straight_max": 40.0, "curve_min_deg": 45.0, "curve_max_deg": 120.0,
              "speed_max": 12.0},
}


def preset(preset_name: str = "default", /, **overrides: Any) -> SynthOptions:
    """The options of preset ``preset_name`` with ``overrides`` (option fields) applied; SynthError for an
    unknown preset or field or a bad value."""
    if preset_name not in PRESETS:
        raise SynthError(f"unknown synth preset {preset_name!r}: expected one of {', '.join(PRESETS)}")
    return SynthOptions().replace(**{**PRESETS[preset_name], **overrides})
