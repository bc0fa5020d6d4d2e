"""benchmarks/convert_crcs.py: each variant writes the CRCs it names, and the shipped writer comes back."""
from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd
from mcap.stream_reader import StreamReader

import stmot_ros.bags.writer as bag_writer
from benchmarks import convert_crcs
from stmot_ros.bags.conversion import convert_sequence
from test.bags.conftest import write_sequence


def _crcs(bag: Path) -> tuple[set[int], int]:
    """The chunks' uncompressed CRCs and the data-section CRC of the bag's one MCAP file."""
    mcap_file, = bag.glob("*.mcap")
    with mcap_file.open("rb") as f:
        records = list(StreamReader(f, emit_chunks=True).records)
    return {r.uncompressed_crc for r in records if isinstance(r, Chunk)}, \
        next(r.data_section_crc for r in records if isinstance(r, DataEnd))


@pytest.mark.parametrize("name", list(convert_crcs.VARIANTS))
def test_each_variant_writes_the_crcs_it_names(tmp_path: Path, name: str, monkeypatch) -> None:
    seq = write_sequence(tmp_path / "data")
    monkeypatch.setattr(bag_writer, "Writer", convert_crcs.writer_with(convert_crcs.VARIANTS[name]))
    res = convert_sequence(seq, tmp_path / "out")
    chunk_crcs, data_crc = _crcs(res.bag)
    flags = convert_crcs.VARIANTS[name]
    assert (0 not in chunk_crcs) is flags["enable_crcs"]
    assert (data_crc != 0) is flags["enable_data_crcs"]
    with (next(res.bag.glob("*.mcap"))).open("rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) > 0


def test_the_measurement_times_every_variant_each_round_and_puts_the_shipped_writer_back(tmp_path: Path) -> None:
    seq = write_sequence(tmp_path / "data")
    shipped = bag_writer.Writer
    copies, runs = convert_crcs.measure(seq, repeats=2, workdir=tmp_path)
    assert bag_writer.Writer is shipped
    assert len(copies) == 2 and min(copies) > 0
    assert set(runs) == set(convert_crcs.VARIANTS)
    assert all(len(r) == 2 and min(w for w, _ in r) > 0 and min(c for _, c in r) > 0 for r in runs.values())
    assert not list(tmp_path.glob("bag-*")) and not list(tmp_path.glob("copy-*"))  # nothing left behind
