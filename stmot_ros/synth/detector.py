"""A simulated object detector that errs the way real ones do, driven by the ground truth of each frame.

For every object with visible pixels within ``gt_max_distance`` (:class:`~stmot_ros.synth.frame.FrameTruth`):

* **detection probability** ``(1 - det_miss) * size(h) * occlusion(v)``: ``size`` is a logistic in the box
  height h (px) that is 1/2 at ``det_height50`` (so far objects are missed more), ``occlusion`` is 0 below
  visibility ``det_vis_min``, 1 above ``det_vis_full`` and rises in between. Misses come in bursts: the
  uniform draw compared with the probability is the normal CDF of a per-object AR(1) process (rho 0.6);
* **box noise** relative to the box size: the centre moves by ``det_box_noise`` * (w, h) and log w, log h by
  ``det_box_noise`` (standard deviations), temporally correlated per object (AR(1), rho 0.5);
* **score** in [0, 1] growing with visibility and size: ``0.25 + 0.7 sqrt(v) h / (h + 20 px)`` plus
  ``det_score_noise``;
* **false positives**: Poisson(``det_fp_rate``) per frame with low-ish scores (0.05-0.5): shifted or split
  duplicates of true detections, and pedestrian- or car-sized boxes standing on the ground 5-80 m away.

With every noise at 0 (the ``clean`` preset) an object is detected, with its exact box, exactly when its
visibility is at least ``det_vis_min``. Detections are sorted by decreasing score.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stmot_ros.core.calibration import CameraModel
from stmot_ros.synth.frame import FrameTruth
from stmot_ros.synth.options import SynthOptions
from stmot_ros.synth.projection import CameraGeometry
from stmot_ros.synth.scene import CAR, PEDESTRIAN

_RHO_MISS = 0.6
_RHO_BOX = 0.5
MIN_SIZE = 2.0  # px; smaller boxes are not reported


@dataclass(frozen=True, eq=False)
class SimDetections:
    """One frame's detections: ``boxes`` (N, 4) tlwh px, ``scores`` (N,) in [0, 1], ``classes`` (N,),
    ``sources`` (N,) the ground-truth id each one came from (-1 for a false positive)."""

    boxes: np.ndarray
    scores: np.ndarray
    classes: tuple[str, ...]
    sources: np.ndarray

    def __len__(self) -> int:
        return len(self.scores)


def _phi(z: float) -> float:
    return 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))


class DetectorSim:
    """Stateful over a run (the AR processes); call :meth:`step` once per frame, in frame order."""

    def __init__(self, o: SynthOptions, cam: CameraModel, rng: np.random.Generator) -> None:
        self.o, self.cam, self.rng = o, cam, rng
        self.geo = CameraGeometry(cam)
        self._miss: dict[int, float] = {}
        self._box: dict[int, np.ndarray] = {}

    def probability(self, height: float, visibility: float) -> float:
        """Detection probability of an object with box height ``height`` px and ``visibility``."""
        o = self.o
        if visibility < o.det_vis_min:
            return 0.0
        if visibility >= o.det_vis_full:
            occ = 1.0
        else:
            occ = ((visibility - o.det_vis_min) / (o.det_vis_full - o.det_vis_min)) ** 0.7
        size = 1.0
        if o.det_height50 > 0:
            size = 1.0 / (1.0 + math.exp(-(height - o.det_height50) / (0.25 * o.det_height50)))
        return (1.0 - o.det_miss) * size * occ

    def _clip(self, x: float, y: float, w: float, h: float) -> tuple[float, float, float, float] | None:
        x0, y0 = max(0.0, x), max(0.0, y)
        x1, y1 = min(float(self.cam.width), x + w), min(float(self.cam.height), y + h)
        return (x0, y0, x1 - x0, y1 - y0) if x1 - x0 >= MIN_SIZE and y1 - y0 >= MIN_SIZE else None

    def step(self, truth: FrameTruth) -> SimDetections:
        o, rng = self.o, self.rng
        boxes: list[tuple[float, float, float, float]] = []
        scores: list[float] = []
        classes: list[str] = []
        sources: list[int] = []
        for i in truth.rows(0.0, o.gt_max_distance).tolist():
            ident, vis = int(truth.ids[i]), float(truth.visibility[i])
            x, y, w, h = (float(v) for v in truth.boxes[i])
            z = self._miss.get(ident)
            n_miss = float(rng.normal())
            z = n_miss if z is None else _RHO_MISS * z + math.sqrt(1 - _RHO_MISS ** 2) * n_miss
            self._miss[ident] = z
            e = self._box.get(ident)
            n = rng.normal(size=4)
            e = n if e is None else _RHO_BOX * e + math.sqrt(1 - _RHO_BOX ** 2) * n
            self._box[ident] = e
            score_n = float(rng.normal())
            if not _phi(z) < self.probability(h, vis):
                continue
            s = o.det_box_noise
            if s > 0:
                cx, cy = x + w / 2 + s * w * e[0], y + h / 2 + s * h * e[1]
                w, h = w * math.exp(s * e[2]), h * math.exp(s * e[3])
                x, y = cx - w / 2, cy - h / 2
            box = self._clip(x, y, w, h)
            if box is None:
                continue
            q = math.sqrt(vis) * box[3] / (box[3] + 20.0)
            boxes.append(box)
            scores.append(min(0.99, max(0.01, 0.25 + 0.7 * q + o.det_score_noise * score_n)))
            classes.append(truth.kinds[i])
            sources.append(ident)
        for _ in range(int(rng.poisson(o.det_fp_rate)) if o.det_fp_rate > 0 else 0):
            fp = self._false_positive(boxes, classes)
            if fp is not None:
                boxes.append(fp[0])
                scores.append(float(0.05 + 0.45 * rng.beta(2.0, 4.0)))
                classes.append(fp[1])
                sources.append(-1)
        order = sorted(range(len(scores)), key=lambda k: -scores[k])
        return SimDetections(np.array([boxes[k] for k in order], dtype=np.float64).reshape(-1, 4),
                             np.array([scores[k] for k in order], dtype=np.float64),
                             tuple(classes[k] for k in order), np.array([sources[k] for k in order], dtype=np.int64))

    def _false_positive(self, boxes: list[tuple[float, float, float, float]],
                        classes: list[str]) -> tuple[tuple[float, float, float, float], str] | None:
        rng = self.rng
        if boxes and rng.random() < 0.35:  # a duplicate shifted sideways, or a part of a true detection
            k = int(rng.integers(len(boxes)))
            x, y, w, h = boxes[k]
            f = float(rng.uniform(0.6, 1.1))
            dx = float(rng.choice([-1.0, 1.0])) * float(rng.uniform(0.3, 0.6)) * w
            box = self._clip(x + dx + (1 - f) * w / 2, y + (1 - f) * h * float(rng.uniform(0, 1)), w * f, h * f)
            return (box, classes[k]) if box is not None else None
        d = min(80.0, 5.0 + float(rng.exponential(20.0)))
        half = math.atan(self.cam.width / 2 / self.cam.fx)
        bearing = float(rng.uniform(-half, half))
        if rng.random() < 0.7:
            width, height, kind = float(rng.uniform(0.4, 0.8)), float(rng.uniform(1.2, 1.9)), PEDESTRIAN
        else:
            width, height, kind = float(rng.uniform(1.6, 4.5)), float(rng.uniform(1.3, 1.9)), CAR
        bb = self.geo.billboard((d * math.cos(bearing), d * math.sin(bearing)), width, height, (0.0, 0.0, 0.0))
        if bb is None:
            return None
        u0, v0, u1, v1 = bb[0]
        box = self._clip(u0, v0, u1 - u0, v1 - v0)
        return (box, kind) if box is not None else None
