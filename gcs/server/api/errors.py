"""One shape for every refused request: 422 ``{"detail": [{"field", "value", "msg"}]}``.

Range errors from the domain (gains, set-points, disturbances) and type errors from request
parsing both end here, so a client shows every problem the same way. Refusing costs nothing:
the handler runs before any state changes, and the loop is a separate task.
"""

from __future__ import annotations

import math

from fastapi import Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from sim.errors import RangeError


def _json_safe(v, depth: int = 0):
    """``v`` as JSON can carry it, cut short below a few levels (a refused value is shown to
    help, and must never cost a deep recursion); a lone surrogate in a string is shown as its
    escape, since it cannot be encoded and the answer would fail as a 500."""
    if isinstance(v, str):
        return v.encode("utf-8", "backslashreplace").decode("utf-8")
    if depth > 8 and isinstance(v, (list, tuple, dict)):
        return "..."
    if isinstance(v, int) and not isinstance(v, bool) and v.bit_length() > 128:
        return f"an integer of {v.bit_length()} bits"
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    if isinstance(v, (bytes, bytearray)):
        return bytes(v[:200]).decode("utf-8", "replace")
    if isinstance(v, (list, tuple)):
        return [_json_safe(x, depth + 1) for x in v[:50]]
    if isinstance(v, dict):
        return {_json_safe(str(k)[:80]): _json_safe(x, depth + 1) for k, x in list(v.items())[:50]}
    if v is None or isinstance(v, (str, int, float, bool)):
        return v
    return repr(v)[:200]


def problem(field: str, value, msg: str) -> dict:
    return {"field": _json_safe(field), "value": _json_safe(value), "msg": _json_safe(msg)}


def unprocessable(items: list[dict]) -> JSONResponse:
    return JSONResponse(status_code=422, content={"detail": items})


async def range_error_handler(request: Request, exc: RangeError) -> JSONResponse:
    return unprocessable([problem(exc.field, exc.value, str(exc))])


async def validation_error_handler(request: Request, exc: RequestValidationError) -> JSONResponse:
    items = []
    for e in exc.errors():
        loc = [str(p) for p in e.get("loc", ()) if p not in ("body", "query", "path")]
        field = ".".join(loc) or "body"
        value = e.get("input")
        if isinstance(value, (dict, list)) and field != "body" and e.get("type") == "missing":
            value = None
        items.append(problem(field, value, f"{field}: {e.get('msg', 'invalid')}"
                             + ("" if value is None else f" (got {_json_safe(value)!r})")))
    return unprocessable(items)


async def command_refused_handler(request: Request, exc) -> JSONResponse:
    """A command the station or its control loop refused as a whole (409, 503)."""
    return JSONResponse(status_code=exc.status, content={"detail": exc.detail})
