"""Process-wide settings of the entry points."""
from __future__ import annotations

import subprocess
import sys


def test_reuse_large_buffers_applies_on_glibc() -> None:
    code = ("import platform, sys; from stmot_ros.runtime import reuse_large_buffers; "
            "ok = reuse_large_buffers(); sys.exit(0 if ok or platform.libc_ver()[0] != 'glibc' else 1)")
    assert subprocess.run([sys.executable, "-c", code], timeout=60).returncode == 0
