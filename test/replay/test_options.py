"""``PlayOptions`` (:mod:`stmot_ros.replay.options`): every bad value is one error naming it, before ROS
starts; ``--record`` alone records the lockstep output. No ROS."""
from __future__ import annotations

from pathlib import Path

import pytest

from stmot_ros.replay import PlayOptions, ReplayError


@pytest.mark.parametrize("kwargs, message", [
    ({"rate": -1.0}, "rate -1.0 must be >= 0"),
    ({"rate": float("inf")}, "rate inf must be >= 0"),
    ({"start_offset": -0.5}, "start offset -0.5 s must be >= 0"),
    ({"clock_hz": 0.0}, "clock rate 0.0 Hz must be > 0"),
    ({"wait_for_subscribers": -1}, "wait for -1 subscribers: must be >= 0"),
    ({"window": 0}, "in-flight window 0 must be >= 1"),
    ({"wait_timeout": 0.0}, "timeouts must be > 0"),
    ({"ack_timeout": -1.0}, "timeouts must be > 0"),
    ({"lockstep_timeout": 0.0}, "timeouts must be > 0"),
    ({"lockstep_ahead": -1}, "lockstep ahead -1 must be >= 0"),
    ({"record_idle": -1.0}, "record idle time -1.0 s must be >= 0"),
    ({"max_loops": 0}, "max loops 0 must be >= 1"),
    ({"record_topics": ("/tracks",)}, "--record-topics needs --record OUT_BAG"),
])
def test_bad_values(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ReplayError, match=message.replace("(", r"\(")):
        PlayOptions(**kwargs)  # type: ignore[arg-type]


def test_defaults_and_derived_values() -> None:
    opt = PlayOptions()
    assert (opt.rate, opt.lockstep_output, opt.lockstep_ahead, opt.window, opt.record_topics) == \
        (1.0, "/tracks", None, 4, ())
    assert not opt.lossless and PlayOptions(rate=0).lossless and PlayOptions(lockstep=True).lossless
    assert PlayOptions(record=Path("rec")).record_topics == ("/tracks",)
    assert PlayOptions(record=Path("rec"), lockstep_output="/out").record_topics == ("/out",)
    assert PlayOptions(record=Path("rec"), record_topics=("/a", "/b")).record_topics == ("/a", "/b")
