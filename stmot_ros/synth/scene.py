"""Scene layout: the road, the ego trajectory, moving objects (pedestrians, cars) and static props.

Every mover follows waypoints ``(time, s, lateral)`` in road coordinates (:mod:`stmot_ros.synth.road`),
interpolated linearly and held before the first / after the last waypoint. Kinds of movers:

* a lead car in the ego lane 15-40 m ahead (with probability ``lead_car``), oncoming cars in the other lane,
  parked cars in both parking lanes;
* pedestrians walking along the sidewalks in both directions (passing each other), standing, and groups
  crossing the road (walking up the sidewalk, crossing, walking on).

Objects are accepted one by one and rejected when their footprint (a rectangle in road coordinates, with a
margin) would ever overlap one already accepted, the ego vehicle included, over the run: nobody is run over,
nobody walks through a parked car or a tree. Props: street trees and lamp posts at the kerb side of the
sidewalks, building facades at their outer edge. Everything is drawn from one ``numpy`` generator, so a seed
gives one layout.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stmot_ros.synth import road as R
from stmot_ros.synth.options import SynthOptions
from stmot_ros.synth.road import Road, build_road
from stmot_ros.synth.trajectory import EgoTrajectory, SpeedProfile

PEDESTRIAN = "pedestrian"
CAR = "car"


@dataclass(frozen=True, eq=False)
class Mover:
    """A ground-truth object. ``length`` along its heading, ``width``, ``height`` in m; waypoints ``times``
    (s since frame 1, increasing), ``s`` and ``lateral`` (m); ``reverse``: a car facing decreasing s;
    ``style``: appearance seed; ``t_on``..``t_off``: when it is within reach of the camera."""

    id: int
    kind: str
    length: float
    width: float
    height: float
    times: np.ndarray
    s: np.ndarray
    lateral: np.ndarray
    reverse: bool
    style: int
    t_on: float = -math.inf   # active window (s): outside it the object is farther than 250 m from the ego
    t_off: float = math.inf

    def road_coords(self, t: float) -> tuple[float, float, float, float]:
        """(s, lateral, ds/dt, dlateral/dt) at ``t``."""
        tt, ss, ll = self.times, self.s, self.lateral
        s, lat = float(np.interp(t, tt, ss)), float(np.interp(t, tt, ll))
        if len(tt) < 2 or t <= tt[0] or t >= tt[-1]:
            return s, lat, 0.0, 0.0
        i = int(np.searchsorted(tt, t, side="right")) - 1
        dt = tt[i + 1] - tt[i]
        return s, lat, (ss[i + 1] - ss[i]) / dt, (ll[i + 1] - ll[i]) / dt

    def walked(self, t: float) -> float:
        """Path length (m, road coordinates) covered since the first waypoint: the gait phase."""
        d = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(self.s), np.diff(self.lateral)))])
        return float(np.interp(t, self.times, d))


@dataclass(frozen=True)
class Prop:
    """Static scenery: ``kind`` tree | pole | facade, spanning s0..s1 (m) at ``lateral`` (m), ``height`` and
    ``width`` (m, billboards), ``style`` seed."""

    kind: str
    s0: float
    s1: float
    lateral: float
    height: float
    width: float
    style: int


@dataclass(frozen=True, eq=False)
class Scene:
    """The whole layout: ``t_end`` is the stamp of the last frame (s since frame 1)."""

    road: Road
    ego: EgoTrajectory
    movers: tuple[Mover, ...]
    props: tuple[Prop, ...]
    t_end: float
    yaw0: float


class _Occupancy:
    """Footprints of accepted objects on a time grid, each kept only over its *active window* (the times at
    which it is within ``ACTIVE`` m of the ego along the road: farther, nothing is drawn, so nothing needs
    checking). :meth:`claim` accepts a candidate that never overlaps an accepted one."""

    ACTIVE = 250.0

    def __init__(self, times: np.ndarray, ego_s: np.ndarray) -> None:
        self.t, self.ego_s = times, ego_s
        self.tracks: list[tuple[np.ndarray, np.ndarray]] = []
        self.meta = np.zeros((0, 6))  # i0, i1, s_min, s_max, half_s, half_lat

    def claim(self, times: np.ndarray, s: np.ndarray, lat: np.ndarray,
              half: tuple[float, float]) -> tuple[float, float] | None:
        """The active window (t_on, t_off) s of the candidate if it is free (and record it), else None."""
        cs, cl = np.interp(self.t, times, s), np.interp(self.t, times, lat)
        act = np.flatnonzero(np.abs(cs - self.ego_s) < self.ACTIVE)
        if not len(act):
            return None  # never near the ego
        i0, i1 = int(act[0]), int(act[-1]) + 1
        cs, cl = cs[i0:i1], cl[i0:i1]
        lo, hi = float(cs.min()), float(cs.max())
        m = self.meta
        near = np.flatnonzero((m[:, 0] < i1) & (m[:, 1] > i0) & (m[:, 2] - m[:, 4] < hi + half[0])
                              & (m[:, 3] + m[:, 4] > lo - half[0]))
        for j in near.tolist():
            a, b = max(i0, int(m[j, 0])), min(i1, int(m[j, 1]))
            ts, tl = self.tracks[j]
            o0 = int(m[j, 0])
            ds = np.abs(ts[a - o0:b - o0] - cs[a - i0:b - i0])
            dl = np.abs(tl[a - o0:b - o0] - cl[a - i0:b - i0])
            if ((ds < m[j, 4] + half[0]) & (dl < m[j, 5] + half[1])).any():
                return None
        self.tracks.append((cs, cl))
        self.meta = np.vstack([self.meta, [i0, i1, lo, hi, half[0], half[1]]])
        step = float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.1
        return float(self.t[i0]) - step, float(self.t[i1 - 1]) + step


def _choose_yaw0(ego: EgoTrajectory, t_end: float, fps: float) -> float:
    """Heading at frame 1 such that the heading passes +-pi at the frame of fastest turning in the middle
    80 % of the run (so every run exercises the yaw wrap-around)."""
    n = max(1, round(t_end * fps) + 1)
    t = np.arange(n) / fps
    mid = t[(t >= 0.1 * t_end) & (t <= 0.9 * t_end)] if n > 2 else t
    _, rate = ego.twist(mid)
    tc = float(mid[int(np.argmax(np.abs(rate)))])
    return math.pi - float(ego.road.centre(ego.s(tc))[2])


def _pedestrian_size(rng: np.random.Generator) -> tuple[float, float, float]:
    h = float(rng.uniform(1.1, 1.4)) if rng.random() < 0.1 else float(rng.uniform(1.55, 1.95))
    return 0.4, 0.6 * h / 1.75 * float(rng.uniform(0.9, 1.1)), h


def _car_size(rng: np.random.Generator) -> tuple[float, float, float]:
    if rng.random() < 0.15:  # van
        return float(rng.uniform(4.9, 5.5)), float(rng.uniform(1.9, 2.05)), float(rng.uniform(1.9, 2.3))
    return float(rng.uniform(3.8, 4.8)), float(rng.uniform(1.7, 1.9)), float(rng.uniform(1.4, 1.65))


def build_scene(o: SynthOptions, rng: np.random.Generator) -> Scene:
    """The layout for options ``o`` drawn from ``rng``."""
    t_end = (o.frames - 1) / o.fps
    profile = SpeedProfile.random(rng, o.speed_min, o.speed_max)
    kappa_max = math.radians(o.max_yaw_rate_deg) / profile.v_max
    s_min = float(profile.distance(-3.0)) - 60.0
    s_max = float(profile.distance(t_end + 3.0)) + 300.0
    road = build_road(rng, s_min, s_max, kappa_max, (o.straight_min, o.straight_max),
                      (o.curve_min_deg, o.curve_max_deg))
    ego = EgoTrajectory(road, profile)
    yaw0 = math.radians(o.yaw0_deg) if o.yaw0_deg is not None else _choose_yaw0(ego, t_end, o.fps)
    road = road.rotated(yaw0)
    ego = EgoTrajectory(road, profile)

    t0, t1 = -5.0, t_end + 5.0
    occ_t = np.arange(-1.0, t_end + 1.0 + 1e-9, 0.1)
    occ = _Occupancy(occ_t, ego.s(occ_t))
    grid = np.arange(t0, t1 + 1e-9, 0.05)
    occ.claim(grid, ego.s(grid), np.zeros_like(grid), (2.3 + 1.5, 0.95 + 0.4))
    s_lo, s_hi = float(ego.s(0.0)) - 20.0, float(ego.s(t_end)) + 160.0
    length = s_hi - s_lo
    movers: list[Mover] = []
    props: list[Prop] = []

    def accept(kind: str, size: tuple[float, float, float], times: np.ndarray, s: np.ndarray, lat: np.ndarray,
               reverse: bool = False, margin: float = 0.3) -> bool:
        ln, wd, _ = size
        half = (ln / 2 + margin, wd / 2 + margin) if kind == CAR else (0.3, 0.3)
        window = occ.claim(times, s, lat, half)
        if window is None:
            return False
        movers.append(Mover(len(movers) + 1, kind, *size, times, s, lat, reverse, int(rng.integers(2**31)),
                            *window))
        return True

    # lead car: a gap of 18-40 m (plus the options' offset and swing) that breathes slowly
    if rng.random() < o.lead_car:
        g0, ga = float(rng.uniform(24.0, 32.0)), float(rng.uniform(3.0, 8.0))
        g0, ga = g0 + o.lead_gap_offset, ga + o.lead_gap_swing  # added after the draws: no other draw moves
        w, p = 2 * math.pi / float(rng.uniform(10.0, 30.0)), float(rng.uniform(0, 2 * math.pi))
        accept(CAR, _car_size(rng), grid, ego.s(grid) + g0 + ga * np.sin(w * grid + p), np.zeros_like(grid))
    # oncoming cars: meet the ego at uniform times
    for _ in range(int(rng.poisson(o.oncoming_cars / 60.0 * (t_end + 12.0)))):
        tm, v = float(rng.uniform(-2.0, t_end + 10.0)), float(rng.uniform(8.0, 14.0))
        sm = float(ego.s(tm))
        times = np.array([t0, t1])
        accept(CAR, _car_size(rng), times, sm + v * (tm - times), np.full(2, R.OTHER_LANE + rng.uniform(-0.2, 0.2)),
               reverse=True, margin=1.0)
    # parked cars
    for _ in range(int(rng.poisson(o.parked_cars / 100.0 * length))):
        side = int(rng.integers(2))
        s = float(rng.uniform(s_lo, s_hi))
        accept(CAR, _car_size(rng), np.array([0.0]), np.array([s]),
               np.array([R.PARKING[side] + rng.uniform(-0.1, 0.1)]), reverse=side == 1, margin=0.4)
    # street trees and lamp posts (occupy the sidewalk), facades
    for side in (0, 1):
        s = s_lo - 30.0
        while o.trees > 0 and s < s_hi + 40.0:
            s += float(rng.uniform(0.5, 1.5)) * 100.0 / o.trees
            tree = rng.random() < 0.7
            h, w = (float(rng.uniform(4.0, 8.0)), float(rng.uniform(2.0, 4.0))) if tree else \
                (float(rng.uniform(5.0, 7.0)), 0.25)
            props.append(Prop("tree" if tree else "pole", s, s, R.TREE_LINES[side], h, w, int(rng.integers(2**31))))
            half = 0.25 if tree else 0.15
            occ.claim(np.array([0.0]), np.array([s]), np.array([R.TREE_LINES[side]]), (half, half))
        s = s_lo - 60.0
        while s < s_hi + 60.0:
            block = float(rng.uniform(8.0, 30.0))
            if rng.random() < o.buildings:
                props.append(Prop("facade", s, s + block, R.FACADE_LINES[side], float(rng.uniform(6.0, 20.0)),
                                  block, int(rng.integers(2**31))))
            s += block + float(rng.uniform(0.0, 12.0)) * (1.0 - o.buildings + 0.1)
    # pedestrians crossing in groups
    for _ in range(int(rng.poisson(o.crossings / 100.0 * length))):
        sc = float(rng.uniform(float(ego.s(0.0)) + 8.0, float(ego.s(t_end)) + 80.0))
        a = int(rng.integers(2))
        t_arr = float(ego.time_at(sc))
        t_start = float(rng.uniform(t_arr - 14.0, t_arr - 3.0))
        size = [1, 1, 1, 1, 1, 2, 2, 2, 3, 3][int(rng.integers(10))]
        for _member in range(size):
            for _attempt in range(15):
                v = float(rng.uniform(1.1, 1.6))
                la, lb = float(rng.uniform(*R.WALK_LINES[a])), float(rng.uniform(*R.WALK_LINES[1 - a]))
                s_cross = sc + float(rng.uniform(-1.2, 1.2))
                tb = t_start + float(rng.uniform(0.0, 1.0))
                tc = tb + abs(lb - la) / v
                d1, d2 = (1.0 if rng.random() < 0.5 else -1.0), (1.0 if rng.random() < 0.5 else -1.0)
                ta = min(t0, tb - 1.0)
                td = max(t1, tc + 1.0)
                times = np.array([ta, tb, tc, td])
                s = np.array([s_cross - d1 * v * (tb - ta), s_cross, s_cross, s_cross + d2 * v * (td - tc)])
                if accept(PEDESTRIAN, _pedestrian_size(rng), times, s, np.array([la, la, lb, lb])):
                    break
    # pedestrians walking along the sidewalks, and standing
    for _ in range(int(rng.poisson(o.walkers / 100.0 * length))):
        for _attempt in range(10):
            side = int(rng.integers(2))
            v = float(rng.uniform(0.9, 1.7)) * (1.0 if rng.random() < 0.5 else -1.0)
            s0, lat = float(rng.uniform(s_lo, s_hi)), float(rng.uniform(*R.WALK_LINES[side]))
            times = np.array([t0, t1])
            if accept(PEDESTRIAN, _pedestrian_size(rng), times, s0 + v * times, np.full(2, lat)):
                break
    for _ in range(int(rng.poisson(o.standing / 100.0 * length))):
        for _attempt in range(10):
            side = int(rng.integers(2))
            s0, lat = float(rng.uniform(s_lo, s_hi)), float(rng.uniform(*R.WALK_LINES[side]))
            if accept(PEDESTRIAN, _pedestrian_size(rng), np.array([0.0]), np.array([s0]), np.array([lat])):
                break
    return Scene(road, ego, tuple(movers), tuple(props), t_end, yaw0)


def mover_world(scene: Scene, m: Mover, t: float) -> tuple[float, float, float, float, float]:
    """World (x, y) of the footprint centre, heading (rad), and world velocity (vx, vy) m/s of ``m`` at ``t``."""
    s, lat, ds, dl = m.road_coords(t)
    x, y, h = scene.road.centre(s)
    x, y, h = float(x), float(y), float(h)
    c, sn = math.cos(h), math.sin(h)
    px, py = x - lat * sn, y + lat * c
    vx, vy = ds * c - dl * sn, ds * sn + dl * c
    if m.kind == CAR:
        heading = h + (math.pi if m.reverse else 0.0)
    elif ds or dl:
        heading = math.atan2(vy, vx)
    else:
        heading = h + math.pi / 2
    return px, py, heading, vx, vy
