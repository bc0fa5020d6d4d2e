"""The camera model of a converted bag: a ``camera_calibration`` YAML file or a default from the image size."""
from __future__ import annotations

from pathlib import Path

import yaml

from msg_adapters.camera import CameraCalibration, calibration_from_yaml
from msg_adapters.errors import AdapterError
from stmot_ros.bags.errors import BagError

DEFAULT_HFOV_DEG = 60.0


def load_camera_yaml(path: Path | str) -> CameraCalibration:
    """Read a ROS ``camera_calibration`` / ``camera_info_manager`` YAML file; BagError names file and field."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as e:
        raise BagError(f"{path}: cannot read camera file: {e}") from e
    except yaml.YAMLError as e:
        raise BagError(f"{path}: not valid YAML: {e}") from e
    try:
        return calibration_from_yaml(doc)
    except AdapterError as e:
        raise BagError(f"{path}: {e}") from e


def camera_for(width: int, height: int, camera_file: Path | str | None = None,
               hfov_deg: float = DEFAULT_HFOV_DEG, source: str = "") -> CameraCalibration:
    """The calibration from ``camera_file`` (its image size must be ``width`` x ``height``) or, without one,
    :meth:`CameraCalibration.from_fov` with ``hfov_deg`` (default 60 deg): fx = fy = (width/2)/tan(hfov/2),
    principal point at the image centre, plumb_bob with zero distortion."""
    if camera_file is None:
        try:
            return CameraCalibration.from_fov(width, height, hfov_deg)
        except AdapterError as e:
            raise BagError(f"--hfov: {e}") from e
    calib = load_camera_yaml(camera_file)
    if (calib.width, calib.height) != (width, height):
        raise BagError(f"{camera_file}: image_width x image_height = {calib.width}x{calib.height} but the "
                       f"images{' of ' + source if source else ''} are {width}x{height}")
    return calib
