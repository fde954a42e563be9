"""Limits on JSON from clients (REST bodies, websocket messages), checked before it is parsed.

Why before: Python's JSON parser recurses once per nesting level and turns a 300-digit integer
into an exact big int, so a body nested a thousand deep or a number as long as a page reaches
the handlers (and their error paths) as a RecursionError or an OverflowError: a 500, a dropped
websocket, a traceback in the log that costs the server process milliseconds. Every message
the station accepts is an object a few levels deep holding short numbers, so the limits below
are far above anything legitimate, and the check is linear in the text with no recursion.

What the parser lets through that no field can use is refused here too, naming the field:
``NaN``, ``Infinity`` and literals beyond a double's range (1e400 parses as inf), which would
pass a type check and come back as a 500 when an answer holding them is rendered; and strings
holding a lone UTF-16 surrogate (``"\\ud800"``), which cannot be encoded as UTF-8 and would fail
the same way. Both are only looked for when the text could hold them (an escape of a surrogate,
a bare ``NaN``/``Infinity``, an exponent of three digits), so a large ordinary body costs no walk.
:func:`refuse_unusable` applies the same rules to any parsed document (mission files in YAML).

:func:`check` returns the parsed value or raises :class:`JsonRefused` naming what is wrong in the
API's one error shape (``field``, ``value``, ``msg``); ``kind`` tells a websocket which close
code fits (``malformed`` 1007, ``limit`` 1008).
"""

from __future__ import annotations

import json
import math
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
#: text that may parse into a value no field can take: an escaped surrogate, a bare NaN or
#: Infinity, an exponent large enough to overflow a double (with at most 40 digits before it)
_MAYBE_SURROGATE = re.compile(r"\\u[dD][89a-fA-F]")
_MAYBE_NOT_FINITE = re.compile(r"NaN|Infinity|[eE][-+]?[0-9]{3}")
_SURROGATE = re.compile("[\ud800-\udfff]")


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


def _shown(s: str, limit: int = 80) -> str:
    """``s`` as it can be shown back (surrogates written as escapes), cut to ``limit``."""
    return s[:limit].encode("utf-8", "backslashreplace").decode("utf-8")


def _join(path: str, key) -> str:
    if isinstance(key, int) and not isinstance(key, bool):
        return f"{path}[{key}]" if path else f"[{key}]"
    key = _shown(str(key), 40)
    return f"{path}.{key}" if path else key


def refuse_unusable(value, where: str = "body") -> None:
    """Raise :class:`JsonRefused` for the first number that is not finite or string (value or
    key) holding a lone surrogate in ``value``, in document order, naming its path
    (``steps[2].duration_s``; ``where`` for the document itself). Iterative: the depth is
    bounded before, but a walk must not be what recursion limits catch."""
    stack = [("", value)]
    while stack:
        path, v = stack.pop()
        field = path or where
        if isinstance(v, float):
            if not math.isfinite(v):
                raise JsonRefused(field, str(v), f"{field} = {v}: only finite numbers are allowed (no NaN, "
                                  f"Infinity or literal beyond ±1.8e308)", "limit")
        elif isinstance(v, str):
            if _SURROGATE.search(v):
                raise JsonRefused(field, _shown(v), f"{field} holds a lone UTF-16 surrogate: strings must "
                                  f"be valid Unicode (UTF-8)", "malformed")
        elif isinstance(v, dict):
            items = list(v.items())
            for k, _ in items:
                if isinstance(k, str) and _SURROGATE.search(k):
                    raise JsonRefused(_join(path, k) or where, _shown(k), f"the key {_shown(k)!r} in {field} "
                                      f"holds a lone UTF-16 surrogate: strings must be valid Unicode (UTF-8)",
                                      "malformed")
            stack.extend((_join(path, k), x) for k, x in reversed(items))
        elif isinstance(v, (list, tuple)):
            stack.extend((_join(path, i), x) for i, x in reversed(list(enumerate(v))))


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
    if _MAYBE_NOT_FINITE.search(bare) or _MAYBE_SURROGATE.search(text):
        refuse_unusable(value, where)
    if want_object and not isinstance(value, dict):
        raise JsonRefused(where, type(value).__name__, f"{where} must be a JSON object, "
                          f"not {'null' if value is None else type(value).__name__}", "malformed")
    return value
