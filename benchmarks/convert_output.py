"""What the MCAP CRCs and the write-behind thread do to a conversion (benchmark, not a test).

    .venv/bin/python benchmarks/convert_output.py [SEQUENCE ...] [--repeats 7] [--workdir DIR]

For each MOTChallenge sequence (default TUD-Stadtmitte and ADL-Rundle-6 of ``STMOT_MOT15`` or ../shared/mot15),
after one warm-up of each, ``--repeats`` interleaved rounds of: a plain copy of the images (``shutil.copy`` per
file, as ``stmot convert --bench`` does), then a default-mode conversion with each writer variant: the CRCs
(chunk CRCs only, as shipped; chunk and data-section CRCs, as before 2026-12-18; none) and the output (the
shipped :class:`~stmot_ros.bags.write_behind.WriteBehindFile`, or the buffered file written by the caller),
with large buffers from the heap as the ``stmot`` command has them (:func:`stmot_ros.runtime.reuse_large_buffers`).
The bag writer's ``mcap`` ``Writer`` is given the variant's ``enable_crcs`` / ``enable_data_crcs`` and its
output opener the variant's file; nothing else changes. Printed per variant: median wall and CPU seconds of the
conversion (the CPU time includes the write-behind thread's), the wall time against the shipped writer's, and
the copy's wall time over the conversion's.
"""
from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import mcap.writer  # noqa: E402

import stmot_ros.bags.writer as bag_writer  # noqa: E402
from benchmarks.outputs import exit_code  # noqa: E402
from stmot_ros.bags.bench import copy_images  # noqa: E402
from stmot_ros.bags.conversion import convert_sequence  # noqa: E402
from stmot_ros.cli import default_mot15  # noqa: E402
from stmot_ros.mot15 import MOTSequence  # noqa: E402
from stmot_ros.runtime import reuse_large_buffers  # noqa: E402


@dataclass(frozen=True)
class Variant:
    enable_crcs: bool       # a CRC per chunk
    enable_data_crcs: bool  # the data-section CRC
    write_behind: bool      # the MCAP file written by the background thread


VARIANTS: dict[str, Variant] = {
    "chunk CRCs, write-behind (shipped)": Variant(True, False, True),
    "chunk CRCs, plain file": Variant(True, False, False),
    "chunk + data CRCs, write-behind": Variant(True, True, True),
    "chunk + data CRCs, plain file": Variant(True, True, False),
    "no CRCs, write-behind": Variant(False, False, True),
}


def writer_with(variant: Variant) -> Any:
    """The ``mcap`` ``Writer`` with the variant's CRC arguments in place of those the bag writer passes."""
    def make(*args: Any, **kwargs: Any) -> mcap.writer.Writer:
        return mcap.writer.Writer(*args, **{**kwargs, "enable_crcs": variant.enable_crcs,
                                            "enable_data_crcs": variant.enable_data_crcs})
    return make


def opener_with(variant: Variant, shipped: Any) -> Any:
    """The bag writer's output opener for the variant: the shipped one, or the plain buffered file."""
    def plain(path: Path) -> IO[bytes]:
        return path.open("xb")
    return shipped if variant.write_behind else plain


def measure(seq: Path, repeats: int, workdir: Path) -> tuple[list[float], dict[str, list[tuple[float, float]]]]:
    """The copy's wall seconds per round, and per variant (wall, CPU) seconds of each conversion."""
    shipped_writer, shipped_open = bag_writer.Writer, bag_writer._open_output
    source = MOTSequence.open(seq)
    copies: list[float] = []
    runs: dict[str, list[tuple[float, float]]] = {name: [] for name in VARIANTS}
    try:
        for r in range(repeats + 1):  # round 0 warms the page cache and the imports
            seconds, _ = copy_images(source, workdir / f"copy-{r}")
            if r:
                copies.append(seconds)
            for k, (name, variant) in enumerate(VARIANTS.items()):
                bag_writer.Writer = writer_with(variant)
                bag_writer._open_output = opener_with(variant, shipped_open)
                wall, cpu = time.perf_counter(), time.process_time()
                res = convert_sequence(seq, workdir, bag_name=f"bag-{r}-{k}")
                wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
                shutil.rmtree(res.bag)
                if r:
                    runs[name].append((wall, cpu))
    finally:
        bag_writer.Writer, bag_writer._open_output = shipped_writer, shipped_open
    return copies, runs


def run(args: argparse.Namespace) -> int:
    reuse_large_buffers()  # as the stmot command runs
    seqs = args.sequences or [default_mot15() / s for s in ("TUD-Stadtmitte", "ADL-Rundle-6")]
    with tempfile.TemporaryDirectory(prefix=".stmot-output-", dir=args.workdir) as work:
        for seq in seqs:
            copies, runs = measure(Path(seq), args.repeats, Path(work))
            copy = statistics.median(copies)
            shipped = statistics.median(w for w, _ in runs[next(iter(VARIANTS))])
            for name, r in runs.items():
                wall, cpu = statistics.median(w for w, _ in r), statistics.median(c for _, c in r)
                print(f"{Path(seq).name:16s} {name:36s} wall {wall * 1e3:7.1f} ms ({wall / shipped:.2f} of shipped)"
                      f"  CPU {cpu * 1e3:7.1f} ms  copy / conversion {copy / wall:.2f}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sequences", nargs="*", type=Path, help="MOTChallenge sequence folders")
    ap.add_argument("--repeats", type=int, default=7, help="interleaved timed rounds (default 7)")
    ap.add_argument("--workdir", type=Path, default=None, help="folder the copies and bags are written in "
                                                                "(default: the system's temporary folder)")
    args = ap.parse_args(argv)
    return exit_code("convert_output", lambda: run(args))


if __name__ == "__main__":
    sys.exit(main())
