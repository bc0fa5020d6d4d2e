"""msg_adapters' errors: AdapterError is a StmotError and a ValueError, LayoutError an AdapterError; messages name
the field. msg_adapters depends on stmot_ros for that base class only (stmot_ros.errors, which imports nothing),
and importing any of its modules loads no other part of stmot_ros."""
from __future__ import annotations

import subprocess
import sys

import pytest

from msg_adapters.camera import CameraCalibration
from msg_adapters.cdr import restamp
from msg_adapters.errors import AdapterError, LayoutError
from stmot_ros.errors import StmotError


def test_the_hierarchy() -> None:
    assert issubclass(AdapterError, StmotError) and issubclass(AdapterError, ValueError)
    assert issubclass(LayoutError, AdapterError)


def test_messages_name_the_field() -> None:
    with pytest.raises(AdapterError, match=r"camera_matrix: fx=0\.0 and fy=1\.0 must be > 0"):
        CameraCalibration(64, 48, (0.0, 0, 32, 0, 1.0, 24, 0, 0, 1))
    with pytest.raises(AdapterError, match=r"^k: expected 9 values, got 3$"):
        CameraCalibration(64, 48, (1.0, 2.0, 3.0))
    with pytest.raises(AdapterError, match="restamp: not a little-endian CDR message"):
        restamp(b"\x00\x00", 0)


def test_msg_adapters_loads_only_the_errors_of_stmot_ros() -> None:
    code = (
        "import sys, pkgutil, importlib, msg_adapters\n"
        "for m in pkgutil.walk_packages(msg_adapters.__path__, 'msg_adapters.'):\n"
        "    importlib.import_module(m.name)\n"
        "print(','.join(sorted(m for m in sys.modules if m.split('.')[0] == 'stmot_ros')))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().split(",") == ["stmot_ros", "stmot_ros.errors"]
