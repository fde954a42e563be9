"""REST API v1 for replay: show a recorded dive in the dashboard instead of live telemetry.

    POST   /api/v1/replay            {"recording": id}      enter replay, paused at the dive's start
    GET    /api/v1/replay                                    {"mode": "live"|"replay", "replay": state|null}
    POST   /api/v1/replay/control    {"action": "play"}
                                     {"action": "pause"}
                                     {"action": "seek", "time_s": 12.5}   seconds into the dive
                                     {"action": "step", "n": 1}           n samples (negative: back)
                                     {"action": "speed", "speed": 4}      0.25 to 16
    DELETE /api/v1/replay                                    back to live

The state: ``recording, file, playing, speed, time_s, duration_s, t, seq, samples, ended,
replay_only``. While replaying, every command but disarm is refused with 409 (the veto is part
of the one command path, gcs.server.station.Station.gate); disarm stays allowed because stopping the
thrusters must always be possible. A station started with ``gcs replay FILE`` is replay-only:
it has no live mode to return to, so DELETE is 409 there.
"""

from __future__ import annotations

from fastapi import APIRouter, HTTPException
from pydantic import BaseModel, Field

from gcs.recording.library import DiveBusy, InvalidId, UnknownDive
from gcs.recording.replay import NotReplaying, ReplayFailed
from gcs.server.api.bodies import STRICT
from sim.errors import RangeError


class ReplayIn(BaseModel):
    model_config = STRICT
    recording: str = Field(description="dive id, as listed by GET /api/v1/recordings")


class ReplayControlIn(BaseModel):
    model_config = STRICT
    action: str = Field(description="play | pause | seek | step | speed")
    time_s: float | None = Field(None, description="seek: seconds into the dive")
    n: int | None = Field(None, description="step: samples to move (negative: back), default 1")
    speed: float | None = Field(None, description="speed: 0.25 to 16")


def router(station) -> APIRouter:
    r = APIRouter(prefix="/api/v1/replay", tags=["replay"])
    ctl = station.recording.replayer

    def view() -> dict:
        s = station.replay
        return {"mode": "live" if s is None else "replay", "replay": None if s is None else s.state()}

    @r.get("")
    def get_replay():
        """The mode, the replay state and (in replay) the recorded sample on show."""
        s = station.replay
        return {**view(), "sample": None if s is None else s.current()}

    @r.post("", responses={404: {"description": "no dive with this id, or no recordings kept"}})
    async def start_replay(body: ReplayIn):
        s = station.replay
        if s is not None and s.replay_only:
            raise HTTPException(409, "this station only replays the file it was started with")
        if station.recording.library is None:
            raise HTTPException(404, "this station keeps no recordings")
        try:
            await ctl.start(body.recording)
        except InvalidId as exc:
            raise RangeError("recording", body.recording, exc.allowed,
                             str(exc).replace("id =", "recording =", 1)) from None
        except UnknownDive:
            raise HTTPException(404, f"no dive {body.recording!r}") from None
        except DiveBusy as exc:
            raise HTTPException(409, str(exc)) from None
        except ValueError as exc:  # a file without telemetry
            raise HTTPException(409, str(exc)) from None
        return view()

    @r.post("/control")
    async def control(body: ReplayControlIn):
        args = body.model_dump(exclude_none=True)
        action = args.pop("action")
        try:
            state = await ctl.control(action, **args)
        except (NotReplaying, ReplayFailed) as exc:
            raise HTTPException(409, str(exc)) from None
        return {"mode": "replay", "replay": state}

    @r.delete("")
    async def stop_replay():
        s = station.replay
        if s is not None and s.replay_only:
            raise HTTPException(409, "this station only replays the file it was started with (gcs replay)")
        await ctl.stop()
        return view()

    return r
