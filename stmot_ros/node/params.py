"""The node's parameters: every tracker config field plus the node's own, each declared once.

Descriptions and ranges come from one table: :data:`stmot_ros.core.config.FIELD_SPECS` for the tracker and
:data:`NODE_SPECS` here. Float parameters are declared with dynamic typing so that ``-p x:=30`` (an integer on
the command line) is accepted and converted; ranges are then enforced by the validating callback (rclpy only
checks ``floating_point_range`` for double values).

Who may change what at runtime (:func:`read_only`): the start-up-only parameters (:data:`STARTUP_ONLY`) never;
of the others only :data:`RUNTIME_TUNABLE` (what is drawn and how health is judged) by default. Every other
parameter decides what is tracked, eliminated or reported - each tracker field can suppress tracks (e.g.
``min_confidence``, ``nms_iou``, ``match_threshold``, ``min_hits``), and so can the calibration (``calibrate``,
the mount, the odometry bounds: the safe distance), the pairing, the overload bound and the label
(``class_id``) - so any peer on the domain could switch the safety logic off through ``set_parameters``. Those
are declared read-only (rclpy refuses the change, ``ros2 param describe`` shows it) unless the node is started
with ``allow_runtime_changes:=true``. rclpy is imported only when parameters are declared, so that the help
(:mod:`stmot_ros.node.usage`) needs none of ROS.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields
from typing import Any

from stmot_ros.core.config import (FIELD_SPECS, PRESETS, FieldSpec, TrackerConfig, from_mapping, preset,
                                   to_mapping)
from stmot_ros.errors import ConfigError
from stmot_ros.runtime import PREFAULT_DEFAULT_MB, PREFAULT_MAX_BYTES


@dataclass(frozen=True)
class NodeSettings:
    """The node's own settings (units in :data:`NODE_SPECS`)."""

    preset: str = "default"
    image_transport: str = "auto"
    use_images: str = "auto"
    reliable: bool = False
    sync_slop: float = 0.0
    sync_queue: int = 30
    class_id: str = "pedestrian"
    calibrate: bool = True
    camera_from_tf: bool = True
    camera_height: float = 1.5
    camera_pitch: float = 0.0
    odom_buffer: float = 10.0
    max_odom_gap: float = 0.5
    odom_wait: float = 0.1
    max_queue_delay: float = 0.5
    publish_markers: bool = True
    publish_debug_image: bool = False
    diagnostics_period: float = 1.0
    max_processing_ms: float = 50.0
    flush_timeout: float = 0.5
    prefault_mb: int = PREFAULT_DEFAULT_MB
    allow_runtime_changes: bool = False


NODE_SPECS: dict[str, FieldSpec] = {
    "preset": FieldSpec("Tracker preset the other tracker parameters start from: default (online), near-online "
                        "(output held back 5 frames), vehicle or paper (start-up only)."),
    "image_transport": FieldSpec("auto: subscribe both camera/image_raw (sensor_msgs/Image) and "
                                 "camera/image_raw/compressed (sensor_msgs/CompressedImage) and keep the one that "
                                 "delivers first; raw or compressed: only that one (start-up only)."),
    "use_images": FieldSpec("Whether to subscribe to the image topics. auto = when the tracker needs pixels (the "
                            "spatial or temporal feature on) or publish_debug_image is set; true = always; false = "
                            "never, each detection array is then a frame of its own, with odometry and camera_info "
                            "alone (start-up only)."),
    "reliable": FieldSpec("Reliable QoS for image, detections, camera_info and odom instead of the sensor-data "
                          "profile (best effort) (start-up only)."),
    "sync_slop": FieldSpec("Largest stamp difference (s) at which a detection array still pairs with an image.",
                           0.0, 1.0),
    "sync_queue": FieldSpec("Messages buffered per stream while waiting for a partner.", 1, 1000),
    "class_id": FieldSpec("class_id written into results[0] of every published track (no NUL characters)."),
    "calibrate": FieldSpec("Place tracks in the world and apply the safe distance when camera_info and odom "
                           "are available."),
    "camera_from_tf": FieldSpec("Take the camera mount (height, pitch, offsets) from /tf_static (base_link -> the "
                                "image's frame) when it is published; camera_height/camera_pitch otherwise."),
    "camera_height": FieldSpec("Camera mount height above the ground (m).", 0.01, 100.0),
    "camera_pitch": FieldSpec("Camera pitch below the horizon (rad, positive looks down).", -1.5, 1.5),
    "odom_buffer": FieldSpec("Seconds of odometry kept for interpolating the ego pose between samples.", 0.1, 600.0),
    "max_odom_gap": FieldSpec("Largest odometry gap (s) interpolated across; beyond it calibration is skipped "
                              "for the frame.", 0.001, 60.0),
    "odom_wait": FieldSpec("With calibration: a frame waits at most this long (s, wall time) for an odometry sample "
                           "at or after its stamp, so that its ego pose is interpolated between two samples, not "
                           "extrapolated, and the first frames for the first camera_info, odometry and (with "
                           "camera_from_tf) camera mount (once in vain: not again); 0 never waits.", 0.0, 5.0),
    "max_queue_delay": FieldSpec("Overload bound: a frame whose image or detections waited longer than this (s) in "
                                 "the subscription queue (the node busy with earlier frames) is dropped unprocessed "
                                 "and counted (dropped_overload), so that latency stays bounded; 0: never dropped.",
                                 0.0, 60.0),
    "publish_markers": FieldSpec("Publish tracks/markers (MarkerArray in the odom frame) when calibrated."),
    "publish_debug_image": FieldSpec("Publish tracks/image, the input image annotated with the tracks."),
    "diagnostics_period": FieldSpec("Period of /diagnostics (s) (start-up only).", 0.05, 60.0),
    "max_processing_ms": FieldSpec("Per-frame processing time (p99) above which diagnostics report WARN (ms).",
                                   0.1, 10000.0),
    "flush_timeout": FieldSpec("With output_lag > 0: seconds without a new frame after which the frames held back "
                               "are published (the stream paused or ended).", 0.01, 60.0),
    "prefault_mb": FieldSpec("Heap memory (MB) written once at start-up and kept, so that the first large images "
                             "do not wait for fresh memory pages; 0: off (start-up only).", 0,
                             PREFAULT_MAX_BYTES >> 20),
    "allow_runtime_changes": FieldSpec("Let set_parameters change the parameters that decide what is tracked, "
                                       "eliminated and reported (calibration, safe distance, confidence, NMS, every "
                                       "tracker field...) while the node runs; each change is logged (start-up "
                                       "only)."),
}

IMAGE_TRANSPORTS = ("auto", "raw", "compressed")
USE_IMAGES = ("auto", "true", "false")
TEXT_OR_BOOL = frozenset({"use_images"})  # a text parameter whose "true"/"false" ROS hands over as a bool
STARTUP_ONLY = frozenset({"preset", "image_transport", "use_images", "reliable", "camera_from_tf", "prefault_mb",
                          "diagnostics_period", "allow_runtime_changes"})
RUNTIME_TUNABLE = frozenset({"publish_markers", "publish_debug_image", "max_processing_ms", "flush_timeout"})
_NODE_FIELDS = {f.name: f for f in fields(NodeSettings)}
_TRACKER_FIELDS = {f.name: f for f in fields(TrackerConfig)}


def read_only(name: str, allow_runtime_changes: bool) -> bool:
    """Whether parameter ``name`` refuses runtime changes (see the module docstring)."""
    return name in STARTUP_ONLY or not (allow_runtime_changes or name in RUNTIME_TUNABLE)


def uses_images(settings: NodeSettings, config: TrackerConfig) -> bool:
    """Whether the node subscribes to images: ``use_images`` true, or auto and the tracker config has an image
    feature on (spatial or temporal: the motion term needs boxes only) or the debug image is asked for."""
    if settings.use_images != "auto":
        return settings.use_images == "true"
    return config.spatial or config.temporal or settings.publish_debug_image


def _descriptor(name: str, spec: FieldSpec, kind: type, allow_runtime_changes: bool) -> Any:
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

    desc = ParameterDescriptor(name=name, description=spec.description,
                               read_only=read_only(name, allow_runtime_changes))
    if name in TEXT_OR_BOOL:
        desc.dynamic_typing = True
        desc.additional_constraints = "auto, true or false"
    low = -1e300 if spec.low is None else spec.low
    high = 1e300 if spec.high is None else spec.high
    if kind is float:
        desc.dynamic_typing = True
        desc.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)]
        desc.additional_constraints = f"a number in [{low}, {high}] (integers are accepted)"
    elif kind is int and kind is not bool:
        desc.integer_range = [IntegerRange(from_value=int(max(low, -2**63)), to_value=int(min(high, 2**63 - 1)),
                                           step=1)]
    return desc


def declare(node: Any) -> tuple[NodeSettings, TrackerConfig]:
    """Declare every parameter on ``node`` (an rclpy Node) and return the validated start-up values.

    Raises :class:`ConfigError` naming the parameter when an override is of the wrong type or out of range.
    """
    settings_defaults = dataclasses.asdict(NodeSettings())
    values: dict[str, Any] = {}
    # allow_runtime_changes first: it decides which of the others are read-only
    for name in ["allow_runtime_changes", *settings_defaults]:
        if name in values:
            continue
        default = settings_defaults[name]
        allowed = values.get("allow_runtime_changes") is True
        node.declare_parameter(name, default, _descriptor(name, NODE_SPECS[name], type(default), allowed))
        values[name] = node.get_parameter(name).value
    settings = node_settings(values)
    base = to_mapping(preset(settings.preset))
    tracker_values: dict[str, Any] = {}
    for name, default in base.items():
        kind = type(_TRACKER_FIELDS[name].default)
        node.declare_parameter(name, default, _descriptor(name, FIELD_SPECS[name], kind,
                                                          settings.allow_runtime_changes))
        tracker_values[name] = node.get_parameter(name).value
    return settings, from_mapping(tracker_values, source="parameters")


def node_settings(values: dict[str, Any]) -> NodeSettings:
    """Validated :class:`NodeSettings` from parameter values (ints accepted for floats)."""
    kwargs: dict[str, Any] = {}
    for name, value in values.items():
        kind = type(_NODE_FIELDS[name].default)
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if name in TEXT_OR_BOOL and isinstance(value, bool):
            value = "true" if value else "false"
        if kind is bool and not isinstance(value, bool) or kind is str and not isinstance(value, str) or \
                kind in (int, float) and (isinstance(value, bool) or not isinstance(value, kind)):
            raise ConfigError(f"parameter {name}: expected {kind.__name__}, got {value!r}")
        spec = NODE_SPECS[name]
        if kind in (int, float) and (spec.low is not None and value < spec.low or
                                     spec.high is not None and value > spec.high):
            raise ConfigError(f"parameter {name}: {value!r} is outside [{spec.low}, {spec.high}]")
        kwargs[name] = value
    settings = NodeSettings(**kwargs)
    if settings.image_transport not in IMAGE_TRANSPORTS:
        raise ConfigError(f"parameter image_transport: {settings.image_transport!r} is not one of "
                          f"{', '.join(IMAGE_TRANSPORTS)}")
    if settings.use_images not in USE_IMAGES:
        raise ConfigError(f"parameter use_images: {settings.use_images!r} is not one of {', '.join(USE_IMAGES)}")
    if settings.preset not in PRESETS:
        raise ConfigError(f"parameter preset: {settings.preset!r} is not one of {', '.join(PRESETS)}")
    if "\x00" in settings.class_id:  # a ROS string ends at NUL: the tracks encoder rejects it
        raise ConfigError(f"parameter class_id: {settings.class_id!r} contains a NUL character")
    return settings


def split_changes(changes: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(node setting changes, tracker config changes) of a parameter update; unknown names raise."""
    node_changes, tracker_changes = {}, {}
    for name, value in changes.items():
        if name in _NODE_FIELDS:
            node_changes[name] = value
        elif name in _TRACKER_FIELDS:
            tracker_changes[name] = value
        elif name != "use_sim_time":
            raise ConfigError(f"unknown parameter {name}")
    return node_changes, tracker_changes


def apply_changes(settings: NodeSettings, config: TrackerConfig,
                  changes: dict[str, Any]) -> tuple[NodeSettings, TrackerConfig, list[str]]:
    """The settings and tracker config after a parameter update ``changes`` (name -> value), and the names of
    the tracker fields it changes; ConfigError naming the parameter when a value is rejected."""
    node_changes, tracker_changes = split_changes(changes)
    new_settings = node_settings({**dataclasses.asdict(settings), **node_changes})
    new_config = config.replace(**tracker_changes) if tracker_changes else config
    return new_settings, new_config, sorted(tracker_changes)


PARAMS_FILE_HEAD = """\
# Parameters of stmot_node (ROS 2 parameter file). Every tracker field of stmot_ros/core/config.py and
# every node setting of stmot_ros/node/params.py can be set here; values below are the defaults.
# Use: stmot node --ros-args --params-file config/stmot.yaml  (or the launch file).
# Written by: python -m stmot_ros.node.params > config/stmot.yaml
"""


def params_file() -> str:
    """The text of ``config/stmot.yaml``: every node setting with its default and every tracker field of the
    default preset, commented out, each under its description."""
    import yaml

    def value(v: Any) -> str:
        return "''" if v == "" else yaml.safe_dump(v, default_flow_style=True, width=10 ** 6).splitlines()[0]

    lines = ["stmot_node:", "  ros__parameters:", "    # --- node"]
    for f in fields(NodeSettings):
        lines += [f"    # {NODE_SPECS[f.name].description}", f"    {f.name}: {value(getattr(NodeSettings(), f.name))}"]
    base = NodeSettings().preset
    lines.append(f"    # --- tracker: uncomment to override the preset (values shown are the '{base}' preset)")
    for name, v in to_mapping(preset(base)).items():
        lines += [f"    # {FIELD_SPECS[name].description}", f"    # {name}: {value(v)}"]
    return PARAMS_FILE_HEAD + "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(params_file(), end="")
