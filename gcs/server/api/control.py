"""Who holds control: the lease endpoints, and who a command comes from.

A flight command (arm, modes, gains, set-points, trajectories, disturbances) passes only for the
pilot who holds the control lease; anyone else gets 409 naming the holder and how to take over.
The dashboard identifies itself with the client id its websocket was given (``X-GCS-Client``);
a script that sends none is known by its address, and holds the lease while it keeps commanding.
"""

from __future__ import annotations

from fastapi import APIRouter, FastAPI, HTTPException, Request
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field

from gcs.flight.commands import ReleaseControl, TakeControl
from gcs.server.api.bodies import STRICT
from gcs.server.auth import LeaseConflict, Role

NAME_MAX = 32
_A = {Role.PILOT: "a pilot's", Role.OBSERVER: "an observer's"}


class TakeIn(BaseModel):
    model_config = STRICT
    name: str | None = Field(None, max_length=NAME_MAX, description="a label shown to other pilots")


def caller(request: Request) -> tuple[Role, str]:
    """(role, client id) that the security middleware established for this request. A request
    may act as a dashboard (its ``X-GCS-Client`` secret) only with that dashboard's role: the pilot
    token with an observer websocket's secret would make that observer's connection the lease
    holder, a dashboard that can send nothing (403)."""
    role, cid = request.state.role, request.state.client_id
    ws = request.app.state.station.ws_clients.get(cid)
    if ws is not None and ws.role is not role:
        raise HTTPException(403, f"X-GCS-Client is the secret of {_A[ws.role]} websocket; {_A[role]} "
                                 f"token acts only as {_A[role]} dashboard")
    return role, cid


def display_name(request: Request, given: str | None = None) -> str:
    name = (given or request.headers.get("x-gcs-name") or "").strip()[:NAME_MAX]
    return name or request.state.client_id


def caller_identity(request: Request) -> dict:
    """Who sends a command: the dashboard whose websocket has this client id, or a script."""
    station = request.app.state.station
    _, cid = caller(request)
    ws = station.ws_clients.get(cid)
    return {"client_id": cid, "name": ws.name if ws else display_name(request),
            "via": "websocket" if ws else "rest"}


async def lease_conflict_handler(request: Request, exc: LeaseConflict) -> JSONResponse:
    return JSONResponse(status_code=409, content={"detail": str(exc), "holder": exc.holder.to_json()})


def control_state(lease, client_id: str) -> dict:
    h = lease.current()
    return {"holder": h.to_json() if h else None, "you_hold": bool(h and h.client_id == client_id)}


def install(app: FastAPI, station) -> None:
    router = APIRouter(prefix="/api/v1/control", tags=["control"])
    lease = station.lease

    @router.get("")
    async def get_control(request: Request):
        return control_state(lease, caller(request)[1])

    @router.post("/take")
    async def take_control(request: Request, body: TakeIn | None = None):
        """Take the control lease from whoever holds it; the holder is told at once."""
        _, cid = caller(request)
        ws = station.ws_clients.get(cid)
        given = body.name if body else None
        name = display_name(request, given) if given or ws is None else ws.name
        station.lease_command(TakeControl(client_id=cid, who=name))
        return control_state(lease, cid)

    @router.post("/release")
    async def release_control(request: Request):
        _, cid = caller(request)
        station.lease_command(ReleaseControl(client_id=cid))
        return control_state(lease, cid)

    app.include_router(router)
    app.add_exception_handler(LeaseConflict, lease_conflict_handler)

