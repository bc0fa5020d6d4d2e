"""Per-object textures, created on first sight from each object's own seed (so the order in which objects
come into view never changes how any of them looks); textures unused for a while are dropped (and would be
made again, identical, if the object came back), so memory stays flat over long runs."""
from __future__ import annotations

import math

import numpy as np

from stmot_ros.synth import textures as X
from stmot_ros.synth.render import Sprite
from stmot_ros.synth.scene import Mover, Prop

SpriteLevels = list[tuple[np.ndarray, np.ndarray]]


def _sprite_levels(bgr: np.ndarray, alpha: np.ndarray) -> tuple[SpriteLevels, float]:
    levels = list(zip(X.pyramid(bgr), X.pyramid(alpha)))
    return [(b, np.where(a >= 128, 255, 0).astype(np.uint8)) for b, a in levels], float((alpha >= 128).mean())


class TextureBank:
    """Lazy texture cache of one run (``seed`` mixes into every object's seed)."""

    def __init__(self, seed: int) -> None:
        self.seed = seed
        self._peds: dict[int, list[tuple[SpriteLevels, float, SpriteLevels]]] = {}
        self._cars: dict[int, dict[str, list[np.ndarray]]] = {}
        self._props: dict[int, tuple[SpriteLevels, float] | list[np.ndarray]] = {}
        self._used: dict[tuple[int, int], int] = {}
        self._tick = 0

    def __len__(self) -> int:
        return len(self._peds) + len(self._cars) + len(self._props)

    def next_frame(self, max_age: int = 100) -> None:
        """Advance the frame counter; every 50 frames drop the textures not used in the last ``max_age``."""
        self._tick += 1
        if self._tick % 50:
            return
        caches: tuple[dict, dict, dict] = (self._peds, self._cars, self._props)
        for key, last in list(self._used.items()):
            if self._tick - last > max_age:
                del self._used[key]
                caches[key[0]].pop(key[1], None)

    def _touch(self, cache: int, key: int) -> None:
        self._used[cache, key] = self._tick

    def _rng(self, kind: int, style: int) -> np.random.Generator:
        return np.random.default_rng([self.seed, kind, style])

    def pedestrian(self, m: Mover, phase: float, mirror: bool, box: np.ndarray) -> Sprite:
        """The sprite of pedestrian ``m`` at gait ``phase`` (cycles; 0 standing), facing left if ``mirror``."""
        self._touch(0, m.id)
        frames = self._peds.get(m.id)
        if frames is None:
            frames = []
            for bgr, alpha in X.pedestrian_sprites(self._rng(1, m.style)):
                levels, cov = _sprite_levels(bgr, alpha)
                flipped = [(np.ascontiguousarray(b[:, ::-1]), np.ascontiguousarray(a[:, ::-1])) for b, a in levels]
                frames.append((levels, cov, flipped))
            self._peds[m.id] = frames
        k = int(math.floor(phase * X.GAIT_FRAMES)) % X.GAIT_FRAMES
        levels, cov, flipped = frames[k]
        return Sprite(box, flipped if mirror else levels, cov)

    def car(self, m: Mover) -> dict[str, list[np.ndarray]]:
        """Mip levels of each face texture of car ``m``."""
        self._touch(1, m.id)
        faces = self._cars.get(m.id)
        if faces is None:
            tex = X.car_faces(self._rng(2, m.style), m.length, m.width, m.height)
            faces = self._cars[m.id] = {k: X.pyramid(v) for k, v in tex.items()}
        return faces

    def prop_sprite(self, index: int, p: Prop, box: np.ndarray) -> Sprite:
        self._touch(2, index)
        hit = self._props.get(index)
        if hit is None:
            rng = self._rng(3, p.style)
            bgr, alpha = X.tree_sprite(rng) if p.kind == "tree" else X.pole_sprite(rng)
            hit = self._props[index] = _sprite_levels(bgr, alpha)
        levels, cov = hit  # type: ignore[misc]
        return Sprite(box, levels, cov)

    def facade(self, index: int, p: Prop) -> list[np.ndarray]:
        self._touch(2, index)
        hit = self._props.get(index)
        if hit is None:
            hit = self._props[index] = X.pyramid(X.facade_texture(self._rng(4, p.style), p.s1 - p.s0, p.height))
        return hit  # type: ignore[return-value]
