"""``sensor_msgs/msg/CameraInfo`` and the ROS ``camera_calibration`` YAML layout, for either flavour.

A :class:`CameraCalibration` holds what CameraInfo holds: image size (px), ``k`` (3x3 intrinsics, row-major,
px), distortion model and coefficients ``d``, rectification ``r`` (3x3) and projection ``p`` (3x4, px). The
YAML layout is the one ``camera_calibration`` / ``camera_info_manager`` write::

    image_width: 640
    image_height: 480
    camera_name: camera
    camera_matrix: {rows: 3, cols: 3, data: [fx, 0, cx, 0, fy, cy, 0, 0, 1]}
    distortion_model: plumb_bob
    distortion_coefficients: {rows: 1, cols: 5, data: [k1, k2, t1, t2, k3]}
    rectification_matrix: {rows: 3, cols: 3, data: [...]}   # optional, identity when absent
    projection_matrix: {rows: 3, cols: 4, data: [...]}      # optional, [K | 0] when absent
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from msg_adapters.common import header
from msg_adapters.errors import AdapterError
from msg_adapters.factory import MessageFactory

CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
_IDENTITY3 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class CameraCalibration:
    """Pinhole calibration in CameraInfo terms: ``width``/``height`` px, ``k`` 9 values (row-major 3x3, px),
    ``d`` distortion coefficients of ``distortion_model``, ``r`` 9 values, ``p`` 12 values (row-major 3x4)."""

    width: int
    height: int
    k: tuple[float, ...]
    d: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)
    r: tuple[float, ...] = _IDENTITY3
    p: tuple[float, ...] = ()
    distortion_model: str = "plumb_bob"
    camera_name: str = "camera"

    def __post_init__(self) -> None:
        object.__setattr__(self, "k", _floats(self.k, 9, "k"))
        object.__setattr__(self, "d", _floats(self.d, None, "d"))
        object.__setattr__(self, "r", _floats(self.r, 9, "r"))
        if not self.p:
            fx, _, cx, _, fy, cy, *_ = self.k
            object.__setattr__(self, "p", (fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0))
        object.__setattr__(self, "p", _floats(self.p, 12, "p"))
        if not (isinstance(self.width, (int, np.integer)) and isinstance(self.height, (int, np.integer))
                and self.width > 0 and self.height > 0):
            raise AdapterError(f"camera image size {self.width!r}x{self.height!r}: must be positive integers")
        if not (self.k[0] > 0 and self.k[4] > 0):
            raise AdapterError(f"camera_matrix: fx={self.k[0]} and fy={self.k[4]} must be > 0")

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float = 60.0) -> CameraCalibration:
        """Ideal pinhole camera for an assumed horizontal field of view: fx = fy = (width/2) / tan(hfov/2)
        (square pixels), principal point at the image centre (width/2, height/2), zero plumb_bob distortion.
        Same convention as ``stmot_ros.core.calibration.CameraModel.from_fov``."""
        if not 0.0 < float(hfov_deg) < 180.0:
            raise AdapterError(f"hfov {hfov_deg!r} deg: must be in (0, 180)")
        f = (width / 2.0) / math.tan(math.radians(float(hfov_deg)) / 2.0)
        return cls(int(width), int(height), (f, 0.0, width / 2.0, 0.0, f, height / 2.0, 0.0, 0.0, 1.0))


def _floats(values: Any, n: int | None, name: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in np.asarray(values, dtype=np.float64).reshape(-1))
    except (TypeError, ValueError):
        raise AdapterError(f"{name}: expected numbers, got {values!r}") from None
    if n is not None and len(out) != n:
        raise AdapterError(f"{name}: expected {n} values, got {len(out)}")
    if not all(math.isfinite(v) for v in out):
        raise AdapterError(f"{name}: values must be finite, got {list(out)}")
    return out


def camera_info(f: MessageFactory, stamp_ns: int, frame_id: str, calib: CameraCalibration) -> Any:
    """A CameraInfo for ``calib`` (binning 0 = none, empty ROI = full image)."""
    roi = f.new("sensor_msgs/msg/RegionOfInterest", x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return f.new(CAMERA_INFO, header=header(f, stamp_ns, frame_id), height=int(calib.height),
                 width=int(calib.width), distortion_model=calib.distortion_model,
                 d=f.float64_array(calib.d), k=f.float64_array(calib.k), r=f.float64_array(calib.r),
                 p=f.float64_array(calib.p), binning_x=0, binning_y=0, roi=roi)


def camera_info_calibration(msg: Any) -> CameraCalibration:
    """The calibration a CameraInfo holds (either flavour; the message is not modified)."""
    return CameraCalibration(int(msg.width), int(msg.height), tuple(msg.k), tuple(msg.d), tuple(msg.r),
                             tuple(msg.p), str(msg.distortion_model), "camera")


def _matrix(doc: Mapping[str, Any], key: str, rows: int, cols: int | None) -> tuple[float, ...] | None:
    if key not in doc:
        return None
    m = doc[key]
    if not isinstance(m, Mapping) or "data" not in m:
        raise AdapterError(f"{key}: expected a mapping with rows, cols and data")
    data = m["data"]
    if not isinstance(data, (list, tuple)):
        raise AdapterError(f"{key}.data: expected a list of numbers")
    if "rows" in m and m["rows"] != rows:
        raise AdapterError(f"{key}.rows: {m['rows']!r}, expected {rows}")
    if cols is not None and "cols" in m and m["cols"] != cols:
        raise AdapterError(f"{key}.cols: {m['cols']!r}, expected {cols}")
    want = rows * cols if cols is not None else None
    if want is not None and len(data) != want:
        raise AdapterError(f"{key}.data: {len(data)} values, expected {want}")
    return _floats(data, want, f"{key}.data")


def calibration_from_yaml(doc: Any) -> CameraCalibration:
    """Parse a loaded ``camera_calibration`` YAML mapping; AdapterError names the bad field."""
    if not isinstance(doc, Mapping):
        raise AdapterError("expected a YAML mapping with image_width, image_height, camera_matrix, ...")
    for key in ("image_width", "image_height", "camera_matrix"):
        if key not in doc:
            raise AdapterError(f"missing field {key}")
    w, h = doc["image_width"], doc["image_height"]
    for key, v in (("image_width", w), ("image_height", h)):
        if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
            raise AdapterError(f"{key}: {v!r}, expected a positive integer")
    k = _matrix(doc, "camera_matrix", 3, 3)
    d = _matrix(doc, "distortion_coefficients", 1, None)
    r = _matrix(doc, "rectification_matrix", 3, 3)
    p = _matrix(doc, "projection_matrix", 3, 4)
    model = doc.get("distortion_model", "plumb_bob")
    if not isinstance(model, str) or not model:
        raise AdapterError(f"distortion_model: {model!r}, expected a name such as plumb_bob")
    if d is None:
        d = (0.0,) * (8 if model == "rational_polynomial" else 5)
    return CameraCalibration(w, h, k or (), d, r or _IDENTITY3, p or (), model, str(doc.get("camera_name", "camera")))


def calibration_to_yaml(calib: CameraCalibration) -> dict[str, Any]:
    """The ``camera_calibration`` YAML mapping of ``calib`` (inverse of :func:`calibration_from_yaml`)."""
    return {
        "image_width": int(calib.width), "image_height": int(calib.height), "camera_name": calib.camera_name,
        "camera_matrix": {"rows": 3, "cols": 3, "data": list(calib.k)},
        "distortion_model": calib.distortion_model,
        "distortion_coefficients": {"rows": 1, "cols": len(calib.d), "data": list(calib.d)},
        "rectification_matrix": {"rows": 3, "cols": 3, "data": list(calib.r)},
        "projection_matrix": {"rows": 3, "cols": 4, "data": list(calib.p)},
    }
