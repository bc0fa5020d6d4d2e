"""CompressedImage and Image."""
from __future__ import annotations

import numpy as np
import pytest

from msg_adapters.errors import AdapterError
from msg_adapters.factory import RosbagsFactory
from msg_adapters.images import (
    COMPRESSED_IMAGE,
    IMAGE,
    bgr8_image,
    compressed_image,
    compressed_image_bytes,
    image_to_bgr,
)
from msg_adapters.typestore import typestore


def test_compressed_passthrough() -> None:
    f = RosbagsFactory()
    data = bytes(range(256)) * 3
    msg = compressed_image(f, 5, "camera", data)
    assert msg.format == "jpeg" and compressed_image_bytes(msg) == data
    back = typestore().deserialize_cdr(typestore().serialize_cdr(msg, COMPRESSED_IMAGE), COMPRESSED_IMAGE)
    assert compressed_image_bytes(back) == data
    with pytest.raises(AdapterError, match="empty"):
        compressed_image(f, 5, "camera", b"")


def test_bgr8_round_trip_and_other_encodings() -> None:
    f = RosbagsFactory()
    img = np.random.default_rng(0).integers(0, 255, (4, 5, 3), dtype=np.uint8)
    msg = bgr8_image(f, 5, "camera", img)
    assert (msg.height, msg.width, msg.step, msg.encoding, msg.is_bigendian) == (4, 5, 15, "bgr8", 0)
    back = typestore().deserialize_cdr(typestore().serialize_cdr(msg, IMAGE), IMAGE)
    out = image_to_bgr(back)
    assert np.array_equal(out, img) and out is not img
    padded = np.zeros((4, 16), np.uint8)  # rgb8 rows with 1 byte of padding (step 16)
    padded[:, :15] = img[:, :, ::-1].reshape(4, 15)
    msg = f.new(IMAGE, header=msg.header, height=4, width=5, encoding="rgb8", is_bigendian=0, step=16,
                data=padded.reshape(-1))
    assert np.array_equal(image_to_bgr(msg), img)
    mono = f.new(IMAGE, header=msg.header, height=1, width=2, encoding="mono8", is_bigendian=0, step=2,
                 data=np.array([3, 9], np.uint8))
    assert image_to_bgr(mono).tolist() == [[[3, 3, 3], [9, 9, 9]]]
    for bad in (np.zeros((2, 2), np.uint8), np.zeros((2, 2, 3), np.float32)):
        with pytest.raises(AdapterError, match="uint8"):
            bgr8_image(f, 5, "camera", bad)
    mono.encoding = "bayer_rggb8"
    with pytest.raises(AdapterError, match="supported are"):
        image_to_bgr(mono)
