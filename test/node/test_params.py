"""config/stmot.yaml documents every parameter, with the values the node starts from."""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import yaml

from stmot_ros.core.config import preset, to_mapping
from stmot_ros.node.params import NodeSettings

SHIPPED = Path(__file__).resolve().parents[2] / "config" / "stmot.yaml"


def test_shipped_yaml_lists_every_parameter_with_its_default() -> None:
    text = SHIPPED.read_text(encoding="utf-8")
    node = yaml.safe_load(text)["stmot_node"]["ros__parameters"]
    assert node == dataclasses.asdict(NodeSettings()), "node settings: file and NodeSettings differ"
    commented = {m[1]: yaml.safe_load(m[2]) for m in re.finditer(r"^    # (\w+): (.+)$", text, re.M)}
    tracker = to_mapping(preset(NodeSettings().preset))
    assert {k: commented.get(k) for k in tracker} == tracker, "tracker: commented values are not the preset's"
