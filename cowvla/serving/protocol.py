"""The wire format of ``cowvla serve``: msgpack maps, numpy arrays as raw bytes with dtype and shape.

As in openpi's ``msgpack_numpy``, an array travels as ``{"__ndarray__": True, "data": bytes,
"dtype": str, "shape": [..]}``, so frames cost their bytes and nothing more. Only bool, integer
and float arrays travel, and an array's bytes must match its dtype and shape, so whatever a
client sends unpacks to plain values and arrays or fails as one `ProtocolError`.

The conversation (every message a map with ``type``):

- on connect the server sends ``metadata`` (see `cowvla.serving.served.ServedPolicy.metadata`);
- ``{"type": "reset", "instructions": [str, ...]}`` starts one episode per instruction and is
  answered ``{"type": "reset", "episodes": B}``;
- ``{"type": "act", "images": uint8 (B, V, H, W, 3), "state": float (B, D)}`` (``state`` only for
  a policy that reads one, ``images`` only for one that sees views) is answered
  ``{"type": "actions", "actions": float32 (B, n, action_dim), "steps": int}``: the next n actions
  of every episode and the policy's step count in the episode, this chunk included;
- anything the server cannot take is answered ``{"type": "error", "message": str}`` (one line),
  and the connection stays open.
"""

from __future__ import annotations

import math
from typing import Any

import msgpack
import numpy as np

ARRAY_KEY = "__ndarray__"
ARRAY_KINDS = "biuf"  # bool, signed and unsigned integers, floats


class ProtocolError(ValueError):
    """A message that does not follow the wire format; its text is the error reply."""


def _pack_array(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind not in ARRAY_KINDS:
            raise TypeError(f"cannot send a {obj.dtype} array; expected bool, integer or float")
        return {ARRAY_KEY: True, "data": np.ascontiguousarray(obj).tobytes(), "dtype": obj.dtype.str,
                "shape": list(obj.shape)}
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot pack a {type(obj).__name__}")


def _unpack_array(obj: dict) -> Any:
    if ARRAY_KEY not in obj:
        return obj
    try:
        dtype, shape, data = np.dtype(obj["dtype"]), [int(n) for n in obj["shape"]], obj["data"]
    except (KeyError, TypeError, ValueError) as exc:
        raise ProtocolError(f"malformed array ({type(exc).__name__}: {exc}); expected data, dtype and shape") from None
    if dtype.kind not in ARRAY_KINDS or not isinstance(data, bytes) or min(shape, default=0) < 0:
        raise ProtocolError(f"malformed array of dtype {dtype} and shape {shape}; expected bytes of a bool, "
                            "integer or float array")
    if len(data) != math.prod(shape) * dtype.itemsize:
        raise ProtocolError(f"array of shape {shape} and dtype {dtype} needs {math.prod(shape) * dtype.itemsize} bytes; "
                            f"got {len(data)}")
    return np.frombuffer(data, dtype).reshape(shape).copy()  # writable, owned by the receiver


def pack(message: dict) -> bytes:
    """One message as msgpack bytes."""
    return msgpack.packb(message, default=_pack_array)


def unpack(payload: bytes) -> dict:
    """The message in ``payload``; `ProtocolError` when it is not one."""
    try:
        message = msgpack.unpackb(payload, object_hook=_unpack_array)
    except ProtocolError:
        raise
    except Exception as exc:  # msgpack signals bad bytes with several exception types
        raise ProtocolError(f"not a msgpack message ({type(exc).__name__}: {exc})") from None
    if not isinstance(message, dict) or not isinstance(message.get("type"), str):
        raise ProtocolError(f"a message is a msgpack map with a 'type' string; got {type(message).__name__}")
    return message
