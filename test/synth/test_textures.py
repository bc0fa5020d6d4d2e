"""Procedural textures: mip pyramids, periodic noise, and the sizes and masks of the sprites and faces."""
from __future__ import annotations

import numpy as np

from stmot_ros.synth import textures as X


def test_pyramid_halves_by_area_averaging_down_to_the_minimum_size() -> None:
    img = np.zeros((32, 64, 3), np.uint8)
    img[:, ::2] = 200                                   # columns alternate 200, 0: level 1 averages them
    levels = X.pyramid(img, min_size=4)
    assert [lv.shape[:2] for lv in levels] == [(32, 64), (16, 32), (8, 16), (4, 8)]
    assert (levels[1] == 100).all() and (levels[3] == 100).all()


def test_periodic_noise_is_normalised_and_wraps() -> None:
    n = X.periodic_noise(np.random.default_rng(0), 64, 96)
    assert n.shape == (64, 96) and n.dtype == np.float32
    assert abs(float(n.mean())) < 1e-5 and abs(float(n.std()) - 1.0) < 1e-4
    inner = np.abs(np.diff(n, axis=1)).mean()
    seam = np.abs(n[:, 0] - n[:, -1]).mean()          # across the wrap: as smooth as inside the tile
    assert seam < 2 * inner


def test_pedestrian_sprites_are_a_walk_cycle_with_binary_masks() -> None:
    sprites = X.pedestrian_sprites(np.random.default_rng(5))
    assert len(sprites) == X.GAIT_FRAMES
    for bgr, alpha in sprites:
        assert bgr.shape == (X.PED_SPRITE[1], X.PED_SPRITE[0], 3) and alpha.shape == bgr.shape[:2]
        assert set(np.unique(alpha).tolist()) == {0, 255}
    assert not np.array_equal(sprites[1][1], sprites[4][1])       # the legs move
    again = X.pedestrian_sprites(np.random.default_rng(5))
    assert all(np.array_equal(a[0], b[0]) for a, b in zip(sprites, again))


def test_car_faces_have_the_car_size_at_40_px_per_m_and_mirrored_sides() -> None:
    faces = X.car_faces(np.random.default_rng(1), 4.0, 1.8, 1.5)
    assert faces["left"].shape == (60, 160, 3)              # height x length
    assert faces["rear"].shape == faces["front"].shape == (60, 72, 3)
    assert faces["top"].shape == (160, 72, 3)               # length x width
    assert np.array_equal(faces["right"], faces["left"][:, ::-1])


def test_ground_and_sky() -> None:
    ground = X.ground_texture(np.random.default_rng(0))
    assert ground.shape == (X.GROUND_SIZE, X.GROUND_SIZE) and ground.dtype == np.uint8
    assert 110 < float(ground.mean()) < 146
    sky = X.sky_panorama(np.random.default_rng(0), 400, 40)
    assert sky.shape == (40, 400, 3)
    top, horizon = sky[0].astype(float).mean(axis=0), sky[-1].astype(float).mean(axis=0)
    assert top[0] - top[2] > horizon[0] - horizon[2]         # bluer (B - R) at the top than at the horizon
