"""``/api/v1/missions``: upload a mission the station flies itself, follow it, pause, resume, abort.

The body of ``POST /api/v1/missions`` is the mission file: a JSON object, or the file's text as
YAML (``Content-Type: application/yaml``, ``text/yaml`` or ``text/plain``), so the dashboard can
send a file as it was written. The whole file is checked first (:func:`gcs.mission.spec.validate`)
and refused with 422 naming the step and the field; nothing moves unless every step passes.
Starting a mission is a flight command: it needs the control lease, like arming. Pause and
resume too; abort is allowed to every pilot, as stopping must always be possible, and holds the
present depth and heading.
"""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, FastAPI, HTTPException, Request
from fastapi.responses import JSONResponse

from gcs.mission import spec
from gcs.server.api.control import caller_identity
from gcs.server.api.errors import problem, unprocessable
from gcs.server.api.json_limits import JsonRefused
from gcs.server.api.security import TEXT_BODY_TYPES, utf8_text
from gcs.server.station import REPLAY_REFUSAL
from gcs.shared.errors import Conflict

YAML_TYPES = TEXT_BODY_TYPES  # the security middleware leaves these to the mission parser
#: The body is read by hand (JSON or YAML), so it is documented here rather than typed.
_UPLOAD = {"requestBody": {"required": True, "description": "the mission file: a JSON object, or its YAML "
                           "text; its JSON Schema is GET /api/v1/missions/schema",
                           "content": {"application/json": {"schema": {"type": "object"}},
                                       "application/yaml": {"schema": {"type": "string"}}}}}
_NOT_FOUND = {404: {"description": "no such mission"}}


def _document(raw: bytes, kind: str):
    """The uploaded mission document, parsed from JSON or YAML. The text must be UTF-8: decoded
    with replacement, a name would be flown as something its author never wrote."""
    try:
        text = utf8_text(raw, "file")
    except JsonRefused as exc:
        raise spec.MissionInvalid([problem(exc.field, exc.value, exc.msg)]) from None
    if kind in YAML_TYPES:
        return spec.parse_text(text, "upload.yaml")
    return spec.parse_text(text, "upload.json")


def _limits(station) -> dict:
    """What a mission is checked against: this station's vehicle, with the model it flies now."""
    cfg = station.config
    return {"vehicle": station.vehicle, "max_depth_m": cfg.failsafe.max_depth_for(station.vehicle.max_depth_m),
            "simulated": cfg.link == "sim", "overlay": station.state()["model_overlay"]}


async def _validated(request: Request, station) -> spec.Mission:
    """The uploaded mission parsed and checked against this station, off the event loop: a long file checks a
    scratch core per step (a 1000-step file takes a quarter of a second, more with identification
    steps). Raises spec.MissionInvalid."""
    raw = await request.body()
    kind = request.headers.get("content-type", "").split(";")[0].strip().lower()
    limits = _limits(station)
    # parsed there too: a YAML file of the largest legal size takes a pure-Python parser a while
    return await asyncio.to_thread(lambda: spec.validate(_document(raw, kind), **limits))


def install(app: FastAPI, station) -> None:
    r = APIRouter(prefix="/api/v1/missions", tags=["missions"])
    runner = station.missions

    def found(mid: str):
        run = runner.get(mid)
        if run is None:
            raise HTTPException(404, f"no mission {mid!r}")
        return run

    @r.get("/schema")
    async def mission_schema() -> dict:
        """The JSON Schema of a mission file."""
        return spec.json_schema()

    @r.post("/check", openapi_extra=_UPLOAD)
    async def check_mission(request: Request):
        """Validate a mission file against this station (its vehicle, maximum depth, link)
        without starting it: the mission as the station reads it, or 422."""
        try:
            mission = await _validated(request, station)
        except spec.MissionInvalid as exc:
            return unprocessable(exc.problems)
        return {"ok": True, "mission": mission.model_dump(mode="json"),
                "steps": [spec.describe_step(s) for s in mission.steps]}

    @r.post("", status_code=201, openapi_extra=_UPLOAD)
    async def start_mission(request: Request):
        """Validate the whole file, then start it; the mission's state (as GET shows it)."""
        try:
            mission = await _validated(request, station)
        except spec.MissionInvalid as exc:
            return unprocessable(exc.problems)
        if station.replay is not None:
            raise Conflict(REPLAY_REFUSAL)
        if runner.flying:
            run = runner.current
            return JSONResponse(status_code=409, content={
                "detail": f"mission {run.mission.name!r} ({run.id}) is flying: abort it first",
                "mission": run.brief()})
        who = caller_identity(request)
        station.lease.check(who["client_id"], who["name"], who["via"])  # 409 naming the holder
        run = runner.start(mission, who["name"])
        return run.to_json()

    @r.get("")
    async def list_missions():
        """The mission flying (or the last one) and the recent ones, newest first."""
        cur = runner.current
        return {"current": None if cur is None else cur.to_json(),
                "history": [m.brief() for m in runner.history]}

    @r.get("/{mid}", responses=_NOT_FOUND)
    async def get_mission(mid: str):
        """One mission (``current``: the one flying or the last): step, its progress, time left."""
        return found(mid).to_json()

    async def act(request: Request, mid: str, what: str) -> dict:
        run = found(mid)
        if run is not runner.current:
            raise HTTPException(409, f"mission {run.id} is not the current one")
        if what != "abort":
            who = caller_identity(request)
            station.lease.check(who["client_id"], who["name"], who["via"])
        await runner.request(what)
        return run.to_json()

    @r.post("/{mid}/pause", responses=_NOT_FOUND)
    async def pause_mission(request: Request, mid: str):
        """Hold the present depth and heading; the step's clock stops until resume."""
        return await act(request, mid, "pause")

    @r.post("/{mid}/resume", responses=_NOT_FOUND)
    async def resume_mission(request: Request, mid: str):
        """Go on with the step that was paused (a move continues towards its next waypoint)."""
        return await act(request, mid, "resume")

    @r.post("/{mid}/abort", responses=_NOT_FOUND)
    async def abort_mission(request: Request, mid: str):
        """End the mission and hold the present depth and heading (any pilot may)."""
        return await act(request, mid, "abort")

    app.include_router(r)
