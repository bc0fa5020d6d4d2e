"""Fixed-lag output: hand-made snapshot sequences, and lag 0 equal to the online tracker."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from stmot_ros.core.config import preset
from stmot_ros.core.detection import Detections
from stmot_ros.core.fixed_lag import FixedLagOutput
from stmot_ros.core.track import TrackSnapshot
from stmot_ros.core.tracker import FrameInput, Tracker


def snap(tid: int, x: float, misses: int = 0, confirmed: bool = True, reportable: bool = True,
         world: tuple[float, float] | None = None) -> TrackSnapshot:
    return TrackSnapshot(tid, np.array([x, 0.0, 10.0, 20.0]), 1.0, None if world is None else np.array(world),
                         misses, confirmed, reportable)


def run(lag: int, frames: list[list[TrackSnapshot]], max_predicted: int = 2) -> dict[int, dict[int, float]]:
    """frame -> {track id: box x} of everything emitted, after a final flush."""
    out = FixedLagOutput[int](lag, max_predicted)
    got: dict[int, dict[int, float]] = {}
    for k, snaps in enumerate(frames, start=1):
        for key, outputs in out.push(k, snaps):
            got[key] = {o.track_id: float(o.box[0]) for o in outputs}
    for key, outputs in out.flush():
        got[key] = {o.track_id: float(o.box[0]) for o in outputs}
    assert sorted(got) == list(range(1, len(frames) + 1)), "every frame is emitted once, in order"
    return got


def test_frames_are_emitted_lag_frames_late_and_flushed_at_the_end() -> None:
    out = FixedLagOutput[str](2, 0)
    assert out.push("a", []) == [] and out.push("b", []) == [] and len(out) == 2
    assert [k for k, _ in out.push("c", [])] == ["a"]
    assert [k for k, _ in out.flush()] == ["b", "c"] and len(out) == 0


def test_a_confirmed_track_is_back_filled_within_the_lag() -> None:
    frames = [[snap(1, 0, confirmed=False)], [snap(1, 1, confirmed=False)], [snap(1, 2)], [snap(1, 3)]]
    assert run(0, frames) == {1: {}, 2: {}, 3: {1: 2.0}, 4: {1: 3.0}}        # online: from confirmation on
    assert run(1, frames) == {1: {}, 2: {1: 1.0}, 3: {1: 2.0}, 4: {1: 3.0}}
    assert run(2, frames) == {1: {1: 0.0}, 2: {1: 1.0}, 3: {1: 2.0}, 4: {1: 3.0}}


def test_a_miss_followed_by_a_match_within_the_lag_is_interpolated() -> None:
    # associated at x=0, two misses (predicted boxes at 100, 200), associated again at x=30
    frames = [[snap(1, 0)], [snap(1, 100, misses=1)], [snap(1, 200, misses=2)], [snap(1, 30)]]
    assert run(3, frames)[2] == {1: 10.0} and run(3, frames)[3] == {1: 20.0}
    lag1 = run(1, frames)  # frame 2 is decided before the match of frame 4 is known: the prediction
    assert lag1[2] == {1: 100.0} and lag1[3] == {1: 20.0}


def test_world_positions_are_interpolated_with_the_box() -> None:
    out = FixedLagOutput[int](2, 2)
    frames = [[snap(1, 0, world=(0.0, 0.0))], [snap(1, 5, misses=1, world=(0.0, 0.0))],
              [snap(1, 10, world=(4.0, 2.0))]]
    emitted = [o for k, snaps in enumerate(frames) for _, outs in out.push(k, snaps) for o in outs]
    emitted += [o for _, outs in out.flush() for o in outs]
    np.testing.assert_allclose(emitted[1].world_xy, [2.0, 1.0])


def test_a_track_that_is_lost_reports_only_max_predicted_predictions() -> None:
    frames = [[snap(1, 0)], [snap(1, 1, misses=1)], [snap(1, 2, misses=2)], [snap(1, 3, misses=3)], []]
    for lag in (0, 4):
        got = run(lag, frames, max_predicted=2)
        assert [sorted(got[k]) for k in range(1, 6)] == [[1], [1], [1], [], []]


def test_the_newest_snapshot_in_the_window_decides_the_score_floor() -> None:
    frames = [[snap(1, 0)], [snap(1, 1)], [snap(1, 2, reportable=False)]]
    assert sorted(run(0, frames)) == [1, 2, 3] and run(0, frames)[1] == {1: 0.0}
    assert run(2, frames) == {1: {}, 2: {}, 3: {}}


def test_memory_is_released_when_tracks_end() -> None:
    out = FixedLagOutput[int](3, 2)
    for k in range(200):  # a new track every frame, each living 5 frames
        out.push(k, [snap(t, float(k)) for t in range(max(0, k - 4), k + 1)])
    assert len(out) == 3 and len(out._last_match) <= 8


def test_bad_arguments_are_rejected() -> None:
    with pytest.raises(ValueError, match="lag"):
        FixedLagOutput(-1, 0)


def _stream(seed: int, n: int = 150) -> list[Detections]:
    """Three boxes moving linearly with random misses, jitter and false positives (tlwh pixels)."""
    rng = np.random.default_rng(seed)
    frames = []
    for k in range(n):
        boxes = [[100 + 3 * k + 50 * i, 200 - k + 80 * i, 40, 90] for i in range(3) if rng.random() > 0.25]
        boxes += [[rng.uniform(0, 600), rng.uniform(0, 400), 40, 90] for _ in range(rng.poisson(0.5))]
        arr = np.array(boxes, dtype=np.float64).reshape(-1, 4) + rng.normal(0, 1.5, (len(boxes), 4))
        frames.append(Detections(arr, rng.uniform(10, 100, len(arr))))
    return frames


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_lag_zero_reports_exactly_what_the_online_tracker_returns(seed: int) -> None:
    cfg = preset("online").replace(spatial=False)
    online, lagged_tracker = Tracker(cfg), Tracker(cfg)
    lagged = FixedLagOutput[int](0, cfg.report_max_misses)
    for k, dets in enumerate(_stream(seed)):
        expected = online.step(FrameInput(dets))
        lagged_tracker.step(FrameInput(dets))
        [(key, got)] = lagged.push(k, lagged_tracker.last_snapshots)
        assert key == k and [o.track_id for o in got] == [o.track_id for o in expected]
        for a, b in zip(got, expected):
            np.testing.assert_array_equal(a.box, b.box)
            assert a.score == b.score


def test_a_lag_reports_more_of_the_same_tracks() -> None:
    cfg = preset("online").replace(spatial=False)
    rows: dict[int, set[tuple[int, int]]] = {}
    for lag in (0, 5):
        tracker, lagged = Tracker(cfg), FixedLagOutput[int](lag, cfg.report_max_misses)
        got: set[tuple[int, int]] = set()
        for k, dets in enumerate(_stream(3)):
            tracker.step(FrameInput(dets))
            got |= {(f, o.track_id) for f, outs in lagged.push(k, tracker.last_snapshots) for o in outs}
        got |= {(f, o.track_id) for f, outs in lagged.flush() for o in outs}
        rows[lag] = got
    assert len(rows[5] - rows[0]) > len(rows[0] - rows[5]), "back-filled and interpolated frames"
    assert {t for _, t in rows[5]} <= {t for _, t in rows[0]}, "the same tracks: the lag only changes reporting"


def test_a_class_override_of_report_max_misses_applies_to_that_class_only() -> None:
    cfg = preset("default").replace(report_max_misses=0, class_overrides={"pedestrian": {"report_max_misses": 2}})
    stage: FixedLagOutput[int] = FixedLagOutput.for_config(cfg)
    assert stage.by_class == {"pedestrian": 2} and stage.follows(cfg) and not stage.follows(preset("default"))
    ped, car = dataclasses.replace(snap(1, 0.0, misses=1), label="pedestrian"), dataclasses.replace(
        snap(2, 50.0, misses=1), label="car")
    (_, outputs), = stage.push(0, [ped, car])
    assert [(o.track_id, o.label) for o in outputs] == [(1, "pedestrian")]  # the car's predicted box is not


def test_a_snapshots_own_report_limit_is_kept() -> None:
    """A young track's snapshot allows fewer predicted frames (``report_misses``) than the stage's maximum."""
    young, old = dataclasses.replace(snap(1, 0.0, misses=1), report_misses=0), \
        dataclasses.replace(snap(2, 50.0, misses=1), report_misses=2)
    (_, outputs), = FixedLagOutput[int](0, 2).push(0, [young, old, snap(3, 90.0, misses=2)])
    assert [o.track_id for o in outputs] == [2, 3]  # 3 has no own limit: the stage's 2
