"""The ego vehicle's true motion: a smooth speed profile along the ego-lane centreline of a :class:`Road`.

Time ``t`` is in s since frame 1 (negative before it). The speed is
``v(t) = mean + a1 sin(w1 t + p1) + a2 sin(w2 t + p2)``, kept inside [speed_min, speed_max] by construction
(a1 + a2 <= the distance of the mean to either bound), so the distance travelled ``s(t)`` (s(0) = 0) is
analytic. The base_link pose is the centreline at ``s(t)``: position, heading (yaw, unwrapped here; wrapped
to (-pi, pi] where it leaves this module), speed ``v(t)`` and yaw rate ``v(t) * curvature(s(t))``. The road's
peak curvature is ``max_yaw_rate / max(v)``, so the yaw rate never exceeds ``max_yaw_rate``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stmot_ros.synth.road import Road


@dataclass(frozen=True)
class SpeedProfile:
    """v(t) = mean + sum_i amps[i] sin(omegas[i] t + phases[i]), m/s (t in s)."""

    mean: float
    amps: tuple[float, float]
    omegas: tuple[float, float]
    phases: tuple[float, float]

    @classmethod
    def random(cls, rng: np.random.Generator, v_min: float, v_max: float) -> SpeedProfile:
        mean = float(rng.uniform(v_min + 0.3 * (v_max - v_min), v_max - 0.3 * (v_max - v_min)))
        room = min(mean - v_min, v_max - mean)
        share = float(rng.uniform(0.3, 0.7))
        amp = float(rng.uniform(0.5, 1.0)) * room
        periods = rng.uniform(8.0, 25.0, size=2)
        phases = rng.uniform(0.0, 2 * math.pi, size=2)
        return cls(mean, (amp * share, amp * (1 - share)), tuple(2 * math.pi / periods),  # type: ignore[arg-type]
                   tuple(float(p) for p in phases))  # type: ignore[arg-type]

    @property
    def v_max(self) -> float:
        return self.mean + sum(self.amps)

    def speed(self, t: np.ndarray | float) -> np.ndarray:
        t = np.asarray(t, dtype=np.float64)
        v = np.full_like(t, self.mean)
        for a, w, p in zip(self.amps, self.omegas, self.phases):
            v = v + a * np.sin(w * t + p)
        return v

    def distance(self, t: np.ndarray | float) -> np.ndarray:
        """s(t) = integral of v from 0 to t (m); negative for t < 0."""
        t = np.asarray(t, dtype=np.float64)
        s = self.mean * t
        for a, w, p in zip(self.amps, self.omegas, self.phases):
            s = s - (a / w) * (np.cos(w * t + p) - math.cos(p))
        return s

    def time_at(self, s: np.ndarray | float) -> np.ndarray:
        """Inverse of :meth:`distance` (Newton's method; v > 0 everywhere)."""
        s = np.asarray(s, dtype=np.float64)
        t = s / self.mean
        for _ in range(30):
            step = (self.distance(t) - s) / self.speed(t)
            t = t - step
            if float(np.max(np.abs(step), initial=0.0)) < 1e-12:
                break
        return t


@dataclass(frozen=True, eq=False)
class EgoTrajectory:
    """The ego vehicle on ``road`` with speed ``profile``."""

    road: Road
    profile: SpeedProfile

    def s(self, t: np.ndarray | float) -> np.ndarray:
        return self.profile.distance(t)

    def time_at(self, s: np.ndarray | float) -> np.ndarray:
        return self.profile.time_at(s)

    def pose(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, yaw) at ``t``: m, m, rad (unwrapped)."""
        return self.road.centre(self.s(t))

    def twist(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """(forward speed m/s, yaw rate rad/s) at ``t``."""
        v = self.profile.speed(t)
        return v, v * self.road.curvature_at(self.s(t))
