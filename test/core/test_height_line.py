"""The height-against-foot-row line and the near-camera boxes it raises, on hand-computed points and boxes."""
from __future__ import annotations

import numpy as np

from stmot_ros.core.height_line import MIN_POINTS, REFIT_EVERY, HeightLine, near_camera, raise_short, teaching


def _on_line(rows: np.ndarray, slope: float = 2.0, intercept: float = -100.0) -> np.ndarray:
    return slope * rows + intercept


def _line(slope: float = 2.0, intercept: float = -100.0) -> HeightLine:
    line = HeightLine(400)
    rows = np.arange(100.0, 100.0 + MIN_POINTS)
    line.add(rows, _on_line(rows, slope, intercept))
    return line


def test_the_line_is_fitted_once_enough_points_came() -> None:
    line = HeightLine(400)
    rows = np.arange(100.0, 100.0 + MIN_POINTS)
    line.add(rows[:-1], _on_line(rows[:-1]))
    assert line.slope is None and np.isnan(line.heights_at(np.array([300.0]))).all()
    line.add(rows[-1:], _on_line(rows[-1:]))
    assert np.isclose(line.slope, 2.0) and np.isclose(line.intercept, -100.0)
    assert np.allclose(line.heights_at(np.array([300.0, 150.0])), [500.0, 200.0])


def test_partial_and_false_boxes_do_not_pull_the_line() -> None:
    # 50 people on the line, 20 legs at half their height and 5 false boxes of 10 px: the median slope and
    # intercept stay those of the people (least squares gives 1.21 and -30.8)
    rows = np.arange(100.0, 150.0)
    legs = np.arange(110.0, 150.0, 2.0)
    false = np.array([100.0, 120.0, 130.0, 140.0, 149.0])
    line = HeightLine(400)
    line.add(np.concatenate([rows, legs, false]),
             np.concatenate([_on_line(rows), _on_line(legs) / 2.0, np.full(5, 10.0)]))
    assert np.isclose(line.slope, 2.0) and np.isclose(line.intercept, -100.0)


def test_the_line_is_refitted_every_few_frames_over_the_last_window() -> None:
    line = HeightLine(MIN_POINTS)
    rows = np.arange(100.0, 100.0 + MIN_POINTS)
    line.add(rows, _on_line(rows))
    for k in range(1, REFIT_EVERY + 1):  # the camera tilted: the same rows now show people 1.5 times as tall
        line.add(rows, 1.5 * _on_line(rows))
        line.add(np.zeros(0), np.zeros(0))  # a frame that teaches nothing does not count
        assert np.isclose(line.slope, 2.0 if k < REFIT_EVERY else 3.0)  # the window holds only the new points
    assert np.isclose(line.intercept, -150.0) and line.tallest == 1.5 * 198.0


def test_a_frame_bringing_more_points_than_the_window_keeps_its_last_ones() -> None:
    line = HeightLine(MIN_POINTS)
    rows = np.arange(100.0, 100.0 + 2 * MIN_POINTS)
    heights = np.concatenate([np.full(MIN_POINTS, 50.0), _on_line(rows[MIN_POINTS:])])
    line.add(rows, heights)
    assert np.isclose(line.slope, 2.0) and np.isclose(line.intercept, -100.0)


def test_clear_forgets_the_points_and_the_line() -> None:
    line = _line()
    line.clear()
    assert line.slope is None and line.tallest == 0.0
    rows = np.arange(300.0, 300.0 + MIN_POINTS - 1)
    line.add(rows, _on_line(rows))
    assert line.slope is None  # the old points do not count towards the new line


def test_no_line_without_perspective() -> None:
    line = HeightLine(400)
    line.add(np.full(MIN_POINTS, 200.0), np.arange(MIN_POINTS, dtype=float))  # one row: no slope
    assert line.slope is None
    rows = np.arange(100.0, 100.0 + MIN_POINTS)
    line = HeightLine(400)
    line.add(rows, 400.0 - rows)  # heights falling towards the camera
    assert line.slope is None and line.intercept is None


def test_a_short_box_near_the_camera_is_raised_to_the_line() -> None:
    line = _line(0.8, -40.0)  # 360 px at foot row 500, 400 at 550, 280 at 400
    boxes = np.array([[100.0, 340.0, 40.0, 160.0],   # foot 500: 160 < 0.8 * 360, raised to 360 (width x 2.25)
                      [300.0, 250.0, 80.0, 300.0],   # foot 550: 300 < 0.8 * 400, raised to 400 (width x 4 / 3)
                      [400.0, 180.0, 60.0, 320.0],   # foot 500: 320 is not under 288, a whole person: kept
                      [500.0, 300.0, 20.0, 100.0]])  # foot 400: the line's 280 is not over 0.5 * 600, far: kept
    out = raise_short(boxes, line, image_height=600.0, ratio=0.8, min_fraction=0.5)
    assert np.allclose(out[0], [75.0, 140.0, 90.0, 360.0])  # bottom row and centre column (120) kept
    assert np.allclose(out[1], [340.0 - 160.0 / 3.0, 150.0, 320.0 / 3.0, 400.0])
    assert np.allclose(out[2:], boxes[2:])
    assert np.allclose(boxes[0], [100.0, 340.0, 40.0, 160.0])  # a new array
    # a line taller than the foot row: the box reaches the image's top row, no further (600 of 1100 px)
    tall = raise_short(np.array([[100.0, 400.0, 40.0, 200.0]]), _line(), 900.0, 0.8, 0.5)
    assert np.allclose(tall, [[60.0, 0.0, 120.0, 600.0]])


def test_no_box_is_raised_within_the_tallest_taught_box_or_lowered() -> None:
    line = HeightLine(400)  # the same line, taught by boxes up to 500 px tall (foot rows 250-300)
    rows = np.linspace(250.0, 300.0, MIN_POINTS)
    line.add(rows, _on_line(rows))
    assert line.tallest == 500.0
    boxes = np.array([[100.0, 180.0, 40.0, 100.0],    # foot 280: the line's 460 is under the tallest 500: kept
                      [100.0, 250.0, 40.0, 100.0]])   # foot 350: 600 over both 500 and 0.5 * 800: raised
    assert np.allclose(raise_short(boxes, line, 800.0, 0.8, 0.5), [[100.0, 180.0, 40.0, 100.0],
                                                                [50.0, 0.0, 140.0, 350.0]])  # to the top
    above = np.array([[100.0, -50.0, 40.0, 600.0]])  # foot 550: line 1000, 600 < 800, but the top is out
    assert np.array_equal(raise_short(above, _line(), 1200.0, 0.8, 0.5), above)  # not lowered to 550


def test_the_ratio_and_the_fraction_are_strict() -> None:
    line = _line()  # 1300 px at foot row 700
    at_ratio = np.array([[100.0, 50.0, 40.0, 650.0]])  # 650 is 0.5 of 1300: not under it
    assert np.array_equal(raise_short(at_ratio, line, 1400.0, 0.5, 0.5), at_ratio)
    short = np.array([[100.0, 500.0, 40.0, 200.0]])
    assert np.array_equal(raise_short(short, line, 2600.0, 0.8, 0.5), short)  # 1300 is 0.5 of 2600: not over it
    assert not np.array_equal(raise_short(short, line, 2598.0, 0.8, 0.5), short)


def test_boxes_stay_as_given_without_a_line_or_at_the_limits() -> None:
    boxes = np.array([[100.0, 500.0, 40.0, 200.0]])  # foot 700: the line says 1300
    assert np.array_equal(raise_short(boxes, HeightLine(400), 1400.0, 0.8, 0.5), boxes)
    line = _line()
    assert np.array_equal(raise_short(boxes, line, 1400.0, 0.15, 0.5), boxes)  # 200 is not under 0.15 * 1300
    assert np.array_equal(raise_short(boxes, line, 1400.0, 0.8, 1.0), boxes)   # 1300 is not over 1400
    raised = raise_short(boxes, line, 1400.0, 0.8, 0.0)
    assert np.allclose(raised, [[50.0, 0.0, 140.0, 700.0]])  # 700 (to the top row), width 40 * 3.5
    assert raise_short(np.zeros((0, 4)), line, 1400.0, 0.8, 0.5).shape == (0, 4)


def test_confident_boxes_inside_the_image_teach() -> None:
    boxes = np.array([[0.0, 100.0, 10.0, 100.0], [0.0, 100.0, 10.0, 100.0], [0.0, 197.0, 10.0, 100.0],
                      [0.0, 198.0, 10.0, 100.0], [0.0, 0.0, 10.0, 100.0]])  # feet 200, 200, 297, 298, 100
    scores = np.array([5.0, 4.9, 5.0, 5.0, 5.0])
    assert teaching(boxes, scores, 5.0, 300.0).tolist() == [True, False, True, False, False]  # the last: top 0


def test_a_frame_near_the_camera_is_raised_and_teaches_as_detected() -> None:
    line = HeightLine(2 * MIN_POINTS)
    rows = np.arange(100.0, 100.0 + MIN_POINTS)
    line.add(rows, _on_line(rows, 0.8, -40.0))
    legs_rows = np.linspace(500.0, 540.0, 10)  # the line says 360-392 there: legs of half that are raised
    full = _on_line(legs_rows, 0.8, -40.0)
    legs = np.stack([np.full(10, 100.0), legs_rows - full / 2.0, np.full(10, 20.0), full / 2.0], axis=1)
    for _ in range(REFIT_EVERY):
        out = near_camera(line, legs, np.full(10, 9.0), 5.0, 1000.0, 0.8, 0.3)
        assert np.allclose(out[:, 3], full) and np.allclose(legs[:, 3], full / 2.0)
    # the legs taught as detected (half heights), so the refitted line bends towards them; raised boxes would
    # have taught the line itself (0.8 again)
    assert line.slope < 0.75
    weak = near_camera(HeightLine(400), legs, np.full(10, 1.0), 5.0, 1000.0, 0.8, 0.3)  # no line yet
    assert np.array_equal(weak, legs)
