"""Field checks shared by encoding (refuse to send) and decoding (refuse to accept).

One set of checks serves both directions, so a value the station would not send is also one
it does not accept, and every refusal names the message, the field and the allowed range.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from typing import Any, TypeVar

from gcs.link.protocol.errors import FieldValueError, FrameError

_F32 = struct.Struct("<f")
_M = TypeVar("_M")


def check_uint(owner: str, name: str, value: object, bits: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{owner}.{name} = {value!r} must be an integer")
    hi = (1 << bits) - 1
    if not 0 <= value <= hi:
        raise ValueError(f"{owner}.{name} = {value!r} is outside the allowed range [0, {hi}]")
    return value


def to_float(owner: str, name: str, value: object) -> float:
    try:
        return float(value)  # type: ignore[arg-type]  # anything else raises, refused below
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} = {value!r} must be a number") from None


def check_f32(owner: str, name: str, value: object, *, allow_nan: bool) -> float:
    """A finite value that fits float32, or NaN where NaN means "not measured"."""
    v = to_float(owner, name, value)
    if math.isnan(v):
        if allow_nan:
            return v
        raise ValueError(f"{owner}.{name} = {value!r} must be finite")
    if math.isinf(v):
        allowed = "finite or NaN" if allow_nan else "finite"
        raise ValueError(f"{owner}.{name} = {value!r} must be {allowed}")
    try:
        _F32.pack(v)
    except OverflowError:
        raise ValueError(f"{owner}.{name} = {value!r} does not fit in float32") from None
    return v


def check_f64(owner: str, name: str, value: object) -> float:
    v = to_float(owner, name, value)
    if not math.isfinite(v):
        raise ValueError(f"{owner}.{name} = {value!r} must be finite")
    return v


def unpack_body(cls: type, body_struct: struct.Struct, body: bytes) -> tuple[Any, ...]:
    """Unpack a body, refusing a wrong length as frame damage."""
    if len(body) != body_struct.size:
        raise FrameError(f"{cls.__name__} body is {len(body)} bytes, expected {body_struct.size}")
    return body_struct.unpack(body)


def build_received(build: Callable[[], _M]) -> _M:
    """Run a decode-side constructor, reporting refused values as FieldValueError."""
    try:
        return build()
    except (ValueError, TypeError) as exc:
        raise FieldValueError(str(exc)) from exc
