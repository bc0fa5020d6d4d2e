"""Process-wide settings of the entry points."""
from __future__ import annotations

import subprocess
import sys

import pytest

from stmot_ros.runtime import PREFAULT_MAX_BYTES, prefault_heap


def test_reuse_large_buffers_applies_on_glibc() -> None:
    code = ("import platform, sys; from stmot_ros.runtime import reuse_large_buffers; "
            "ok = reuse_large_buffers(); sys.exit(0 if ok or platform.libc_ver()[0] != 'glibc' else 1)")
    assert subprocess.run([sys.executable, "-c", code], timeout=60).returncode == 0


def test_prefault_heap_keeps_the_memory_it_wrote() -> None:
    # resident memory grows by what was written and stays after the chunks are freed (glibc keeps them in the heap)
    code = ("import platform, sys, numpy; from stmot_ros.runtime import prefault_heap, reuse_large_buffers\n"
            "def rss(): return int(open('/proc/self/statm').read().split()[1]) * 4096\n"
            "if platform.libc_ver()[0] != 'glibc' or not reuse_large_buffers(): sys.exit(0)\n"
            "before = rss(); prefault_heap(64 << 20); grown = rss() - before\n"
            "sys.exit(0 if grown >= 60 << 20 else f'resident memory grew by {grown} bytes only')")
    proc = subprocess.run([sys.executable, "-c", code], timeout=60, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("nbytes", [-1, PREFAULT_MAX_BYTES + 1])
def test_prefault_heap_rejects_sizes_it_cannot_keep(nbytes: int) -> None:
    with pytest.raises(ValueError, match="outside"):
        prefault_heap(nbytes)


def test_sigterm_raises_interrupt_inside_the_block_only() -> None:
    """SIGTERM inside the block is a KeyboardInterrupt (clean-up code runs); after it the old handler is back."""
    code = ("import os, signal, sys\n"
            "from stmot_ros.runtime import sigterm_raises_interrupt\n"
            "signal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
            "cleaned = False\n"
            "try:\n"
            "    with sigterm_raises_interrupt():\n"
            "        try:\n"
            "            os.kill(os.getpid(), signal.SIGTERM)  # its handler runs before the next line\n"
            "        finally:\n"
            "            cleaned = True\n"
            "except KeyboardInterrupt:\n"
            "    pass\n"
            "else:\n"
            "    sys.exit('no KeyboardInterrupt')\n"
            "assert cleaned and signal.getsignal(signal.SIGTERM) is signal.SIG_IGN\n"
            "os.kill(os.getpid(), signal.SIGTERM)  # ignored again\n")
    proc = subprocess.run([sys.executable, "-c", code], timeout=60, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_stop_signals_only_set_the_request_once(signame: str) -> None:
    """Inside the block SIGINT and SIGTERM raise nothing: the first sets the request, later ones change nothing;
    after it the previous handlers are back."""
    code = ("import os, signal, sys\n"
            "from stmot_ros.runtime import stop_signals\n"
            "signal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
            "with stop_signals() as stop:\n"
            "    assert not stop and stop.signal is None\n"
            f"    os.kill(os.getpid(), signal.{signame})  # the handler runs before the next line\n"
            f"    assert stop and stop.signal == '{signame}', stop.signal\n"
            "    os.kill(os.getpid(), signal.SIGINT if stop.signal == 'SIGTERM' else signal.SIGTERM)\n"
            f"    assert stop.signal == '{signame}'\n"
            "assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN\n"
            "assert signal.getsignal(signal.SIGINT) is signal.default_int_handler\n")
    proc = subprocess.run([sys.executable, "-c", code], timeout=60, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
