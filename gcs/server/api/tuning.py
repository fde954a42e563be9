"""``/api/v1/tuning``: tuning jobs, the guided Case 2 assistant, simulated responses, user presets.

* ``/tuning/jobs``: a ``gcs tune`` or ``gcs study`` run in a worker process of lower OS
  priority (:mod:`gcs.tuning.jobs`); one at a time (409), progress on the websocket.
* ``/tuning/guided``: the paper's Case 2 heuristic on the live vehicle, one axis at a time
  (:mod:`gcs.tuning.guided`); its gain and set-point changes are commands sent as the pilot who
  started it, so they pass the same validation and control lease as the gain editor.
* ``/tuning/simulate``: the closed-loop response of gain sets on a scenario (worker process).
* ``/gains/user-presets``: gain sets saved by the pilots (:mod:`gcs.tuning.presets`).

Jobs, simulations and presets need the pilot role only (they fly nothing); the guided
assistant and applying a preset command the vehicle, so they need the control lease too.
"""

from __future__ import annotations

import importlib.util

from fastapi import APIRouter, FastAPI, HTTPException, Request
from pydantic import BaseModel, Field

from gcs.control.gains import AxisGains
from gcs.flight import commands as cmd
from gcs.server.api.bodies import STRICT, GainsIn, GuidedActionIn, GuidedIn
from gcs.server.api.control import caller_identity
from gcs.shared import bus
from gcs.tuning.guided import GuidedSession, start_session
from gcs.tuning.jobs import KINDS, Busy, JobManager
from gcs.tuning.presets import UserPresets
from gcs.tuning.scenario import BUILTIN as SCENARIOS
from gcs.tuning.scenario import load_scenario
from sim.errors import RangeError


class PresetBodyIn(BaseModel):
    model_config = STRICT
    depth: GainsIn | None = None
    yaw: GainsIn | None = None


class SimulateIn(BaseModel):
    model_config = STRICT
    scenario: str | dict = Field("paper1", description="a built-in scenario or a scenario's content")
    gains: dict[str, PresetBodyIn] = Field(..., max_length=8,
                                           description="named gain sets: {'candidate': {'depth': {...}}}; "
                                                       "an axis left out is the one in force")


def _axis_gains(body: PresetBodyIn) -> dict[str, AxisGains]:
    return {a: AxisGains.from_json(g.model_dump()) for a in ("depth", "yaw") if (g := getattr(body, a)) is not None}


def install(app: FastAPI, station) -> None:
    r = APIRouter(prefix="/api/v1", tags=["tuning"])
    station.guided = None
    station.user_presets = UserPresets()
    station.bus.subscribe(bus.TELEMETRY, lambda tel: station.guided and station.guided.on_telemetry(tel))

    # --- the guided assistant ---------------------------------------------------------------
    def guided() -> GuidedSession:
        if station.guided is None:
            raise HTTPException(404, "no guided tuning session: POST /api/v1/tuning/guided starts one")
        return station.guided

    @r.get("/tuning/guided", responses={404: {"description": "no session yet"}})
    async def get_guided():
        """The session: state, steps with their amplitude, period and decay, the next proposal."""
        return guided().to_json()

    @r.post("/tuning/guided", status_code=201)
    async def start_guided(request: Request, body: GuidedIn):
        """Start the Case 2 assistant on one axis around a safe set-point (armed, its auto mode on)."""
        session = await start_session(station, body.axis, caller_identity(request),
                                      **body.model_dump(exclude={"axis"}, exclude_none=True))
        return session.to_json()

    @r.post("/tuning/guided/action", responses={404: {"description": "no session yet"}})
    async def guided_action(body: GuidedActionIn):
        """accept (run the proposal, or keep the final gains), undo, abort (restore the gains
        in force before), finish (keep the gains in force now)."""
        s = guided()
        if body.action == "accept":
            s.accept(body.value)
        elif body.action == "undo":
            s.undo()
        elif body.action == "finish":
            s.finish()
        else:
            await s.abort()
        s.publish()
        return s.to_json()

    # --- user presets -------------------------------------------------------------------------
    @r.get("/gains/user-presets")
    async def get_user_presets():
        return station.user_presets.all()

    @r.put("/gains/user-presets/{name}")
    async def put_user_preset(name: str, body: PresetBodyIn):
        """Save (or replace) a preset: one axis or both."""
        gains = _axis_gains(body)
        if not gains:
            raise RangeError("body", None, "depth, yaw or both", "give depth, yaw or both")
        return station.user_presets.save(name, gains)

    @r.delete("/gains/user-presets/{name}", responses={404: {"description": "no such preset"}})
    async def delete_user_preset(name: str):
        if not station.user_presets.delete(name):
            raise HTTPException(404, f"no user preset {name!r}")
        return station.user_presets.all()

    @r.post("/gains/user-presets/{name}/apply", responses={404: {"description": "no such preset"}})
    async def apply_user_preset(request: Request, name: str):
        """Apply a saved preset through the same command (and lease) as the gain editor."""
        p = station.user_presets.get(name)
        if p is None:
            raise HTTPException(404, f"no user preset {name!r}")
        c = cmd.SetGains(**{a: AxisGains.from_json(g) for a, g in p.items()})
        _, state = await station.command(c, **caller_identity(request))
        return state["gains"]

    # --- jobs ---------------------------------------------------------------------------------
    def broadcast(msg: dict) -> None:
        for client in list(station.ws_clients.values()):
            client.send(msg)

    jobs = station.tuning_jobs = JobManager(publish=broadcast)
    station.on_stop.append(jobs.close)

    def job(job_id: int):
        j = jobs.jobs.get(job_id)
        if j is None:
            raise HTTPException(404, f"no tuning job {job_id}")
        return j

    @r.post("/tuning/jobs", status_code=202,
            responses={409: {"description": "a job is already running"},
                       503: {"description": "the tuning extra (Optuna) is not installed"}})
    async def post_job(body: dict):
        """``{"kind": "tune" | "study", ...spec}`` (the fields of ``gcs tune`` / ``gcs study``,
        module doc of gcs.tuning); 202 with the job's id, progress at GET .../{id}."""
        kind, spec = checked_spec(station, body)
        try:
            j = jobs.submit(kind, spec)
        except Busy as exc:
            raise HTTPException(409, str(exc)) from None
        return j.to_json()

    @r.get("/tuning/jobs")
    async def list_jobs():
        """Every job kept, newest first, without results."""
        return [j.to_json() for j in sorted(jobs.jobs.values(), key=lambda j: -j.id)]

    @r.get("/tuning/jobs/{job_id}", responses={404: {"description": "no such job"}})
    async def get_job(job_id: int):
        """Progress (done / total, best so far, ETA) and, once ended, the result."""
        return job(job_id).to_json(result=True)

    @r.delete("/tuning/jobs/{job_id}", responses={404: {"description": "no such job"}})
    async def delete_job(job_id: int):
        """Cancel: the job stops after its present batch and keeps what it found."""
        return jobs.cancel(job(job_id)).to_json()

    @r.post("/tuning/simulate")
    async def simulate(body: SimulateIn):
        """Each named gain set flown once on the scenario (nominal vehicle): metrics and the
        trajectory against the reference, for comparing a candidate with the gains in force."""
        scenario = api_value("scenario", body.scenario, SCENARIOS)
        load_scenario(scenario)  # a bad scenario is refused here, with its field
        full = {}
        now = station.state()["gains"]
        for name, g in body.gains.items():
            given = {a: v.model_dump() for a in ("depth", "yaw") if (v := getattr(g, a)) is not None}
            for a in given:
                AxisGains.from_json(given[a])  # 422 naming the field before anything runs
            full[name] = {**now, **given}
        return await jobs.simulate(scenario, full)

    app.include_router(r)


#: The spec fields that may name a file on the command line; over the API only names or content.
_NAMED = {"gains": None, "base": None, "scenario": SCENARIOS, "uncertainty": ("default", "none")}


def api_value(field: str, v, names):
    """A name the station knows, or inline content: the API never reads a path it is given."""
    if isinstance(v, str) and v not in names:
        raise RangeError(field, v, f"{', '.join(names)} or the content as an object",
                         f"{field} = {v!r}: over the API, one of {', '.join(names)} or the content itself "
                         "(files are read only by the command line)")
    return v


def checked_spec(station, body: dict) -> tuple[str, dict]:
    """(kind, spec JSON) with user presets resolved; RangeError (422) for anything refused."""
    from gcs.control.gains import PRESETS
    from gcs.tuning import StudySpec, TuneSpec
    from gcs.tuning.spec import within_station_budget

    if not isinstance(body, dict):
        raise RangeError("body", body, "an object", "the body must be a JSON object")
    kind = body.get("kind")
    if kind not in KINDS:
        raise RangeError("kind", kind, ", ".join(KINDS))
    spec = {k: v for k, v in body.items() if k != "kind"}
    if kind == "tune" and importlib.util.find_spec("optuna") is None:
        raise HTTPException(503, "tuning needs Optuna, which is not installed: pip install 'l2rov-gcs[tuning]'")
    user = station.user_presets.all()
    for f, names in _NAMED.items():
        if f not in spec:
            continue
        if names is None:  # gains: a built-in or a user preset, or the content
            v = spec[f]
            if isinstance(v, str) and v in user:
                spec[f] = {**station.state()["gains"], **user[v]}
                continue
            names = tuple(PRESETS) + tuple(user)
        api_value(f, spec[f], names)
    # SpecError: 422 with the field; the station runs jobs of a bounded size only
    within_station_budget((TuneSpec if kind == "tune" else StudySpec).from_json(spec))
    return kind, spec
