"""The renderer's label image: objects painted far to near, each where its pixel centres lie."""
from __future__ import annotations

import numpy as np

from stmot_ros.core.calibration import CameraModel
from stmot_ros.synth.projection import Face
from stmot_ros.synth.render import PROP_LABEL, Drawable, Renderer, Sprite

CAM = CameraModel.from_fov(64, 48, 90.0, 1.5, 0.0)
NO_ROAD = (np.zeros(0, np.int64), np.zeros((0, 5, 2)))


def _sprite(box: tuple[float, float, float, float], alpha: np.ndarray | None = None) -> Sprite:
    a = np.full((8, 4), 255, np.uint8) if alpha is None else alpha
    return Sprite(np.array(box), [(np.full((*a.shape, 3), 90, np.uint8), a)], float((a >= 128).mean()))


def _labelled(labels: np.ndarray, label: int) -> tuple[int, int, int, int]:
    """(first row, last row + 1, first column, last column + 1) of the pixels carrying ``label``."""
    rows, cols = np.nonzero(labels == label)
    return int(rows.min()), int(rows.max()) + 1, int(cols.min()), int(cols.max()) + 1


def test_a_sprite_labels_the_pixels_whose_centres_lie_in_its_box() -> None:
    """Box (10, 10)-(20, 30) in continuous coordinates: pixel centres 10.5..19.5 and 10.5..29.5 are inside.
    The opaque sprite fills them (its bilinear mask may lose the four corner pixels) and nothing else."""
    r = Renderer(CAM, None, None, draw_images=False)
    img, labels = r.render((0.0, 0.0, 0.0), NO_ROAD, [Drawable(7, 10.0, sprite=_sprite((10.0, 10.0, 20.0, 30.0)))])
    assert img is None and labels.dtype == np.uint16 and labels.shape == (48, 64)
    assert _labelled(labels, 7) == (10, 30, 10, 20)
    assert (labels[10:30, 10:20] == 7).sum() >= 20 * 10 - 4 and (labels != 0).sum() == (labels == 7).sum()
    # a box from 9.6 to 20.4: the same pixel centres are inside (9.5 and 20.5 are not)
    _, labels = r.render((0.0, 0.0, 0.0), NO_ROAD, [Drawable(7, 10.0, sprite=_sprite((9.6, 9.6, 20.4, 30.4)))])
    assert _labelled(labels, 7) == (10, 30, 10, 20) and (labels[10:30, 10:20] == 7).all()


def test_nearer_objects_cover_farther_ones_whatever_the_list_order() -> None:
    r = Renderer(CAM, None, None, draw_images=False)
    near = Drawable(1, 5.0, sprite=_sprite((10.0, 10.0, 30.0, 30.0)))
    far = Drawable(PROP_LABEL, 50.0, sprite=_sprite((20.0, 0.0, 40.0, 20.0)))
    for order in ([near, far], [far, near]):
        _, labels = r.render((0.0, 0.0, 0.0), NO_ROAD, order)
        assert labels[15, 25] == 1 and labels[5, 35] == PROP_LABEL and labels[25, 5] == 0


def test_transparent_sprite_pixels_leave_what_is_behind_and_area_counts_the_coverage() -> None:
    alpha = np.zeros((8, 4), np.uint8)
    alpha[4:] = 255                                       # only the lower half is opaque
    d = Drawable(3, 5.0, sprite=_sprite((0.0, 0.0, 10.0, 20.0), alpha))
    assert d.area() == 10 * 20 * 0.5
    _, labels = Renderer(CAM, None, None, draw_images=False).render((0.0, 0.0, 0.0), NO_ROAD, [d])
    assert (labels[11:19, 1:9] == 3).all() and (labels[0:9, :] == 0).all()


def test_a_face_labels_its_polygon_and_its_area_is_the_polygon_area() -> None:
    outline = np.array([[30.0, 20.0], [50.0, 20.0], [50.0, 40.0], [30.0, 40.0]])
    zero = np.zeros(3)
    d = Drawable(9, 5.0, faces=[(Face("front", outline, zero, zero, zero), None, (8, 8))])
    assert d.area() == 400.0
    _, labels = Renderer(CAM, None, None, draw_images=False).render((0.0, 0.0, 0.0), NO_ROAD, [d])
    assert (labels[21:39, 31:49] == 9).all()
    assert labels[10, 40] == 0 and labels[30, 20] == 0 and labels[45, 40] == 0
