"""REST API v1 for the alarm panel: what it shows, and acknowledging (gcs/server/alarm_log.py).

    GET  /api/v1/alarms?after=N   {"panel": [...], "history": [...]} (history entries after id N)
    POST /api/v1/alarms/ack       {"code": "loop_stall"} or {} for every unacknowledged alarm

Acknowledging is a pilot's act (observers get 403, as for any non-GET request), needs no control
lease (a second pilot watching may acknowledge) and is logged as an event.
"""

from __future__ import annotations

from fastapi import APIRouter, FastAPI, Request
from pydantic import BaseModel, Field

from gcs.server.api.bodies import STRICT
from gcs.server.api.control import caller_identity
from sim.errors import RangeError


class AckIn(BaseModel):
    model_config = STRICT
    code: str | None = Field(None, max_length=64, description="the alarm to acknowledge; omitted: all")


def install(app: FastAPI, station) -> None:
    router = APIRouter(prefix="/api/v1/alarms", tags=["alarms"])
    log = station.alarm_log

    @router.get("")
    async def get_alarms(after: int = 0):
        return {"panel": log.panel(), "history": log.since(after)}

    @router.post("/ack")
    async def acknowledge(request: Request, body: AckIn | None = None):
        code = body.code if body else None
        if code is not None and code not in log.entries:
            known = ", ".join(sorted(log.entries)) or "none"
            raise RangeError("code", code, f"an alarm on the panel ({known})",
                             f"code = {code!r} is not on the alarm panel; on it: {known}")
        who = caller_identity(request)["name"]
        done = log.acknowledge(code, who)
        for c in done:
            station.record_event("alarm_acknowledged", f"{c} acknowledged by {who}")
        return {"acknowledged": done, "panel": log.panel()}

    app.include_router(router)
