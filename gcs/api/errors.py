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


def _json_safe(v):
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    if isinstance(v, (bytes, bytearray)):
        return bytes(v[:200]).decode("utf-8", "replace")
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _json_safe(x) for k, x in v.items()}
    if v is None or isinstance(v, (str, int, float, bool)):
        return v
    return repr(v)[:200]


def problem(field: str, value, msg: str) -> dict:
    return {"field": field, "value": _json_safe(value), "msg": msg}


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
