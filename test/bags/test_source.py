"""Image header checks and strict / tolerant opening of sequences."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from stmot_ros.bags import BagError
from stmot_ros.bags.source import compressed_format, image_size, open_source

from .conftest import SeqFactory


def encoded(ext: str, w: int = 37, h: int = 21) -> bytes:
    ok, buf = cv2.imencode(ext, np.full((h, w, 3), 127, np.uint8))
    assert ok
    return buf.tobytes()


def test_image_size_reads_headers_and_checks_the_end() -> None:
    jpg, png = encoded(".jpg"), encoded(".png")
    assert image_size(jpg, "jpeg") == (37, 21) and image_size(png, "png") == (37, 21)
    assert image_size(memoryview(jpg), "jpeg") == (37, 21)
    progressive = cv2.imencode(".jpg", np.full((21, 37, 3), 9, np.uint8), [cv2.IMWRITE_JPEG_PROGRESSIVE, 1])[1]
    assert image_size(progressive.tobytes(), "jpeg") == (37, 21)  # SOF2
    with pytest.raises(ValueError, match="truncated JPEG .ends inside its headers"):
        image_size(jpg[:30], "jpeg")
    with pytest.raises(ValueError, match="truncated JPEG .no end-of-image"):
        image_size(jpg[:-10], "jpeg")
    with pytest.raises(ValueError, match="corrupt JPEG .bad marker at byte 2"):
        image_size(jpg[:2] + bytes(50) + jpg[52:], "jpeg")
    with pytest.raises(ValueError, match="not a JPEG"):
        image_size(png, "jpeg")
    with pytest.raises(ValueError, match="truncated PNG"):
        image_size(png[:-12], "png")
    with pytest.raises(ValueError, match="not a PNG"):
        image_size(jpg, "png")
    assert [compressed_format(e) for e in (".jpg", ".JPEG", ".png", ".bmp")] == ["jpeg", "jpeg", "png", None]


def test_strict_open_names_the_file(make_seq: SeqFactory) -> None:
    seq = make_seq()
    (seq / "det" / "det.txt").unlink()
    with pytest.raises(BagError, match=r"det\.txt: detection file is missing"):
        open_source(seq)
    with pytest.raises(BagError, match=r"det\.txt: detection file is missing"):
        open_source(seq, skip_bad_frames=True)


def test_tolerant_open_marks_frames(make_seq: SeqFactory) -> None:
    seq = make_seq(frames=5)
    gt = seq / "gt" / "gt.txt"
    gt.write_text(gt.read_text() + "2,1,5,5,5,5,1,-1,-1,-1\n")  # a repeated (frame, id)
    with pytest.raises(BagError, match=r"gt\.txt:11: repeated \(frame, id\) pair"):
        open_source(seq)
    src = open_source(seq, skip_bad_frames=True)
    assert list(src.bad_frames) == [2] and "gt.txt:11" in src.bad_frames[2]
    assert len(src.seq.ground_truth[3]) == 2 and len(src.seq.detections[2]) == 2
    (seq / "img1" / "000009.jpg").write_bytes(encoded(".jpg", 64, 48))
    src = open_source(seq, skip_bad_frames=True)
    assert any("beyond seqLength=5" in n for n in src.notes)


def test_tolerant_open_keeps_file_level_errors(make_seq: SeqFactory) -> None:
    seq = make_seq()
    ini = seq / "seqinfo.ini"
    ini.write_text(ini.read_text().replace("frameRate=25", "frameRate=fast"))
    with pytest.raises(BagError, match=r"seqinfo\.ini:\d+: frameRate='fast' is not a number"):
        open_source(seq)
    with pytest.raises(BagError, match=r"seqinfo\.ini: cannot read sequence info"):
        open_source(seq, skip_bad_frames=True)


def test_no_seqinfo_needs_a_frame_rate(make_seq: SeqFactory) -> None:
    seq = make_seq(seqinfo=False)
    for skip in (False, True):
        with pytest.raises(BagError, match=r"seqinfo\.ini: missing, and the bag's stamps need the frame rate"):
            open_source(seq, skip_bad_frames=skip)
    src = open_source(seq, default_frame_rate=12.5)
    assert src.seq.info.frame_rate == 12.5 and src.seq.info.length == 6 and not src.seq.info.frame_rate_assumed


def test_tolerant_open_without_seqinfo_names_a_bad_first_image(make_seq: SeqFactory) -> None:
    seq = make_seq(seqinfo=False)
    first = seq / "img1" / "000001.jpg"
    first.write_bytes(first.read_bytes()[:-50])
    with pytest.raises(BagError, match=r"000001\.jpg: truncated JPEG"):
        open_source(seq, skip_bad_frames=True, default_frame_rate=25.0)
