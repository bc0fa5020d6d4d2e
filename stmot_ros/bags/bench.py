"""Conversion throughput beside a plain copy of the same image files (the physical limit for passthrough).

For one sequence, each round (after one warm-up round that is not counted) times, in this order, on the same
disk (everything under ``workdir``):

1. ``copy``: ``shutil.copy`` of every image file into an empty folder;
2. ``default``: :func:`~stmot_ros.bags.conversion.convert_sequence` with the default options (passthrough);
3. ``raw``: the same with ``raw=True`` (decode + ``bgr8``).

Outputs are deleted after each step (not timed). Figures are medians over the rounds. Page cache: the
warm-up round reads every input once, so all steps read from memory and write through the page cache (no
``fsync``), as a copy does.
"""
from __future__ import annotations

import shutil
import statistics
import tempfile
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from stmot_ros.bags.conversion import ConvertOptions, convert_sequence
from stmot_ros.bags.errors import BagError
from stmot_ros.mot15 import MOTSequence


@dataclass(frozen=True)
class ModeFigures:
    """Median wall time (s) of one step and what it moved: frames, bytes read (images), bytes written."""

    seconds: float
    frames: int
    image_bytes: int
    written_bytes: int

    @property
    def fps(self) -> float:
        return self.frames / self.seconds

    @property
    def mb_per_s(self) -> float:
        """Written MB per second (10^6 bytes)."""
        return self.written_bytes / 1e6 / self.seconds

    @property
    def image_mb_per_s(self) -> float:
        """Source image MB per second."""
        return self.image_bytes / 1e6 / self.seconds


@dataclass(frozen=True)
class ConvertBench:
    sequence: str
    width: int
    height: int
    rounds: int
    copy: ModeFigures
    default: ModeFigures
    raw: ModeFigures | None

    @property
    def default_vs_copy(self) -> float:
        """Copy time / default conversion time (1.0 = as fast as the copy)."""
        return self.copy.seconds / self.default.seconds

    def to_json(self) -> dict[str, object]:
        out: dict[str, object] = {"sequence": self.sequence, "size": f"{self.width}x{self.height}",
                                  "rounds": self.rounds, "default_vs_copy": round(self.default_vs_copy, 3)}
        for name in ("copy", "default", "raw"):
            m = getattr(self, name)
            if m is not None:
                out[name] = {**asdict(m), "fps": round(m.fps, 1), "mb_per_s": round(m.mb_per_s, 1),
                             "image_mb_per_s": round(m.image_mb_per_s, 1)}
        return out


def copy_images(seq: MOTSequence, dst: Path) -> tuple[float, int]:
    """Wall seconds to ``shutil.copy`` every image of ``seq`` into the new folder ``dst`` (removed after), and
    the bytes copied."""
    dst.mkdir()
    paths = [seq.image_path(k) for k in seq.frames()]
    t = time.perf_counter()
    for p in paths:
        shutil.copy(p, dst)
    seconds = time.perf_counter() - t
    size = sum(f.stat().st_size for f in dst.iterdir())
    shutil.rmtree(dst)
    return seconds, size


def bench_convert(path: Path | str, *, rounds: int = 5, raw: bool = True, workdir: Path | str | None = None,
                  options: ConvertOptions = ConvertOptions()) -> ConvertBench:
    """Measure copy, default and (``raw``) raw conversion of the sequence at ``path``; see the module doc."""
    if rounds < 1:
        raise BagError(f"rounds={rounds}: must be >= 1")
    seq = MOTSequence.open(path)
    base = Path(tempfile.mkdtemp(prefix=".stmot-bench-", dir=workdir))
    opts = {"default": replace(options, raw=False, overwrite=False), "raw": replace(options, raw=True, overwrite=False)}
    times: dict[str, list[float]] = {"copy": [], "default": [], "raw": []}
    moved: dict[str, tuple[int, int, int]] = {}
    try:
        for r in range(rounds + 1):
            seconds, size = copy_images(seq, base / f"copy-{r}")
            moved["copy"] = (len(seq.frames()), size, size)
            if r:
                times["copy"].append(seconds)
            for mode in ("default", "raw") if raw else ("default",):
                t = time.perf_counter()
                res = convert_sequence(path, base, opts[mode], bag_name=f"{mode}-{r}")
                seconds = time.perf_counter() - t
                moved[mode] = (res.frames, res.image_bytes, res.bag_bytes)
                shutil.rmtree(res.bag)
                if r:
                    times[mode].append(seconds)
    finally:
        shutil.rmtree(base, ignore_errors=True)

    def figures(mode: str) -> ModeFigures:
        return ModeFigures(statistics.median(times[mode]), *moved[mode])

    return ConvertBench(seq.info.name, seq.info.width, seq.info.height, rounds, figures("copy"),
                        figures("default"), figures("raw") if raw else None)
