"""The frozen config: validation, presets, YAML loading (plain, tracker: and ros__parameters forms)."""
from __future__ import annotations

from pathlib import Path

import pytest

from stmot_ros.core.config import FIELD_SPECS, TrackerConfig, from_mapping, load_config, preset
from stmot_ros.errors import ConfigError


def test_every_field_has_a_spec() -> None:
    import dataclasses
    assert {f.name for f in dataclasses.fields(TrackerConfig)} == set(FIELD_SPECS)


def test_frozen_and_replace_validates() -> None:
    cfg = TrackerConfig()
    with pytest.raises(dataclasses_frozen_error()):
        cfg.min_hits = 5  # type: ignore[misc]
    with pytest.raises(ConfigError, match="nms_iou"):
        cfg.replace(nms_iou=1.5)


def dataclasses_frozen_error() -> type[Exception]:
    import dataclasses
    return dataclasses.FrozenInstanceError


def test_int_accepted_for_float_and_bad_types_rejected() -> None:
    assert from_mapping({"match_threshold": 0}).match_threshold == 0.0
    assert isinstance(from_mapping({"safe_distance": 30}).safe_distance, float)
    with pytest.raises(ConfigError, match="min_hits"):
        from_mapping({"min_hits": 2.5})
    with pytest.raises(ConfigError, match="spatial"):
        from_mapping({"spatial": "yes"})
    with pytest.raises(ConfigError, match="unknown tracker setting 'bogus'"):
        from_mapping({"bogus": 1})


def test_presets_differ() -> None:
    assert preset("paper") != preset("default")
    assert preset("paper").motion is False


def test_the_paper_preset_takes_the_papers_steps_literally() -> None:
    """Full ILDA weighting, the paper's threshold rule, one histogram per box, and none of the additions."""
    p = preset("paper")
    assert (p.ilda_blend, p.association_rule, p.hist_stripes) == (1.0, "paper", 1)
    assert (p.spatial, p.temporal) == (True, True)
    additions = {"motion": False, "second_pass": False, "adaptive_confidence": False, "ego_motion_compensation": False,
                 "size_priors": False, "spatial_floor": 0.0, "fast_confirm_quantile": 1.0,
                 "report_score_quantile": 0.0, "report_max_misses": 0, "report_detection_box": False,
                 "output_lag": 0, "class_overrides": "", "height_line": False}
    assert {k: getattr(p, k) for k in additions} == additions
    assert p.std_measurement_size_still == p.std_measurement  # one measurement noise, whatever the camera does
    assert preset("default").association_rule == "gate"


def test_cross_class_suppression_is_off_but_in_the_vehicle_preset() -> None:
    assert preset("default").class_nms_iou == 1.0 and preset("paper").class_nms_iou == 1.0
    assert preset("vehicle").class_nms_iou == 0.5
    with pytest.raises(ConfigError, match=r"class_nms_iou: 1.5 is outside \[0.0, 1.0\]"):
        from_mapping({"class_nms_iou": 1.5})


def test_the_height_line_is_on_by_default_and_off_on_a_vehicle() -> None:
    assert preset("default").height_line and preset("near-online").height_line
    assert not preset("vehicle").height_line
    assert from_mapping({"height_line_window": 50}).height_line_window == 50
    with pytest.raises(ConfigError, match=r"height_line_window: 49 is outside \[50, 2000\]"):
        from_mapping({"height_line_window": 49})
    with pytest.raises(ConfigError, match=r"height_line_window: 2001 is outside \[50, 2000\]"):
        from_mapping({"height_line_window": 2001})
    with pytest.raises(ConfigError, match=r"height_line_min_fraction: 1.5 is outside \[0.0, 1.0\]"):
        from_mapping({"height_line_min_fraction": 1.5})


def test_association_rule_is_gate_or_paper() -> None:
    assert from_mapping({"association_rule": "paper"}).association_rule == "paper"
    with pytest.raises(ConfigError, match="association_rule: 'soft' is not one of gate, paper"):
        from_mapping({"association_rule": "soft"})
    with pytest.raises(ConfigError, match="unknown preset"):
        preset("nope")


def test_default_preset_is_online_and_the_lag_is_named() -> None:
    """A vehicle gets every frame at once out of the box; the fixed-lag output is the near-online preset, which
    differs from the default only in the lag and the confirmation the lag makes free."""
    assert preset("default").output_lag == 0 and preset("default") == TrackerConfig()
    assert preset("online") == preset("default")
    near = preset("near-online")
    assert near.output_lag == 5
    assert near.replace(output_lag=0, min_hits=4, fast_confirm_quantile=0.9) == preset("default")
    assert all(preset(name).output_lag == 0 for name in ("vehicle", "paper"))


def test_load_yaml_forms(tmp_path: Path) -> None:
    plain = tmp_path / "a.yaml"
    plain.write_text("min_hits: 5\n")
    assert load_config(plain).min_hits == 5
    nested = tmp_path / "b.yaml"
    nested.write_text("tracker:\n  max_age: 7\n")
    assert load_config(nested).max_age == 7
    ros = tmp_path / "c.yaml"
    ros.write_text("stmot_node:\n  ros__parameters:\n    max_age: 9\n    image_transport: raw\n")
    assert load_config(ros).max_age == 9
    bad = tmp_path / "d.yaml"
    bad.write_text("min_hits: -3\n")
    with pytest.raises(ConfigError, match=r"d\.yaml: min_hits"):
        load_config(bad)
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.yaml")


def test_class_overrides_apply_to_their_class_only(tmp_path: Path) -> None:
    cfg = from_mapping({"min_hits": 4, "class_overrides": {"pedestrian": {"min_hits": 2, "safe_distance": 30}}})
    assert cfg.class_overrides == "{pedestrian: {min_hits: 2, safe_distance: 30}}"  # a mapping kept as its text
    ped = cfg.for_class("pedestrian")
    assert (ped.min_hits, ped.safe_distance, ped.class_overrides) == (2, 30.0, "")
    assert cfg.for_class("car") is cfg and cfg.for_class(None) is cfg
    path = tmp_path / "c.yaml"
    path.write_text("class_overrides:\n  cyclist:\n    max_age: 3\n", encoding="utf-8")
    assert load_config(path).for_class("cyclist").max_age == 3


def test_a_files_class_overrides_section_is_merged_into_the_presets(tmp_path: Path) -> None:
    """vehicle has {pedestrian: {min_hits: 3, report_max_misses: 2, report_max_misses_still: 2}, car:
    {fast_confirm_quantile: 0.7}}: a file's nested section adds to and changes that class's settings and adds
    classes, keeping the others; a quoted string replaces the whole field; a bad setting in the section is still
    named."""
    path = tmp_path / "c.yaml"
    path.write_text("class_overrides:\n  pedestrian: {box_width_scale: 0.5, min_hits: 4}\n  cyclist: {max_age: 3}\n",
                    encoding="utf-8")
    cfg = load_config(path, base="vehicle")
    ped = cfg.for_class("pedestrian")
    assert (ped.box_width_scale, ped.min_hits, ped.report_max_misses) == (0.5, 4, 2)
    assert cfg.for_class("cyclist").max_age == 3 and cfg.for_class("car").box_width_scale == 1.0
    assert cfg.for_class("car").fast_confirm_quantile == 0.7  # the preset's car section is kept
    path.write_text('class_overrides: "{pedestrian: {box_width_scale: 0.5}}"\n', encoding="utf-8")
    ped = load_config(path, base="vehicle").for_class("pedestrian")
    assert (ped.box_width_scale, ped.min_hits, ped.report_max_misses) == (0.5, 2, 0)  # the preset's own values
    path.write_text("class_overrides:\n  pedestrian: {box_width_scale: 0.01}\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="box_width_scale: 0.01 is outside"):
        load_config(path, base="vehicle")
    path.write_text("class_overrides:\n  01: {min_hits: 2}\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"c.yaml: class_overrides: class id 1 is not text \(quote it"):
        load_config(path, base="vehicle")
    path.write_text("class_overrides: {}\n", encoding="utf-8")  # an empty section changes nothing
    assert load_config(path, base="vehicle").class_overrides == preset("vehicle").class_overrides


@pytest.mark.parametrize("overrides, says", [
    ({"pedestrian": {"min_hitz": 2}}, "class 'pedestrian': unknown tracker setting 'min_hitz'"),
    ({"pedestrian": {"min_hits": 0}}, "class_overrides of 'pedestrian': min_hits: 0 is outside [1, 1000]"),
    ("[1, 2", "class_overrides: not valid YAML"),
    ("[1, 2]", "expected a mapping of class id to a mapping of settings"),
    (7, "class_overrides: expected text"),
    ("{01: {min_hits: 2}}", "class id 1 is not text (quote it"),
    ({"car": {"spatial": False}}, "class 'car': spatial is one setting for all classes"),
    ({"car": {"output_lag": 2}}, "class 'car': output_lag is one setting for all classes"),
    ({"pedestrian": {"class_nms_iou": 0.3}}, "class 'pedestrian': class_nms_iou is one setting for all classes"),
])
def test_bad_class_overrides_name_the_class_and_field(overrides: object, says: str) -> None:
    with pytest.raises(ConfigError) as err:
        from_mapping({"class_overrides": overrides})
    assert says in str(err.value) and "\n" not in str(err.value)
