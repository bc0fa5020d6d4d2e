"""Per-object textures: made from each object's own seed on first sight, cached, dropped when unused."""
from __future__ import annotations

import numpy as np

from stmot_ros.synth.appearance import TextureBank
from stmot_ros.synth.scene import CAR, PEDESTRIAN, Mover, Prop


def _mover(ident: int, kind: str, style: int) -> Mover:
    one = np.array([0.0])
    return Mover(ident, kind, 4.0, 1.8, 1.5, one, one, one, False, style)


BOX = np.array([10.0, 10.0, 30.0, 60.0])


def test_a_look_depends_on_the_object_not_on_the_order_of_first_sight() -> None:
    a, b = _mover(1, PEDESTRIAN, 11), _mover(2, PEDESTRIAN, 22)
    first, second = TextureBank(0), TextureBank(0)
    first.pedestrian(a, 0.0, False, BOX)
    seen_late = first.pedestrian(b, 0.0, False, BOX)
    seen_first = second.pedestrian(b, 0.0, False, BOX)
    assert np.array_equal(seen_late.levels[0][0], seen_first.levels[0][0])
    other = TextureBank(1).pedestrian(b, 0.0, False, BOX)       # the run's seed mixes in
    assert not np.array_equal(other.levels[0][0], seen_first.levels[0][0])


def test_mirror_flips_the_sprite_and_the_gait_phase_picks_the_frame() -> None:
    bank = TextureBank(0)
    m = _mover(1, PEDESTRIAN, 3)
    plain, mirrored = bank.pedestrian(m, 0.0, False, BOX), bank.pedestrian(m, 0.0, True, BOX)
    np.testing.assert_array_equal(mirrored.levels[0][0], plain.levels[0][0][:, ::-1])
    assert plain.coverage == mirrored.coverage and 0.0 < plain.coverage < 1.0
    assert np.array_equal(bank.pedestrian(m, 1.0, False, BOX).levels[0][1], plain.levels[0][1])  # a full cycle


def test_unused_textures_are_dropped_and_made_again_identical() -> None:
    bank = TextureBank(0)
    car = _mover(5, CAR, 9)
    faces = bank.car(car)
    tree = Prop("tree", 3.0, 3.0, -4.3, 6.0, 3.0, 17)
    bank.prop_sprite(0, tree, BOX)
    assert len(bank) == 2
    for _ in range(99):
        bank.next_frame()
    bank.car(car)                      # frame 99: the car is used again, the tree not since frame 0
    for _ in range(51):                # the sweep at frame 150 drops what is unused for more than 100 frames
        bank.next_frame()
    assert len(bank) == 1
    for _ in range(50):                # frame 200: the car's last use is 101 frames back
        bank.next_frame()
    assert len(bank) == 0
    assert np.array_equal(bank.car(car)["left"][0], faces["left"][0])
