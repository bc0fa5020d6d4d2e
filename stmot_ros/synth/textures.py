"""Procedural textures (BGR uint8) with distinct, textured appearances, drawn from a seeded generator.

* pedestrians: per-person palette (skin, hair, shirt, trousers, shoes), stripes on some shirts, pixel noise,
  and a walk cycle of :data:`GAIT_FRAMES` sprites (legs and arms swing) with an alpha mask;
* cars: body colour, windows, wheels, lights and plate on box-face textures at 40 px/m;
* trees, lamp posts (sprites with alpha), building facades (windows, some lit; 10 px/m);
* the ground (periodic grey noise, modulated by the road-zone colours) and a sky panorama with clouds.

Mip pyramids (:func:`pyramid`) let the renderer pick a texture close to the on-screen size.
"""
from __future__ import annotations

import colorsys
import math

import cv2
import numpy as np

GAIT_FRAMES = 6
PED_SPRITE = (40, 116)   # w, h px
CAR_PX_PER_M = 40.0
FACADE_PX_PER_M = 10.0
GROUND_TEXEL = 0.04      # m per texel of the ground texture
GROUND_SIZE = 1024

_SKIN = [(60, 90, 140), (80, 120, 175), (110, 150, 205), (140, 180, 225), (40, 60, 95)]
_HAIR = [(20, 20, 25), (30, 45, 80), (60, 90, 130), (150, 170, 190), (200, 200, 205), (20, 30, 60)]
_CAR = [(235, 235, 235), (25, 25, 28), (170, 172, 175), (40, 40, 190), (150, 70, 30), (50, 90, 40),
        (40, 190, 230), (110, 110, 115), (20, 50, 110), (150, 40, 120)]
_WALL = [(170, 200, 225), (80, 90, 150), (200, 200, 200), (120, 140, 160), (150, 170, 190), (90, 110, 120)]


def _bgr(h: float, s: float, v: float) -> tuple[int, int, int]:
    r, g, b = colorsys.hsv_to_rgb(h % 1.0, s, v)
    return int(b * 255), int(g * 255), int(r * 255)


def _noisy(img: np.ndarray, rng: np.random.Generator, amp: float) -> np.ndarray:
    n = rng.normal(0.0, amp, img.shape[:2])[..., None]
    return np.clip(img.astype(np.float32) + n, 0, 255).astype(np.uint8)


def periodic_noise(rng: np.random.Generator, h: int, w: int, beta: float = 2.0) -> np.ndarray:
    """(h, w) float32 noise with a 1/f^beta power spectrum, periodic in both axes, zero mean, unit std."""
    fy = np.fft.fftfreq(h)[:, None]
    fx = np.fft.rfftfreq(w)[None, :]
    f = np.hypot(fx, fy)
    f[0, 0] = 1.0
    spec = (rng.normal(size=f.shape) + 1j * rng.normal(size=f.shape)) / f ** (beta / 2)
    spec[0, 0] = 0.0
    n = np.fft.irfft2(spec, s=(h, w))
    return ((n - n.mean()) / (n.std() + 1e-12)).astype(np.float32)


def pyramid(img: np.ndarray, min_size: int = 4) -> list[np.ndarray]:
    """[img, img/2, img/4, ...] by area averaging, down to ``min_size`` px on the short side."""
    levels = [img]
    while min(levels[-1].shape[:2]) >= 2 * min_size:
        h, w = levels[-1].shape[:2]
        levels.append(cv2.resize(levels[-1], (w // 2, h // 2), interpolation=cv2.INTER_AREA))
    return levels


def pedestrian_sprites(rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """Walk cycle: GAIT_FRAMES (bgr, alpha) sprites of PED_SPRITE size (alpha 0/255), one person."""
    skin = _SKIN[int(rng.integers(len(_SKIN)))]
    hair = _HAIR[int(rng.integers(len(_HAIR)))]
    shirt = _bgr(rng.random(), rng.uniform(0.35, 0.95), rng.uniform(0.35, 0.95))
    stripe = _bgr(rng.random(), rng.uniform(0.2, 0.9), rng.uniform(0.2, 1.0)) if rng.random() < 0.5 else None
    trousers = [(110, 60, 30), (30, 30, 30), (120, 150, 170), (90, 90, 95), (60, 40, 20)][int(rng.integers(5))]
    if rng.random() < 0.3:
        trousers = _bgr(rng.random(), rng.uniform(0.3, 0.8), rng.uniform(0.2, 0.7))
    shoes = (20, 20, 20) if rng.random() < 0.6 else (230, 230, 230)
    bag = _bgr(rng.random(), 0.6, 0.5) if rng.random() < 0.3 else None
    period = int(rng.integers(6, 14))
    w, h = PED_SPRITE[0] * 2, PED_SPRITE[1] * 2
    noise_seed = int(rng.integers(2**31))
    frames = []
    for k in range(GAIT_FRAMES):
        swing = math.sin(2 * math.pi * k / GAIT_FRAMES)
        img = np.zeros((h, w, 3), np.uint8)
        mask = np.zeros((h, w), np.uint8)

        def poly(pts: list[tuple[float, float]], colour: tuple[int, int, int]) -> None:
            p = np.round(np.array(pts) * [w, h] * 16).astype(np.int32)
            cv2.fillConvexPoly(img, p, colour, cv2.LINE_8, 4)
            cv2.fillConvexPoly(mask, p, 255, cv2.LINE_8, 4)

        def limb(x0: float, y0: float, length: float, angle: float, thick: float, colour: tuple[int, int, int],
                 foot: tuple[int, int, int] | None = None) -> None:
            dx, dy = math.sin(angle) * length * h / w, math.cos(angle) * length
            ox, oy = thick / 2 * math.cos(angle), -thick / 2 * math.sin(angle) * w / h
            poly([(x0 - ox, y0 - oy), (x0 + ox, y0 + oy), (x0 + dx + ox, y0 + dy + oy), (x0 + dx - ox, y0 + dy - oy)],
                 colour)
            if foot is not None:
                poly([(x0 + dx - 0.1, y0 + dy - 0.02), (x0 + dx + 0.14, y0 + dy - 0.02),
                      (x0 + dx + 0.14, y0 + dy + 0.02), (x0 + dx - 0.1, y0 + dy + 0.02)], foot)

        limb(0.41, 0.52, 0.44, 0.38 * swing, 0.2, trousers, shoes)
        limb(0.59, 0.52, 0.44, -0.38 * swing, 0.2, trousers, shoes)
        poly([(0.2, 0.17), (0.8, 0.17), (0.72, 0.55), (0.28, 0.55)], shirt)
        if stripe is not None:
            for y in np.arange(0.22, 0.52, 0.06):
                poly([(0.24, y), (0.76, y), (0.75, y + 0.025), (0.25, y + 0.025)], stripe)
        limb(0.24, 0.18, 0.34, -0.3 * swing, 0.13, shirt, None)
        limb(0.76, 0.18, 0.34, -0.3 * swing, 0.13, shirt, None)
        if bag is not None:
            poly([(0.72, 0.35), (0.9, 0.35), (0.9, 0.5), (0.72, 0.5)], bag)
        cv2.ellipse(img, (w // 2, int(0.075 * h)), (int(0.2 * w), int(0.065 * h)), 0, 0, 360, skin, -1)
        cv2.ellipse(mask, (w // 2, int(0.075 * h)), (int(0.2 * w), int(0.065 * h)), 0, 0, 360, 255, -1)
        cv2.ellipse(img, (w // 2, int(0.05 * h)), (int(0.21 * w), int(0.045 * h)), 0, 180, 360, hair, -1)
        frames.append((img, mask))
    out = []
    nrng = np.random.default_rng(noise_seed)
    grain = nrng.normal(0.0, 14.0, (h, w, 1)).astype(np.float32)
    bands = (np.sin(np.arange(h) * 2 * math.pi / period)[:, None, None] * 8.0).astype(np.float32)
    for img, mask in frames:
        tex = np.clip(img.astype(np.float32) + grain + bands, 0, 255).astype(np.uint8)
        small = cv2.resize(tex, PED_SPRITE, interpolation=cv2.INTER_AREA)
        alpha = cv2.resize(mask, PED_SPRITE, interpolation=cv2.INTER_AREA)
        out.append((small, np.where(alpha >= 128, 255, 0).astype(np.uint8)))
    return out


def car_faces(rng: np.random.Generator, length: float, width: float, height: float) -> dict[str, np.ndarray]:
    """Face textures of a box car: ``left``/``right`` (length x height), ``front``/``rear`` (width x height),
    ``top`` (width x length, row 0 at the front), at CAR_PX_PER_M."""
    body = _CAR[int(rng.integers(len(_CAR)))]
    if rng.random() < 0.3:
        body = _bgr(rng.random(), rng.uniform(0.3, 0.9), rng.uniform(0.3, 0.9))
    glass = (70 + int(rng.integers(30)), 55, 40)
    px = CAR_PX_PER_M
    L, W, H = max(8, round(length * px)), max(8, round(width * px)), max(8, round(height * px))

    def base(w: int, h: int) -> np.ndarray:
        img = np.empty((h, w, 3), np.float32)
        shade = np.linspace(1.1, 0.75, h)[:, None, None]
        img[:] = np.array(body, np.float32) * shade
        return np.clip(img, 0, 255).astype(np.uint8)

    def rect(img: np.ndarray, x0: float, y0: float, x1: float, y1: float, colour: tuple[int, int, int]) -> None:
        h, w = img.shape[:2]
        cv2.rectangle(img, (int(x0 * w), int((1 - y1) * h)), (int(x1 * w) - 1, int((1 - y0) * h) - 1), colour, -1)

    side = base(L, H)
    win = np.array([[0.2, 0.58], [0.3, 0.9], [0.72, 0.9], [0.86, 0.58]]) * [L, H]
    win[:, 1] = H - win[:, 1]
    cv2.fillConvexPoly(side, np.round(win).astype(np.int32), glass)
    cv2.line(side, (int(0.52 * L), int(0.1 * H)), (int(0.52 * L), int(0.9 * H)), (30, 30, 30), max(1, L // 120))
    for cx in (0.18, 0.82):
        c = (int(cx * L), int(0.8 * H))
        cv2.circle(side, c, int(0.21 * H), (20, 20, 20), -1)
        cv2.circle(side, c, int(0.09 * H), (150, 150, 150), -1)
    rect(side, 0.0, 0.0, 1.0, 0.05, (25, 25, 25))
    rear = base(W, H)
    rect(rear, 0.12, 0.58, 0.88, 0.9, glass)
    rect(rear, 0.03, 0.45, 0.2, 0.6, (30, 30, 200))
    rect(rear, 0.8, 0.45, 0.97, 0.6, (30, 30, 200))
    rect(rear, 0.38, 0.22, 0.62, 0.36, (230, 235, 235))
    rect(rear, 0.0, 0.0, 1.0, 0.15, (35, 35, 35))
    front = base(W, H)
    rect(front, 0.1, 0.58, 0.9, 0.92, glass)
    rect(front, 0.04, 0.45, 0.22, 0.56, (200, 240, 250))
    rect(front, 0.78, 0.45, 0.96, 0.56, (200, 240, 250))
    rect(front, 0.3, 0.3, 0.7, 0.45, (40, 40, 40))
    rect(front, 0.38, 0.16, 0.62, 0.27, (230, 235, 235))
    rect(front, 0.0, 0.0, 1.0, 0.12, (35, 35, 35))
    top = np.clip(np.full((L, W, 3), body, np.float32) * 0.85, 0, 255).astype(np.uint8)
    rect(top, 0.15, 0.3, 0.85, 0.7, glass)
    amp = 9.0
    faces = {"left": _noisy(side, rng, amp), "rear": _noisy(rear, rng, amp), "front": _noisy(front, rng, amp),
             "top": _noisy(top, rng, amp)}
    faces["right"] = np.ascontiguousarray(faces["left"][:, ::-1])
    return faces


def tree_sprite(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A street tree (bgr, alpha), 64 x 128 px: trunk and a noisy crown of overlapping discs."""
    w, h = 64, 128
    img = np.zeros((h, w, 3), np.uint8)
    mask = np.zeros((h, w), np.uint8)
    trunk = (30, 50 + int(rng.integers(30)), 80 + int(rng.integers(30)))
    cv2.rectangle(img, (w // 2 - 3, h // 2), (w // 2 + 3, h - 1), trunk, -1)
    cv2.rectangle(mask, (w // 2 - 3, h // 2), (w // 2 + 3, h - 1), 255, -1)
    green = _bgr(rng.uniform(0.22, 0.38), rng.uniform(0.4, 0.8), rng.uniform(0.25, 0.55))
    for _ in range(14):
        c = (int(rng.uniform(0.2, 0.8) * w), int(rng.uniform(0.12, 0.5) * h))
        r = int(rng.uniform(0.12, 0.25) * w)
        shade = rng.uniform(0.7, 1.2)
        col = tuple(int(min(255, v * shade)) for v in green)
        cv2.circle(img, c, r, col, -1)
        cv2.circle(mask, c, r, 255, -1)
    return _noisy(img, rng, 18.0), mask


def pole_sprite(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A lamp post or sign post (bgr, alpha), 8 x 160 px."""
    w, h = 8, 160
    grey = int(rng.integers(60, 140))
    img = np.full((h, w, 3), grey, np.uint8)
    mask = np.zeros((h, w), np.uint8)
    mask[:, 2:6] = 255
    if rng.random() < 0.4:  # a sign plate
        col = [(40, 40, 200), (180, 90, 20), (30, 180, 230)][int(rng.integers(3))]
        img[int(0.25 * h):int(0.35 * h)] = col
        mask[int(0.25 * h):int(0.35 * h)] = 255
    else:
        img[:6] = (200, 230, 240)
        mask[:6] = 255
    return _noisy(img, rng, 8.0), mask


def facade_texture(rng: np.random.Generator, length: float, height: float) -> np.ndarray:
    """A building front (bgr) of ``length`` x ``height`` m at FACADE_PX_PER_M: wall, floors of windows."""
    px = FACADE_PX_PER_M
    w, h = max(4, round(length * px)), max(4, round(height * px))
    wall = _WALL[int(rng.integers(len(_WALL)))]
    img = np.empty((h, w, 3), np.float32)
    img[:] = np.array(wall, np.float32) * rng.uniform(0.8, 1.1)
    img += periodic_noise(rng, h, w, 1.5)[..., None] * 10.0
    img = np.clip(img, 0, 255).astype(np.uint8)
    floor = rng.uniform(2.8, 3.4) * px
    spacing = rng.uniform(2.2, 3.5) * px
    ww, wh = rng.uniform(0.9, 1.4) * px, rng.uniform(1.2, 1.6) * px
    frame = tuple(int(v * 0.6) for v in wall)
    y = h - floor
    while y > 0.6 * px:
        x = rng.uniform(0.3, 1.0) * spacing
        while x + ww < w:
            lit = rng.random() < 0.15
            col = (120, 200, 235) if lit else (int(rng.integers(50, 90)), int(rng.integers(40, 70)), 35)
            p0 = (int(x), int(y + 0.4 * px))
            p1 = (int(x + ww), int(y + 0.4 * px + wh))
            cv2.rectangle(img, p0, p1, col, -1)
            cv2.rectangle(img, p0, p1, frame, 1)
            x += spacing
        y -= floor
    cv2.rectangle(img, (0, 0), (w - 1, h - 1), frame, 1)
    return _noisy(img, rng, 6.0)


def ground_texture(rng: np.random.Generator) -> np.ndarray:
    """(GROUND_SIZE, GROUND_SIZE) uint8 grey noise around 128 (periodic: the tile wraps seamlessly)."""
    n = 0.7 * periodic_noise(rng, GROUND_SIZE, GROUND_SIZE, 1.6) + 0.5 * rng.normal(size=(GROUND_SIZE, GROUND_SIZE))
    return np.clip(128.0 + 26.0 * n, 0, 255).astype(np.uint8)


def sky_panorama(rng: np.random.Generator, width: int, height: int) -> np.ndarray:
    """(height, width) BGR sky covering 360 deg of azimuth across ``width`` columns (wraps): a gradient from
    deep blue at the top to pale haze at the horizon (last row), with soft clouds (drawn at a quarter of the
    resolution and enlarged)."""
    height = max(1, height)
    h4, w4 = max(4, height // 4), max(8, width // 4)
    top = np.array([200.0, 130.0, 70.0], np.float32)
    hazy = np.array([225.0, 215.0, 200.0], np.float32)
    a = (np.linspace(0.0, 1.0, h4, dtype=np.float32)[:, None, None] ** 1.5)
    img = top * (1 - a) + hazy * a
    clouds = cv2.resize(periodic_noise(rng, max(4, h4 // 2), max(8, w4 // 2), 2.6), (w4, h4),
                        interpolation=cv2.INTER_LINEAR)
    cover = np.clip((clouds - 0.3) * 0.8, 0.0, 0.85)[..., None]
    img = img * (1 - cover) + np.float32(245.0) * cover
    small = np.clip(img, 0, 255).astype(np.uint8)
    return cv2.resize(small, (width, height), interpolation=cv2.INTER_LINEAR)
