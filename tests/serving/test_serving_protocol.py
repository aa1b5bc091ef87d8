"""The wire format: arrays travel bit-exact with dtype and shape; whatever is not a message fails as one ProtocolError."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest

from cowvla.serving.protocol import ProtocolError, pack, unpack


def test_arrays_of_every_kind_round_trip_bit_exact():
    rng = np.random.default_rng(0)
    arrays = {"frames": rng.integers(0, 256, (2, 3, 8, 8, 3), dtype=np.uint8),
              "chunk": rng.standard_normal((2, 10, 7)).astype(np.float32),
              "state": rng.standard_normal((1, 5)), "steps": np.arange(4, dtype=np.int64)[::2],  # not contiguous
              "done": np.array([True, False]), "empty": np.zeros((0, 3), np.float32), "scalar": np.array(3.5)}
    message = unpack(pack({"type": "act", "nested": [{"x": arrays["chunk"]}], "count": np.int64(7), **arrays}))
    for name, array in arrays.items():
        assert message[name].dtype == array.dtype and message[name].shape == array.shape
        np.testing.assert_array_equal(message[name], array)
    np.testing.assert_array_equal(message["nested"][0]["x"], arrays["chunk"])
    assert message["count"] == 7 and message["frames"].flags.writeable


def _array(data: bytes, dtype: str, shape: list) -> bytes:
    return msgpack.packb({"type": "act", "images": {"__ndarray__": True, "data": data, "dtype": dtype, "shape": shape}})


@pytest.mark.parametrize("payload, says", [
    (b"\xc1\x00\x01", "not a msgpack message"),
    (msgpack.packb([1, 2, 3]), "a message is a msgpack map with a 'type' string; got list"),
    (msgpack.packb({"kind": "act"}), "with a 'type' string"),
    (_array(b"123", "|u1", [2, 2]), "array of shape [2, 2] and dtype uint8 needs 4 bytes; got 3"),
    (_array(b"12345678", "|O", [1]), "malformed array of dtype object"),
    (_array(b"", "|u1", [-1, 0]), "malformed array"),
    (_array("text", "|u1", [4]), "malformed array"),
    (msgpack.packb({"type": "act", "images": {"__ndarray__": True, "dtype": "|u1"}}), "expected data, dtype and shape"),
])
def test_what_is_not_a_message_is_one_protocol_error(payload, says):
    with pytest.raises(ProtocolError) as caught:
        unpack(payload)
    assert says in str(caught.value) and "\n" not in str(caught.value)


def test_object_arrays_are_never_sent():
    with pytest.raises(TypeError, match="cannot send a object array"):
        pack({"type": "act", "images": np.array([{"a": 1}], dtype=object)})
