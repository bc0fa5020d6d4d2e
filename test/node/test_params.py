"""config/stmot.yaml documents every parameter, with the values the node starts from."""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest
import yaml

from stmot_ros.core.config import FIELD_SPECS, preset, to_mapping
from stmot_ros.errors import ConfigError
from stmot_ros.node.params import (NODE_SPECS, RUNTIME_TUNABLE, STARTUP_ONLY, NodeSettings, apply_changes,
                                  read_only)

SHIPPED = Path(__file__).resolve().parents[2] / "config" / "stmot.yaml"


def test_shipped_yaml_is_the_generated_one() -> None:
    from stmot_ros.node.params import params_file
    assert SHIPPED.read_text(encoding="utf-8") == params_file(), \
        "config/stmot.yaml is stale: python -m stmot_ros.node.params > config/stmot.yaml"


def test_shipped_yaml_lists_every_parameter_with_its_default() -> None:
    text = SHIPPED.read_text(encoding="utf-8")
    node = yaml.safe_load(text)["stmot_node"]["ros__parameters"]
    assert node == dataclasses.asdict(NodeSettings()), "node settings: file and NodeSettings differ"
    commented = {m[1]: yaml.safe_load(m[2]) for m in re.finditer(r"^    # (\w+): (.+)$", text, re.M)}
    tracker = to_mapping(preset(NodeSettings().preset))
    assert {k: commented.get(k) for k in tracker} == tracker, "tracker: commented values are not the preset's"
    described = {name: desc for desc, name in re.findall(r"^    # (.+)\n    (\w+): ", text, re.M)}
    assert described == {name: spec.description for name, spec in NODE_SPECS.items()}, "node: comments differ"


def test_changes_are_validated_and_split() -> None:
    settings, config = NodeSettings(), preset("default")
    new, cfg, tracker = apply_changes(settings, config, {"sync_slop": 0.02, "max_age": 3, "use_sim_time": True})
    assert new.sync_slop == 0.02 and cfg.max_age == 3 and tracker == ["max_age"] and settings.sync_slop == 0.0
    assert apply_changes(settings, config, {"odom_wait": 1})[0].odom_wait == 1.0  # an int for a float
    for bad, match in (({"sync_slop": 2.0}, "sync_slop"), ({"nope": 1}, "unknown parameter nope"),
                       ({"class_id": "car\x00"}, "class_id.*NUL"), ({"nms_iou": 3.0}, "nms_iou")):
        with pytest.raises(ConfigError, match=match):
            apply_changes(settings, config, bad)


def test_what_decides_the_tracks_is_read_only_unless_allowed() -> None:
    safety = ["calibrate", "safe_distance", "min_confidence", "nms_iou", "class_id", "camera_height", "max_odom_gap",
              "match_threshold", "min_hits", "max_queue_delay", "sync_slop"]
    assert all(read_only(n, allow_runtime_changes=False) for n in safety)
    assert not any(read_only(n, allow_runtime_changes=True) for n in safety)
    assert all(read_only(n, allow_runtime_changes=True) for n in STARTUP_ONLY)
    assert "allow_runtime_changes" in STARTUP_ONLY and not NodeSettings().allow_runtime_changes
    assert all(read_only(n, False) for n in FIELD_SPECS)  # every tracker field can suppress tracks
    assert not any(read_only(n, False) for n in RUNTIME_TUNABLE) and RUNTIME_TUNABLE <= set(NODE_SPECS)


def test_use_images_auto_follows_the_image_features() -> None:
    """auto: images when the spatial or temporal feature needs pixels, or the debug image is asked for; the
    motion term needs boxes only. true/false (ROS hands over a bool for -p use_images:=false) decide alone; it
    is start-up only."""
    from stmot_ros.node.params import node_settings, uses_images
    auto, cfg = NodeSettings(), preset("default")
    assert auto.use_images == "auto" and uses_images(auto, cfg)  # the default preset's colour histograms
    boxes_only = cfg.replace(spatial=False, temporal=False)
    assert not uses_images(auto, boxes_only) and uses_images(auto, boxes_only.replace(temporal=True))
    assert uses_images(dataclasses.replace(auto, publish_debug_image=True), boxes_only)
    values = dataclasses.asdict(auto)
    off, on = node_settings({**values, "use_images": False}), node_settings({**values, "use_images": True})
    assert (off.use_images, on.use_images) == ("false", "true")
    assert not uses_images(off, cfg) and uses_images(on, boxes_only)
    with pytest.raises(ConfigError, match="parameter use_images: 'never' is not one of auto, true, false"):
        node_settings({**values, "use_images": "never"})
    assert "use_images" in STARTUP_ONLY and read_only("use_images", allow_runtime_changes=True)
