"""Limits on JSON from clients (REST bodies, websocket messages), checked before it is parsed.

Why before: Python's JSON parser recurses once per nesting level and turns a 300-digit integer
into an exact big int, so a body nested a thousand deep or a number as long as a page reaches
the handlers (and their error paths) as a RecursionError or an OverflowError: a 500, a dropped
websocket, a traceback in the log that costs the server process milliseconds. Every message
the station accepts is an object a few levels deep holding short numbers, so the limits below
are far above anything legitimate, and the check is linear in the text with no recursion.

:func:`check` returns the parsed value or raises :class:`JsonRefused` naming what is wrong in the
API's one error shape (``field``, ``value``, ``msg``); ``kind`` tells a websocket which close
code fits (``malformed`` 1007, ``limit`` 1008).
"""

from __future__ import annotations

import json
import re
from itertools import accumulate

#: Deepest nesting of objects and arrays accepted (the deepest real message has 3 levels).
MAX_DEPTH = 32
#: Longest number literal accepted, in characters (a double's shortest repr is at most 24).
MAX_NUMBER_CHARS = 40

_STRING = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"', re.S)  # the unrolled form: no backtracking
_NOT_BRACKET = re.compile(r"[^\[\]{}]+")
_STEP = {"[": 1, "{": 1, "]": -1, "}": -1}
_NUMBER = re.compile(rf"[-+0-9.eE]{{{MAX_NUMBER_CHARS + 1},}}")


class JsonRefused(ValueError):
    def __init__(self, field: str, value, msg: str, kind: str):
        super().__init__(msg)
        self.field, self.value, self.msg, self.kind = field, value, msg, kind


def _depth(bare: str) -> int:
    """Deepest bracket nesting of text whose strings are emptied, without recursion (and,
    for the common shallow body, without looking at each bracket)."""
    if bare.count("[") + bare.count("{") <= MAX_DEPTH:
        return MAX_DEPTH if "[" in bare or "{" in bare else 0  # cannot be deeper than allowed
    brackets = _NOT_BRACKET.sub("", bare)
    return max(accumulate(map(_STEP.__getitem__, brackets)), default=0)


def check(text: str, where: str = "body", *, want_object: bool = True):
    """``text`` parsed, if it is JSON within the limits (an object when ``want_object``)."""
    bare = _STRING.sub('""', text)
    d = _depth(bare)
    if d > MAX_DEPTH:
        raise JsonRefused(where, f"nested {d} deep", f"{where} is nested {d} levels deep; at most "
                          f"{MAX_DEPTH} are allowed", "limit")
    m = _NUMBER.search(bare)
    if m is not None:
        raise JsonRefused(where, m.group()[:20] + "...", f"{where} holds a number {len(m.group())} "
                          f"characters long; at most {MAX_NUMBER_CHARS} are allowed", "limit")
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise JsonRefused(where, text[:80], f"invalid JSON at line {exc.lineno} column {exc.colno}: "
                          f"{exc.msg}", "malformed") from None
    if want_object and not isinstance(value, dict):
        raise JsonRefused(where, type(value).__name__, f"{where} must be a JSON object, "
                          f"not {'null' if value is None else type(value).__name__}", "malformed")
    return value
