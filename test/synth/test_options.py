"""Options, presets and their validation."""
from __future__ import annotations

import math

import pytest

from stmot_ros.errors import StmotError
from stmot_ros.synth import PRESETS, SynthError, SynthOptions, preset


def test_defaults_match_the_issue() -> None:
    o = SynthOptions()
    assert (o.width, o.height, o.fps, o.duration, o.frames) == (1280, 720, 20.0, 20.0, 400)
    assert (o.speed_min, o.speed_max, o.max_yaw_rate_deg, o.odom_rate) == (5.0, 15.0, 20.0, 50.0)
    assert o.mount_height == 1.5 and math.isclose(o.pitch, math.radians(3.0))


def test_presets() -> None:
    assert set(PRESETS) >= {"default", "clean", "curvy"}
    clean = preset("clean")
    for name in ("odom_pos_noise", "odom_yaw_noise", "odom_pos_drift", "odom_yaw_drift", "det_box_noise", "det_miss",
                 "det_fp_rate", "det_score_noise", "det_height50"):
        assert getattr(clean, name) == 0.0, name
    assert preset("default") == SynthOptions()
    assert preset("curvy").straight_max < SynthOptions().straight_max
    assert preset("clean", seed=4, duration=3.0).seed == 4


@pytest.mark.parametrize("changes", [{"duration": 0.0}, {"width": 10}, {"seed": -1}, {"walkers": -1.0},
                                     {"fps": math.nan}, {"images": 1}, {"name": "a/b"}, {"speed_min": 16.0},
                                     {"det_vis_min": 0.9, "det_vis_full": 0.5}, {"width": 640.5},
                                     {"start_ns": 2**31 * 10**9}])
def test_bad_values_are_rejected_with_the_field_named(changes: dict) -> None:
    with pytest.raises(SynthError) as e:
        SynthOptions().replace(**changes)
    assert isinstance(e.value, StmotError)
    assert next(iter(changes)) in str(e.value) or "speed" in str(e.value)


def test_unknown_preset_and_field() -> None:
    with pytest.raises(SynthError, match="preset"):
        preset("nope")
    with pytest.raises(SynthError, match="bogus"):
        preset("default", bogus=1)
