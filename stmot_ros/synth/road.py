"""The road: a centreline of straights and curves in the odom (world) frame, and its cross-section.

The centreline is the middle of the ego lane, parametrised by arc length ``s`` (m). Its curvature is piecewise
linear in ``s`` (straight, ramp up, constant arc, ramp down: clothoid transitions), the heading is the integral
of the curvature, the position the integral of the heading direction; both are tabulated on a 5 cm grid and
interpolated linearly (the grid *is* the road, so every user of it sees the same geometry). Beyond the table
the road continues straight.

Road coordinates ``(s, lateral)``: ``lateral`` in m, positive to the left of the direction of travel (REP 103:
y left). World point = centre(s) + lateral * (-sin heading, cos heading).

Cross-section (lateral, m), right to left: sidewalk [-6.45, -3.95], parking lane [-3.95, -1.75], ego lane
[-1.75, 1.75], other lane [1.75, 5.25], parking lane [5.25, 7.45], sidewalk [7.45, 9.95].
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

LANE = 3.5
EGO_LANE = 0.0
OTHER_LANE = 3.5
PARKING = (-2.85, 6.35)                       # parked-car centre lines (right, left)
ROAD_EDGES = (-3.95, 7.45)                    # asphalt, kerb to kerb
SIDEWALKS = ((-6.45, -3.95), (7.45, 9.95))    # (inner/outer) right, left
WALK_LINES = ((-6.0, -4.8), (8.3, 9.5))       # where pedestrians walk along a sidewalk
TREE_LINES = (-4.3, 7.8)                      # street trees and lamp posts (kerb side of the sidewalks)
FACADE_LINES = (-6.7, 10.2)                   # building fronts (outer edge of the sidewalks)
LANE_LINES = (-1.75, 5.25)                    # solid lines between the lanes and the parking lanes
CENTRE_LINE = 1.75                            # dashed: 3 m dash every 9 m
DS = 0.05


@dataclass(frozen=True, eq=False)
class Road:
    """Tabulated centreline: ``s0`` first s (m), grid step ``ds`` (m), arrays x, y (m), heading (rad,
    unwrapped), curvature (1/m) at ``s0 + i * ds``."""

    s0: float
    ds: float
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray

    @property
    def s_end(self) -> float:
        return self.s0 + self.ds * (len(self.x) - 1)

    def _interp(self, s: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Linear interpolation of the table at ``s`` (clipped to the table)."""
        f = np.clip((np.asarray(s, dtype=np.float64) - self.s0) / self.ds, 0.0, len(values) - 1.0)
        i = np.minimum(f.astype(np.int64), len(values) - 2)
        w = f - i
        return values[i] * (1.0 - w) + values[i + 1] * w

    def centre(self, s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, heading) of the centreline at ``s`` (m); straight continuation outside the table."""
        s = np.asarray(s, dtype=np.float64)
        sc = np.clip(s, self.s0, self.s_end)
        x, y, h = self._interp(sc, self.x), self._interp(sc, self.y), self._interp(sc, self.heading)
        extra = s - sc
        return x + extra * np.cos(h), y + extra * np.sin(h), h

    def point(self, s: np.ndarray | float, lateral: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """World (x, y) of road coordinates (s, lateral)."""
        x, y, h = self.centre(s)
        lat = np.asarray(lateral, dtype=np.float64)
        return x - lat * np.sin(h), y + lat * np.cos(h)

    def curvature_at(self, s: np.ndarray | float) -> np.ndarray:
        """Curvature (1/m, positive turning left) at ``s``; 0 outside the table."""
        s = np.asarray(s, dtype=np.float64)
        k = self._interp(np.clip(s, self.s0, self.s_end), self.curvature)
        return np.where((s < self.s0) | (s > self.s_end), 0.0, k)

    def rotated(self, yaw: float) -> Road:
        """The same road rotated by ``yaw`` rad about the world origin."""
        c, s = math.cos(yaw), math.sin(yaw)
        return Road(self.s0, self.ds, c * self.x - s * self.y, s * self.x + c * self.y, self.heading + yaw,
                    self.curvature)


def curvature_knots(rng: np.random.Generator, s_end: float, kappa_max: float, straight: tuple[float, float],
                    curve_deg: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Knots (s, curvature) of a piecewise-linear curvature profile on [0, s_end]: a short straight (0-5 m),
    then curves and straights alternating. Each curve turns by U(curve_deg) with a peak curvature of
    U(0.5, 1) * kappa_max and ramps of 8-20 m; straights are U(straight) long."""
    ks, kv = [0.0], [0.0]
    s = float(rng.uniform(0.0, 5.0))
    ks.append(s), kv.append(0.0)
    while s < s_end and kappa_max > 0:
        angle = math.radians(float(rng.uniform(*curve_deg))) * (1.0 if rng.random() < 0.5 else -1.0)
        peak = float(rng.uniform(0.5, 1.0)) * kappa_max
        ramp = float(rng.uniform(8.0, 20.0))
        const = abs(angle) / peak - ramp
        if const < 0:  # a short curve: triangular profile with the same ramps
            peak, const = abs(angle) / ramp, 0.0
        k = math.copysign(peak, angle)
        for ds, kk in ((ramp, k), (const, k), (ramp, 0.0)):
            s += ds
            ks.append(s), kv.append(kk)
        s += float(rng.uniform(*straight))
        ks.append(s), kv.append(0.0)
    return np.array(ks), np.array(kv)


def build_road(rng: np.random.Generator, s_min: float, s_max: float, kappa_max: float,
               straight: tuple[float, float], curve_deg: tuple[float, float]) -> Road:
    """A road tabulated on [s_min, s_max] (s_min <= 0) that passes the origin at s = 0 heading along +x."""
    ks, kv = curvature_knots(rng, s_max, kappa_max, straight, curve_deg)
    n0 = int(math.floor(s_min / DS))
    n1 = int(math.ceil(s_max / DS))
    s = np.arange(n0, n1 + 1, dtype=np.float64) * DS
    kappa = np.interp(s, ks, kv, left=0.0, right=0.0)
    heading = np.concatenate([[0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * DS)])
    cx, cy = np.cos(heading), np.sin(heading)
    x = np.concatenate([[0.0], np.cumsum(0.5 * (cx[1:] + cx[:-1]) * DS)])
    y = np.concatenate([[0.0], np.cumsum(0.5 * (cy[1:] + cy[:-1]) * DS)])
    i0 = -n0  # index of s = 0
    return Road(float(s[0]), DS, x - x[i0], y - y[i0], heading - heading[i0], kappa)
