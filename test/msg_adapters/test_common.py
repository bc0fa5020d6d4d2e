"""Stamps and headers."""
from __future__ import annotations

import pytest

from msg_adapters.common import header, header_ns, split_ns, stamp_ns, time_msg
from msg_adapters.errors import AdapterError
from msg_adapters.factory import RosbagsFactory


def test_stamps() -> None:
    f = RosbagsFactory()
    t = time_msg(f, 1_420_070_400_123_456_789)
    assert (t.sec, t.nanosec) == (1_420_070_400, 123_456_789) and stamp_ns(t) == 1_420_070_400_123_456_789
    h = header(f, 5, "camera")
    assert header_ns(type("M", (), {"header": h})()) == 5 and h.frame_id == "camera"
    assert split_ns(0) == (0, 0) and split_ns(2**31 * 10**9 - 1) == (2**31 - 1, 999_999_999)
    assert split_ns(3.0) == (0, 3)  # type: ignore[arg-type]
    for bad in (-1, 2**31 * 10**9, 1.5, "x", True):
        with pytest.raises(AdapterError, match="stamp"):
            split_ns(bad)  # type: ignore[arg-type]
