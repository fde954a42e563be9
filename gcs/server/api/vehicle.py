"""REST API v1 for a MAVLink (ArduSub) vehicle's own flight mode.

    PUT /api/v1/vehicle/mode   {"mode": "MANUAL" | "ALT_HOLD" | "STABILIZE"}

MANUAL is the station's own laws flying (NLPD+ computed topside, MANUAL_CONTROL out). ALT_HOLD
hands depth hold to the vehicle's autopilot: the station's auto-depth is switched off in the
same command, so the two never fight; it is only ever entered by this request, never by the
station on its own. The vehicle's answer shows in ``GET /api/v1/status`` (``link.mode``, as
its HEARTBEAT reports it). Another link is 409.
"""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, FastAPI, Request

from gcs.flight.commands import SetVehicleAuthority, SetVehicleMode
from gcs.server.api.bodies import _Body
from gcs.server.api.control import caller_identity


class VehicleModeIn(_Body):
    mode: Literal["MANUAL", "ALT_HOLD", "STABILIZE"]


def install(app: FastAPI, station) -> None:
    r = APIRouter(prefix="/api/v1/vehicle", tags=["vehicle"])

    @r.put("/mode")
    async def put_mode(request: Request, body: VehicleModeIn):
        _, state = await station.command(SetVehicleMode(mode=body.mode), **caller_identity(request))
        return {"requested": body.mode, "modes": state["modes"]}

    @r.post("/authority")
    async def full_authority(request: Request):
        """Bring the vehicle to pilot gain 1: answers what is written and pressed; the vehicle's
        PilotGain then shows in ``GET /api/v1/status`` (``link.authority``)."""
        result, _ = await station.command(SetVehicleAuthority(), **caller_identity(request))
        return result

    app.include_router(r)
