"""What the MCAP CRCs cost a conversion (benchmark, not a test).

    .venv/bin/python benchmarks/convert_crcs.py [SEQUENCE ...] [--repeats 7] [--workdir DIR]

For each MOTChallenge sequence (default TUD-Stadtmitte and ADL-Rundle-6 of ``STMOT_MOT15`` or ../shared/mot15),
after one warm-up of each, ``--repeats`` interleaved rounds of: a plain copy of the images (``shutil.copy`` per
file, as ``stmot convert --bench`` does), then a default-mode conversion with each of three writers: the
shipped one (chunk CRCs and the data-section CRC), chunk CRCs only, and no CRCs, with large buffers from the
heap as the ``stmot`` command has them (:func:`stmot_ros.runtime.reuse_large_buffers`). The bag writer's ``mcap``
``Writer`` is given the variant's ``enable_crcs`` / ``enable_data_crcs``; nothing else changes. Printed per
variant: median wall and CPU seconds of the conversion, the CPU time against the shipped writer's (the CRCs'
share of the work: the disk's noise does not enter it), and the copy's wall time over the conversion's.
"""
from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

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

VARIANTS: dict[str, dict[str, bool]] = {
    "chunk + data CRCs (shipped)": {"enable_crcs": True, "enable_data_crcs": True},
    "chunk CRCs only": {"enable_crcs": True, "enable_data_crcs": False},
    "no CRCs": {"enable_crcs": False, "enable_data_crcs": False},
}


def writer_with(flags: dict[str, bool]) -> Any:
    """The ``mcap`` ``Writer`` with ``flags`` in place of the CRC arguments the bag writer passes."""
    def make(*args: Any, **kwargs: Any) -> mcap.writer.Writer:
        return mcap.writer.Writer(*args, **{**kwargs, **flags})
    return make


def measure(seq: Path, repeats: int, workdir: Path) -> tuple[list[float], dict[str, list[tuple[float, float]]]]:
    """The copy's wall seconds per round, and per variant (wall, CPU) seconds of each conversion."""
    shipped = bag_writer.Writer
    source = MOTSequence.open(seq)
    copies: list[float] = []
    runs: dict[str, list[tuple[float, float]]] = {name: [] for name in VARIANTS}
    try:
        for r in range(repeats + 1):  # round 0 warms the page cache and the imports
            seconds, _ = copy_images(source, workdir / f"copy-{r}")
            if r:
                copies.append(seconds)
            for k, (name, flags) in enumerate(VARIANTS.items()):
                bag_writer.Writer = writer_with(flags)
                wall, cpu = time.perf_counter(), time.process_time()
                res = convert_sequence(seq, workdir, bag_name=f"bag-{r}-{k}")
                wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
                shutil.rmtree(res.bag)
                if r:
                    runs[name].append((wall, cpu))
    finally:
        bag_writer.Writer = shipped
    return copies, runs


def run(args: argparse.Namespace) -> int:
    reuse_large_buffers()  # as the stmot command runs
    seqs = args.sequences or [default_mot15() / s for s in ("TUD-Stadtmitte", "ADL-Rundle-6")]
    with tempfile.TemporaryDirectory(prefix=".stmot-crcs-", dir=args.workdir) as work:
        for seq in seqs:
            copies, runs = measure(Path(seq), args.repeats, Path(work))
            copy = statistics.median(copies)
            shipped_cpu = statistics.median(c for _, c in runs[next(iter(VARIANTS))])
            for name, r in runs.items():
                wall, cpu = statistics.median(w for w, _ in r), statistics.median(c for _, c in r)
                print(f"{Path(seq).name:16s} {name:28s} wall {wall * 1e3:7.1f} ms  CPU {cpu * 1e3:7.1f} ms "
                      f"({cpu / shipped_cpu:.2f} of shipped)  copy / conversion {copy / wall:.2f}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sequences", nargs="*", type=Path, help="MOTChallenge sequence folders")
    ap.add_argument("--repeats", type=int, default=7, help="interleaved timed rounds (default 7)")
    ap.add_argument("--workdir", type=Path, default=None, help="folder the copies and bags are written in "
                                                                "(default: the system's temporary folder)")
    args = ap.parse_args(argv)
    return exit_code("convert_crcs", lambda: run(args))


if __name__ == "__main__":
    sys.exit(main())
