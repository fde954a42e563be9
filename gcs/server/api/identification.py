"""REST API v1 for system identification: the manoeuvre, identifying a dive, the nominal model.

    POST   /api/v1/identification            fly the identification manoeuvre (flight command)
    GET    /api/v1/identification            the manoeuvre now: flying, or how the last one ended
    POST   /api/v1/recordings/{id}/identify  identify a recorded dive: the report of gcs identify
    GET    /api/v1/model                     the controller's nominal model: file, in use, intervals
    PUT    /api/v1/model                     {"overlay": {...}}: use an identified overlay
    DELETE /api/v1/model                     back to the vehicle file's values

The model and the manoeuvre are flight commands (gcs.flight.commands.SetModel, StartIdentification):
lease, replay veto and validation as for the gains; a model change is refused (409) while a
trajectory runs. Identifying a dive is heavy work, so it runs as ``gcs identify --json`` in a
process of its own at the lowest CPU priority (nice 19), never in the server or the control
loop; the handler only waits for it.

Whether the manoeuvre flies is the station's to say (:class:`gcs.identify.watch.ManoeuvreWatch`,
fed by the bus: the command that started it, every sample, every command after it): a dashboard
that asked for it may have been reloaded, and a mission may have started it. Its end is the
event ``identification_ended``.
"""

from __future__ import annotations

import asyncio
import json
import os
import sys

from fastapi import APIRouter, FastAPI, HTTPException, Request

from gcs.flight import commands as cmd
from gcs.identify import manoeuvre as mv
from gcs.identify.watch import ManoeuvreWatch, Run
from gcs.recording.library import DiveBusy, UnknownDive
from gcs.server.api.bodies import IdentificationIn, ModelIn
from gcs.server.api.control import caller_identity
from gcs.server.api.errors import problem, unprocessable
from gcs.shared import bus

IDENTIFY_TIMEOUT_S = 300.0
IDENTIFY_NICE = 19


async def run_identify(path, axes: list[str] | None) -> tuple[int, str, str]:
    """``gcs identify PATH --json`` in its own process at the lowest priority."""
    argv = [sys.executable, "-m", "gcs.cli", "identify", str(path), "--json"]
    if axes:
        argv += ["--axes", ",".join(axes)]
    proc = await asyncio.create_subprocess_exec(*argv, stdout=asyncio.subprocess.PIPE,
                                                stderr=asyncio.subprocess.PIPE,
                                                preexec_fn=lambda: os.nice(IDENTIFY_NICE))
    try:
        out, err = await asyncio.wait_for(proc.communicate(), IDENTIFY_TIMEOUT_S)
    except TimeoutError:
        proc.kill()
        await proc.wait()
        raise HTTPException(504, f"identification took longer than {IDENTIFY_TIMEOUT_S:.0f} s") from None
    return proc.returncode, out.decode(), err.decode()


def watch_manoeuvre(station) -> ManoeuvreWatch:
    """The station's account of the manoeuvre, fed by its bus; each end an event."""

    def ended(run: Run, message: str) -> None:
        station.record_event("identification_ended", message, "warning" if run.outcome == "lost" else "info")

    w = ManoeuvreWatch(on_end=ended)
    station.bus.subscribe(bus.COMMAND, w.on_command)
    station.bus.subscribe(bus.TELEMETRY, lambda tel: w.on_tick(tel.t, tel.armed))
    station.bus.subscribe(bus.LINK_STATE, w.on_link)
    return w


def install(app: FastAPI, station) -> None:
    r = APIRouter(prefix="/api/v1", tags=["identification"])
    watch = watch_manoeuvre(station)

    async def command(request: Request, c: cmd.Command):
        return await station.command(c, **caller_identity(request))

    @r.post("/identification")
    async def start_identification(request: Request, body: IdentificationIn):
        """Fly the identification manoeuvre; the trajectory it flies and its plan."""
        result, state = await command(request, cmd.StartIdentification(
            axes=tuple(body.axes), depth_m=body.depth_m, yaw_deg=body.yaw_deg,
            depth_amplitude_m=body.depth_amplitude_m, yaw_amplitude_deg=body.yaw_amplitude_deg,
            duration_s=body.duration_s, seed=body.seed))
        return {"plan": result, "trajectory": station.trajectory(state["trajectory"])}

    @r.get("/identification")
    async def get_identification():
        """The identification manoeuvre now: ``state`` flying, or how the last one ended
        (completed, aborted, disarmed, lost; none before the first), with its start, duration,
        elapsed time, what ended it and a one-line ``message``."""
        return watch.view()

    @r.get("/model")
    async def get_model():
        return station.state()["model"]

    @r.put("/model")
    async def put_model(request: Request, body: ModelIn):
        _, state = await command(request, cmd.SetModel.over(station.vehicle, body.overlay))
        return state["model"]

    @r.delete("/model")
    async def delete_model(request: Request):
        _, state = await command(request, cmd.SetModel.over(station.vehicle, None))
        return state["model"]

    @r.post("/recordings/{rid}/identify", responses={404: {"description": "no recording with this id"}})
    async def identify_recording(rid: str, axes: str | None = None):
        """The identification report of a recorded dive (``gcs identify --json``); 422 says what
        the dive lacks and which manoeuvre would provide it."""
        lib = station.recording.library
        if lib is None:
            raise HTTPException(404, "this station keeps no recordings (started with gcs replay)")
        try:
            p = lib.path(rid)
            await asyncio.to_thread(lib.complete_facts, p)  # a CRC pass over the dive: not on the event loop
        except UnknownDive:
            raise HTTPException(404, f"no dive {rid!r}") from None
        except DiveBusy as exc:
            raise HTTPException(409, str(exc)) from None
        wanted = None
        if axes is not None:
            wanted = [a.strip() for a in axes.split(",") if a.strip()]
            if not wanted or any(a not in mv.AXES for a in wanted):
                return unprocessable([problem("axes", axes, f"axes = {axes!r}: choose heave, yaw or heave,yaw")])
        rc, out, err = await run_identify(p, wanted)
        if rc == 1:
            msg = err.strip().removeprefix("gcs identify: ")
            return unprocessable([problem("recording", rid, msg)])
        if rc != 0:
            raise HTTPException(500, f"identification failed: {err.strip()[-500:]}")
        report = json.loads(out)
        report["recording"] = rid
        return report

    app.include_router(r)
