"""Stand-ins for the node's parts' collaborators in the tests without DDS: a clock, a logger, a calibration."""
from __future__ import annotations

from dataclasses import dataclass, field


class FakeClock:
    """A monotonic clock (s) the test moves."""

    def __init__(self, t: float = 100.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


@dataclass
class FakeLogger:
    """Records what is logged, by level."""

    lines: dict[str, list[str]] = field(default_factory=lambda: {"info": [], "warning": [], "error": []})

    def info(self, text: str) -> None:
        self.lines["info"].append(text)

    def warning(self, text: str) -> None:
        self.lines["warning"].append(text)

    def error(self, text: str) -> None:
        self.lines["error"].append(text)


@dataclass
class FakeCalibration:
    """What the frame assembler asks of the calibration: whether the first inputs came, and the newest odometry."""

    first_inputs: bool = True
    newest_odom_ns: int | None = None
    has_camera: bool = True

    def missing_first_inputs(self) -> bool:
        return not self.first_inputs

    def odometry_behind(self, stamp_ns: int) -> bool:
        return self.has_camera and self.newest_odom_ns is not None and self.newest_odom_ns < stamp_ns
