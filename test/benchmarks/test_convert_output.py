"""benchmarks/convert_output.py: each variant writes the CRCs and uses the output it names, and the shipped
writer comes back."""
from __future__ import annotations

import io
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd
from mcap.stream_reader import StreamReader

import stmot_ros.bags.writer as bag_writer
from benchmarks import convert_output
from stmot_ros.bags.conversion import convert_sequence
from stmot_ros.bags.write_behind import WriteBehindFile
from test.bags.conftest import write_sequence


def _crcs(bag: Path) -> tuple[set[int], int]:
    """The chunks' uncompressed CRCs and the data-section CRC of the bag's one MCAP file."""
    mcap_file, = bag.glob("*.mcap")
    with mcap_file.open("rb") as f:
        records = list(StreamReader(f, emit_chunks=True).records)
    return {r.uncompressed_crc for r in records if isinstance(r, Chunk)}, \
        next(r.data_section_crc for r in records if isinstance(r, DataEnd))


def test_the_first_variant_is_the_shipped_writer(tmp_path: Path) -> None:
    """The ratios are against the first variant: it must be what the bag writer does."""
    first = next(iter(convert_output.VARIANTS.values()))
    assert first == convert_output.Variant(enable_crcs=True, enable_data_crcs=False, write_behind=True)
    with bag_writer._open_output(tmp_path / "f") as out:
        assert isinstance(out, WriteBehindFile)
        writer = bag_writer.mcap_writer(out)  # type: ignore[arg-type]
        writer.start(profile="ros2")
        writer.finish()
    data_crc = next(r.data_section_crc for r in StreamReader(io.BytesIO((tmp_path / "f").read_bytes())).records
                    if isinstance(r, DataEnd))
    assert data_crc == 0


@pytest.mark.parametrize("name", list(convert_output.VARIANTS))
def test_each_variant_writes_the_crcs_and_uses_the_output_it_names(tmp_path: Path, name: str, monkeypatch) -> None:
    seq = write_sequence(tmp_path / "data")
    variant = convert_output.VARIANTS[name]
    outputs: list[object] = []
    opener = convert_output.opener_with(variant, bag_writer._open_output)
    monkeypatch.setattr(bag_writer, "Writer", convert_output.writer_with(variant))
    monkeypatch.setattr(bag_writer, "_open_output", lambda path: outputs.append(opener(path)) or outputs[-1])
    res = convert_sequence(seq, tmp_path / "out")
    chunk_crcs, data_crc = _crcs(res.bag)
    assert (0 not in chunk_crcs) is variant.enable_crcs
    assert (data_crc != 0) is variant.enable_data_crcs
    assert [isinstance(o, WriteBehindFile) for o in outputs] == [variant.write_behind]
    with (next(res.bag.glob("*.mcap"))).open("rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) > 0


def test_the_measurement_times_every_variant_each_round_and_puts_the_shipped_writer_back(tmp_path: Path) -> None:
    seq = write_sequence(tmp_path / "data")
    shipped = bag_writer.Writer, bag_writer._open_output
    copies, runs = convert_output.measure(seq, repeats=2, workdir=tmp_path)
    assert (bag_writer.Writer, bag_writer._open_output) == shipped
    assert len(copies) == 2 and min(copies) > 0
    assert set(runs) == set(convert_output.VARIANTS)
    assert all(len(r) == 2 and min(w for w, _ in r) > 0 and min(c for _, c in r) > 0 for r in runs.values())
    assert not list(tmp_path.glob("bag-*")) and not list(tmp_path.glob("copy-*"))  # nothing left behind
