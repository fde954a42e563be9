"""REST API v1 for recorded dives: list, details, downloads (MCAP, CSV), depth profile, notes, delete.

    GET    /api/v1/recordings                    [{id, start, duration_s, max_depth_m, size_bytes,
                                                   recovered, active, complete, vehicle, short, note}],
                                                  newest first
    GET    /api/v1/recordings/{id}               the row + metadata, recovery, summary, channels
    GET    /api/v1/recordings/{id}/mcap          the file (application/x-mcap)
    GET    /api/v1/recordings/{id}/csv           telemetry as CSV (header names carry units; a damaged
                                                  or salvaged dive starts with # lines naming the gaps)
    HEAD   .../mcap, .../csv                     the headers GET would send
    GET    /api/v1/recordings/{id}/ticket?format=csv|mcap   a one-use download URL without the token
    GET    /api/v1/downloads/{ticket}            that download (no token: the ticket is the credential)
    GET    /api/v1/recordings/{id}/profile?points=200   decimated depth profile (2..1000 points)
    GET    /api/v1/recordings/{id}/note          the researcher's note {text, updated, by, max_chars, editable}
    PUT    /api/v1/recordings/{id}/note          {"text": ...} (pilot token; "" removes it)
    DELETE /api/v1/recordings/{id}               the file and its note

A malformed id is refused with 422 naming the field ``id``; an unknown one is 404; the dive
being recorded (or being replayed, or a file not yet recovered) is 409 where it cannot be used.
Handlers are plain functions, so FastAPI runs them in worker threads and file work never holds up
the event loop that runs the control loop.

:func:`install` adds these routes and the replay routes (:mod:`gcs.server.api.replay`) to the app.
"""

from __future__ import annotations

from fastapi import APIRouter, FastAPI, HTTPException, Request
from fastapi.responses import FileResponse, Response, StreamingResponse
from pydantic import BaseModel, Field

from gcs.recording import csv_export, dive_notes
from gcs.recording.library import DiveBusy, DiveLibrary, UnknownDive, check_id
from gcs.recording.reader import DiveReader
from gcs.server.api import tickets
from gcs.server.api.bodies import STRICT
from gcs.server.api.control import caller_identity
from gcs.server.auth import Role
from sim.errors import RangeError

FORMATS = ("csv", "mcap")


class NoteIn(BaseModel):
    """A researcher's note on a dive (gcs.recording.dive_notes)."""

    model_config = STRICT
    text: str = Field(description=f"the note, at most {dive_notes.MAX_CHARS} characters; empty removes it")


def routers(station) -> tuple[APIRouter, APIRouter]:
    """The recordings routes, and the downloads by ticket (``/api/v1/downloads/``, outside the
    recordings' prefix so that the security middleware can let it through without a token)."""
    r = APIRouter(prefix="/api/v1/recordings", tags=["recordings"],
                  responses={404: {"description": "no recording with this id"}})
    d = APIRouter(tags=["recordings"])
    issued = tickets.Tickets()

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

    def mcap_file(rid: str):
        p = path_of(rid)
        if p.stem == library().active_id():
            raise HTTPException(409, f"dive {rid} is being recorded; it can be used once it is disarmed")
        return p

    def csv_reader(rid: str):
        p = usable(rid)
        facts = library().complete_facts(p)
        try:
            return DiveReader(p, facts["check"]), facts
        except ValueError as exc:
            raise HTTPException(409, f"dive {rid}: {exc}") from None

    @r.head("/{rid}/mcap", summary="Download Mcap (headers only)")
    @r.get("/{rid}/mcap")
    def download_mcap(rid: str):
        """The file as it is on disk (a dive damaged beyond salvage: its quarantined bytes)."""
        return FileResponse(mcap_file(rid), media_type="application/x-mcap", filename=f"{rid}.mcap")

    @r.head("/{rid}/csv", summary="Download Csv (headers only)")
    @r.get("/{rid}/csv")
    def download_csv(rid: str, request: Request):
        """A dive with damage or salvaged from it starts with ``#`` comment lines naming what is
        missing; the rows are every telemetry message that reads."""
        reader, facts = csv_reader(rid)
        if request.method == "HEAD":
            reader.close()
            return Response(media_type="text/csv; charset=utf-8", headers=csv_headers(rid))
        return csv_response(rid, reader, facts)

    def csv_headers(rid: str) -> dict:
        return {"Content-Disposition": f'attachment; filename="{rid}.csv"'}

    def csv_response(rid: str, reader: DiveReader, facts: dict) -> StreamingResponse:
        notes = csv_export.damage_notes(facts["state"], facts["damage"], facts["recovery"])

        def body():
            try:
                known = len(reader.gaps)
                yield from csv_export.lines(reader.telemetry(), notes=notes)
                if len(reader.gaps) > known:  # the file changed under the export: say so at the end
                    yield csv_export.comment("damaged while exported: " +
                                             "; ".join(g.text() for g in reader.gaps[known:]))
            finally:
                reader.close()

        return StreamingResponse(body(), media_type="text/csv; charset=utf-8", headers=csv_headers(rid))

    @r.get("/{rid}/ticket")
    def download_ticket(rid: str, format: str = "csv"):
        """A URL that downloads this dive's file once, within a minute, without the token (a
        browser's download cannot send the header, and a token in a URL leaks)."""
        if format not in FORMATS:
            raise RangeError("format", format, " or ".join(FORMATS),
                             f"format = {format!r}: choose {' or '.join(FORMATS)}")
        if format == "mcap":
            mcap_file(rid)
        else:
            usable(rid)  # refused now, with its reason, rather than as a failed download
        secret, _ = issued.issue(rid, format)
        return {"url": tickets.PREFIX + secret, "recording": rid, "format": format,
                "filename": f"{rid}.{format}", "expires_in_s": tickets.TTL_S}

    @r.get("/{rid}/profile")
    def get_profile(rid: str, points: int = 200):
        path_of(rid)
        try:
            return library().profile(rid, points)
        except DiveBusy as exc:
            raise HTTPException(409, str(exc)) from None

    def note_answer(rid: str, note: dict | None, request: Request) -> dict:
        note = note or {"text": "", "updated": None, "by": None}
        return {"id": rid, **note, "max_chars": dive_notes.MAX_CHARS,
                "editable": getattr(request.state, "role", None) == Role.PILOT}

    @r.get("/{rid}/note")
    def get_note(rid: str, request: Request):
        """The researcher's note on the dive (an empty text when it has none); ``editable``: the
        token asking may write it."""
        try:
            return note_answer(rid, library().note(rid), request)
        except UnknownDive:
            raise HTTPException(404, f"no dive {rid!r}") from None

    @r.put("/{rid}/note")
    def put_note(rid: str, body: NoteIn, request: Request):
        """Write the note (pilot token; observers read it). Kept in a side file next to the
        dive's MCAP file, which is not touched; an empty text removes the note."""
        try:
            note = library().set_note(rid, body.text, caller_identity(request)["name"])
        except UnknownDive:
            raise HTTPException(404, f"no dive {rid!r}") from None
        return note_answer(rid, note, request)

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

    @d.get(tickets.PREFIX + "{ticket}", responses={404: {"description": "no such ticket, or used, or lapsed"}})
    def download_by_ticket(ticket: str, request: Request):
        """The file a ticket names, once (404 for a ticket used, lapsed or never issued). The
        dive is checked again: it may have gone meanwhile."""
        t = issued.redeem(ticket)
        if t is None:
            raise HTTPException(404, f"this download link was used, has lapsed (links last {tickets.TTL_S:.0f} s "
                                     "and serve one download) or never existed: ask for a new one")
        return download_mcap(t.recording) if t.format == "mcap" else download_csv(t.recording, request)

    return r, d


def install(app: FastAPI, station) -> None:
    """Recordings and replay routes (the replay veto on commands is in gcs.server.station.Station.gate)."""
    from gcs.server.api import replay

    for r in routers(station):
        app.include_router(r)
    app.include_router(replay.router(station))
