"""stmot_ros.bags.write_behind: order, flush, the bound on waiting writes, and errors handed back."""
from __future__ import annotations

import errno
import io
import threading
import time
from pathlib import Path

import pytest

from stmot_ros.bags.write_behind import WriteBehindFile


class _Gated(io.BytesIO):
    """A file whose writes wait until ``gate`` is set, counting the writes that began."""

    def __init__(self) -> None:
        super().__init__()
        self.gate = threading.Event()
        self.entered = threading.Event()
        self.began = 0

    def write(self, data) -> int:  # type: ignore[override]
        self.began += 1
        self.entered.set()
        self.gate.wait()
        return super().write(data)

    def close(self) -> None:
        self.final = self.getvalue()
        super().close()


def test_writes_arrive_in_order_and_flush_puts_them_in_the_file(tmp_path: Path) -> None:
    path = tmp_path / "f"
    with path.open("xb") as raw:
        out = WriteBehindFile(raw)
        assert out.write(b"ab") == 2 and out.write(bytearray(b"cd")) == 2 and out.write(memoryview(b"efg")) == 3
        assert out.tell() == 7
        out.flush()
        assert path.read_bytes() == b"abcdefg"  # flushed through the buffered file as well
        out.write(b"h" * 100_000)
        out.close()
        out.close()  # idempotent
    assert path.read_bytes() == b"abcdefg" + b"h" * 100_000
    assert raw.closed
    with pytest.raises(ValueError, match="closed"):
        out.write(b"x")


def test_a_buffer_changed_after_the_write_is_written_as_it_was() -> None:
    target = _Gated()
    out = WriteBehindFile(target)
    data = bytearray(b"before")
    out.write(data)
    data[:] = b"AFTER!"
    target.gate.set()
    out.close()
    assert target.final == b"before"


def test_no_more_than_max_pending_writes_wait() -> None:
    target = _Gated()
    out = WriteBehindFile(target, max_pending=1)
    handed = []

    def writer() -> None:
        for k in range(4):
            out.write(bytes([k]))
            handed.append(k)

    t = threading.Thread(target=writer)
    t.start()
    # the background thread takes write 0 and blocks in it; write 1 fills the queue; write 2 must wait for room
    assert target.entered.wait(10)
    deadline = time.monotonic() + 10
    while len(handed) < 2 and time.monotonic() < deadline:
        time.sleep(0.01)
    t.join(timeout=0.2)  # still blocked in write 2
    assert t.is_alive() and handed == [0, 1] and target.began == 1
    target.gate.set()
    t.join()
    out.close()
    assert target.final == bytes([0, 1, 2, 3])


def test_an_error_of_a_write_comes_back_from_the_next_call_and_from_close() -> None:
    with open("/dev/full", "wb", buffering=0) as full:  # every write fails with ENOSPC
        out = WriteBehindFile(full)
        out.write(b"x" * 10)
        with pytest.raises(OSError) as first:
            out.flush()
        assert first.value.errno == errno.ENOSPC
        with pytest.raises(OSError) as again:
            out.write(b"y")
        assert again.value is first.value
        with pytest.raises(OSError) as at_close:
            out.close()
        assert at_close.value is first.value
    assert full.closed


def test_an_error_closing_the_file_is_raised_by_close() -> None:
    class FailsToClose(io.BytesIO):
        def close(self) -> None:
            super().close()
            raise OSError(errno.EIO, "Input/output error")

    out = WriteBehindFile(FailsToClose())
    out.write(b"x")
    with pytest.raises(OSError, match="Input/output error"):
        out.close()


def test_max_pending_must_be_positive() -> None:
    with pytest.raises(ValueError, match="max_pending=0"):
        WriteBehindFile(io.BytesIO(), max_pending=0)


def test_a_close_interrupted_while_waiting_for_the_thread_still_closes_the_file(monkeypatch) -> None:
    target = _Gated()
    target.gate.set()
    out = WriteBehindFile(target)
    out.write(b"x")

    def interrupted(timeout=None) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(out._thread, "join", interrupted)
    with pytest.raises(KeyboardInterrupt):
        out.close()
    assert out.closed and target.closed
    out.close()  # nothing more to do
    with pytest.raises(ValueError, match="closed"):
        out.write(b"y")
