"""REST API v1 for recorded dives: list, details, downloads (MCAP, CSV), depth profile, delete.

    GET    /api/v1/recordings                    [{id, start, duration_s, max_depth_m, size_bytes,
                                                   recovered, active, complete, vehicle}], newest first
    GET    /api/v1/recordings/{id}               the row + metadata, recovery, summary, channels
    GET    /api/v1/recordings/{id}/mcap          the file (application/x-mcap)
    GET    /api/v1/recordings/{id}/csv           telemetry as CSV (header names carry units; a damaged
                                                  or salvaged dive starts with # lines naming the gaps)
    HEAD   .../mcap, .../csv                     the headers GET would send
    GET    /api/v1/recordings/{id}/profile?points=200   decimated depth profile (2..1000 points)
    DELETE /api/v1/recordings/{id}

A malformed id is refused with 422 naming the field ``id``; an unknown one is 404; the dive
being recorded (or being replayed, or a file not yet recovered) is 409 where it cannot be used.
Handlers are plain functions, so FastAPI runs them in worker threads and file work never holds up
the event loop that runs the control loop.

:func:`install` adds these routes and the replay routes (:mod:`gcs.server.api.replay`) to the app.
"""

from __future__ import annotations

from fastapi import APIRouter, FastAPI, HTTPException, Request
from fastapi.responses import FileResponse, Response, StreamingResponse

from gcs.recording import csv_export
from gcs.recording.library import DiveBusy, DiveLibrary, UnknownDive, check_id
from gcs.recording.reader import DiveReader


def router(station) -> APIRouter:
    r = APIRouter(prefix="/api/v1/recordings", tags=["recordings"],
                  responses={404: {"description": "no recording with this id"}})

    def library() -> DiveLibrary:
        lib = station.recording.library
        if lib is None:
            raise HTTPException(404, "this station keeps no recordings (started with gcs replay)")
        return lib

    def path_of(rid: str):
        try:
            return library().path(rid)
        except UnknownDive:
            raise HTTPException(404, f"no dive {rid!r}") from None

    def usable(rid: str):
        p = path_of(rid)
        try:
            library().complete_facts(p)
        except DiveBusy as exc:
            raise HTTPException(409, str(exc)) from None
        return p

    @r.get("")
    def list_recordings():
        lib = station.recording.library
        return [] if lib is None else lib.list()

    @r.get("/{rid}")
    def get_recording(rid: str):
        path_of(rid)
        return library().details(rid)

    @r.head("/{rid}/mcap", summary="Download Mcap (headers only)")
    @r.get("/{rid}/mcap")
    def download_mcap(rid: str):
        """The file as it is on disk (a dive damaged beyond salvage: its quarantined bytes)."""
        p = path_of(rid)
        if p.stem == library().active_id():
            raise HTTPException(409, f"dive {rid} is being recorded; it can be used once it is disarmed")
        return FileResponse(p, media_type="application/x-mcap", filename=f"{rid}.mcap")

    @r.head("/{rid}/csv", summary="Download Csv (headers only)")
    @r.get("/{rid}/csv")
    def download_csv(rid: str, request: Request):
        """A dive with damage or salvaged from it starts with ``#`` comment lines naming what is
        missing; the rows are every telemetry message that reads."""
        p = usable(rid)
        facts = library().complete_facts(p)
        try:
            reader = DiveReader(p, facts["check"])
        except ValueError as exc:
            raise HTTPException(409, f"dive {rid}: {exc}") from None
        notes = csv_export.damage_notes(facts["state"], facts["damage"], facts["recovery"])
        headers = {"Content-Disposition": f'attachment; filename="{rid}.csv"'}
        if request.method == "HEAD":
            reader.close()
            return Response(media_type="text/csv; charset=utf-8", headers=headers)

        def body():
            try:
                known = len(reader.gaps)
                yield from csv_export.lines(reader.telemetry(), notes=notes)
                if len(reader.gaps) > known:  # the file changed under the export: say so at the end
                    yield csv_export.comment("damaged while exported: " +
                                             "; ".join(g.text() for g in reader.gaps[known:]))
            finally:
                reader.close()

        return StreamingResponse(body(), media_type="text/csv; charset=utf-8", headers=headers)

    @r.get("/{rid}/profile")
    def get_profile(rid: str, points: int = 200):
        path_of(rid)
        try:
            return library().profile(rid, points)
        except DiveBusy as exc:
            raise HTTPException(409, str(exc)) from None

    @r.delete("/{rid}")
    def delete_recording(rid: str):
        check_id(rid)
        replay = station.replay
        if replay is not None and replay.recording == rid:
            raise HTTPException(409, f"dive {rid} is being replayed; return to live before deleting it")
        path_of(rid)
        try:
            library().delete(rid)
        except DiveBusy as exc:
            raise HTTPException(409, str(exc)) from None
        return {"deleted": rid}

    return r


def install(app: FastAPI, station) -> None:
    """Recordings and replay routes (the replay veto on commands is in gcs.server.station.Station.gate)."""
    from gcs.server.api import replay

    app.include_router(router(station))
    app.include_router(replay.router(station))
