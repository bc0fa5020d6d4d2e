"""What a playback reports: :class:`PlayReport` (the summary ``stmot replay`` prints, and its JSON) and
:class:`Progress`, the progress bar with the real-time factor."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tabulate import tabulate

BAR_REFRESH_S = 0.25  # seconds: shortest interval between two updates of the real-time factor on the bar


@dataclass
class PlayReport:
    """What a playback did. ``published`` is keyed by the published (remapped) topic name."""

    bag: Path
    published: dict[str, int]
    types: dict[str, str]
    recorded: dict[str, int] = field(default_factory=dict)
    record_path: Path | None = None
    wall_s: float = 0.0
    bag_s: float = 0.0
    loops: int = 0
    frames: int = 0
    clock_published: int = 0
    interrupted: bool = False
    skipped: dict[str, str] = field(default_factory=dict)   # topic -> why it was not played
    # lockstep: header stamp (sec, nanosec) of each frame -> system time (ns) its first message was published,
    # the clock of a recording's receive log times (so that latency = log time - this)
    frame_sent_ns: dict[tuple[int, int], int] = field(default_factory=dict)
    # frames of the frame topic (the lockstep topic, else /camera/image_raw[/compressed] when the bag has it) in
    # the passes begun (None: the bag has none), and those played (lockstep: outputs received; else published)
    frames_expected: int | None = None
    frames_played: int = 0
    incomplete_reason: str | None = None  # why the playback did not finish (None: it did)

    @property
    def complete(self) -> bool:
        """Whether every pass played to its end (and, with lockstep, every frame's output arrived)."""
        return self.incomplete_reason is None

    def progress_text(self) -> str:
        """How far the playback got: ``12 of 30 frames``, or ``57 messages`` when the bag has no frame topic."""
        expected = self.frames_expected
        return f"{self.frames_played} of {expected} frames" if expected is not None else \
            f"{sum(self.published.values())} messages"

    @property
    def rtf(self) -> float:
        """Real-time factor: bag time played per wall-clock second."""
        return self.bag_s / self.wall_s if self.wall_s > 0 else 0.0

    def summary(self) -> str:
        """A plain-text table of the playback: per topic, and totals."""
        topics = list(self.published) + [t for t in self.recorded if t not in self.published]
        rows = [(t, self.types.get(t, "?"), self.published.get(t, 0), self.recorded.get(t, "-")) for t in topics]
        lines = [tabulate(rows, headers=("topic", "type", "published", "recorded"), tablefmt="plain",
                          colalign=("left", "left", "right", "right"), disable_numparse=True)]
        state = "interrupted" if self.interrupted else "done"
        lines.append(f"{state}: {sum(self.published.values())} messages in {self.wall_s:.2f} s wall, "
                     f"{self.bag_s:.2f} s of bag time, real-time factor {self.rtf:.2f}, {self.loops} pass(es)"
                     + (f", {self.frames} lockstep frames" if self.frames else "")
                     + (f", {self.clock_published} /clock messages" if self.clock_published else ""))
        lines += [f"skipped {t}: {why}" for t, why in self.skipped.items()]
        if self.record_path is not None:
            lines.append(f"recorded {sum(self.recorded.values())} messages into {self.record_path}"
                         + ("" if self.complete else f", marked incomplete ({self.incomplete_reason})"))
        return "\n".join(lines)

    def to_json(self) -> dict[str, Any]:
        return {"bag": str(self.bag), "published": dict(self.published), "types": dict(self.types),
                "recorded": dict(self.recorded), "record_path": str(self.record_path) if self.record_path else None,
                "wall_s": self.wall_s, "bag_s": self.bag_s, "rtf": self.rtf, "loops": self.loops,
                "frames": self.frames, "clock_published": self.clock_published, "interrupted": self.interrupted,
                "skipped": dict(self.skipped), "complete": self.complete, "incomplete_reason": self.incomplete_reason,
                "frames_expected": self.frames_expected, "frames_played": self.frames_played}


class Progress:
    """A tqdm progress bar on stderr, counting messages, with the real-time factor as its postfix (refreshed at
    most every ``BAR_REFRESH_S``, as formatting it for every message would cost more than the message)."""

    def __init__(self, total: int | None, desc: str) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=total, unit="msg", desc=desc, dynamic_ncols=True, leave=False)
        self.shown_s = 0.0  # monotonic s of the last postfix update

    def restart(self) -> None:
        """A new pass: the next message shows the real-time factor at once."""
        self.shown_s = 0.0

    def update(self, now_s: float, played_s: float, elapsed_s: float) -> None:
        """One message more; ``played_s`` of bag time in ``elapsed_s`` of wall time so far."""
        self.bar.update()
        if now_s - self.shown_s > BAR_REFRESH_S:
            self.bar.set_postfix_str(f"rtf {played_s / max(elapsed_s, 1e-9):.2f}", refresh=False)
            self.shown_s = now_s

    def close(self) -> None:
        self.bar.close()
