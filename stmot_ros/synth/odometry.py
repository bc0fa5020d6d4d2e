"""Simulated wheel/IMU odometry: the true ego pose sampled on its own clock, plus noise.

The odometry clock runs at ``odom_rate`` Hz with phase ``odom_offset`` s against the frame clock (so its
stamps fall between image stamps), from at least 0.5 s before frame 1 to past the last frame's detections.
Stamps are integer ns; the true pose is evaluated at exactly ``(stamp - start_ns) / NS_PER_S`` s.

Written pose = true pose + drift + white noise: per axis a random walk of ``odom_pos_drift`` m/sqrt(s) plus
white noise of ``odom_pos_noise`` m; yaw a random walk of ``odom_yaw_drift`` rad/sqrt(s) plus
``odom_yaw_noise`` rad (wrapped to (-pi, pi]). Twist (base_link): forward speed + ``odom_speed_noise``,
lateral 0, yaw rate + ``odom_yaw_rate_noise``. With every noise at 0 the written pose is the true pose.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from msg_adapters.common import NS_PER_S
from stmot_ros.synth.options import SynthOptions
from stmot_ros.synth.scene import Scene

LEAD = 0.5  # s of odometry before frame 1


@dataclass(frozen=True, eq=False)
class OdomSamples:
    """``stamps_ns`` (M,) int64; ``true`` and ``written`` (M, 3) x, y (m), yaw (rad, wrapped);
    ``twist`` (M, 3) written vx, vy (m/s, base_link), wz (rad/s)."""

    stamps_ns: np.ndarray
    true: np.ndarray
    written: np.ndarray
    twist: np.ndarray


def _wrap(a: np.ndarray) -> np.ndarray:
    return math.pi - np.mod(math.pi - a, 2.0 * math.pi)


def simulate_odometry(scene: Scene, o: SynthOptions, rng: np.random.Generator) -> OdomSamples:
    """The /odom samples of a run (noise drawn from ``rng``)."""
    rate = o.odom_rate
    offset = o.odom_offset % (1.0 / rate)
    j0 = -math.ceil((LEAD + offset) * rate)
    t_last = scene.t_end + o.det_latency + 2.0 / rate + 0.05
    j1 = math.ceil((t_last - offset) * rate)
    t_nominal = offset + np.arange(j0, j1 + 1) / rate
    stamps = o.start_ns + np.round(t_nominal * NS_PER_S).astype(np.int64)
    t = (stamps - o.start_ns) / NS_PER_S
    x, y, yaw = scene.ego.pose(t)
    v, w = scene.ego.twist(t)
    m = len(t)
    dt = 1.0 / rate
    drift = np.cumsum(rng.normal(size=(m, 3)) * np.sqrt(dt) * [o.odom_pos_drift, o.odom_pos_drift, o.odom_yaw_drift],
                      axis=0)
    white = rng.normal(size=(m, 3)) * [o.odom_pos_noise, o.odom_pos_noise, o.odom_yaw_noise]
    tw = rng.normal(size=(m, 2)) * [o.odom_speed_noise, o.odom_yaw_rate_noise]
    true = np.stack([x, y, _wrap(yaw)], axis=1)
    noisy = np.stack([x, y, yaw], axis=1) + drift + white
    noisy[:, 2] = _wrap(noisy[:, 2])
    twist = np.stack([v + tw[:, 0], np.zeros(m), w + tw[:, 1]], axis=1)
    return OdomSamples(stamps, true, noisy, twist)
