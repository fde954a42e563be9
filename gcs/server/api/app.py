"""The FastAPI application: REST API v1, the telemetry websocket, and the dashboard's files.

Every handler is a coroutine on the event loop, so the server's own state (the control lease,
the dashboards' queues) has one thread. No handler changes the controller: each builds a
command (gcs.flight.commands), and the control loop applies it at the start of its next tick and
answers (gcs.server.station.Station.command). The answer carries the control state right after the
command, which the GET endpoints then read, so a GET after a PUT sees what the PUT did.
"""

from __future__ import annotations

import os
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Literal

from fastapi import FastAPI, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles

from gcs.control.gains import AXES, PRESETS, AxisGains, preset
from gcs.flight import commands as cmd
from gcs.server.api.alarms import install as install_alarm_api
from gcs.server.api.bodies import DisturbanceIn, GainsIn, ModesIn, PresetIn, SetpointIn, TrajectoryIn
from gcs.server.api.control import caller_identity
from gcs.server.api.control import install as install_control_api
from gcs.server.api.docs_ui import VENDOR_URL
from gcs.server.api.docs_ui import install as install_docs_ui
from gcs.server.api.errors import (
    command_refused_handler,
    problem,
    range_error_handler,
    unprocessable,
    validation_error_handler,
)
from gcs.server.api.history import install as install_history_api
from gcs.server.api.identification import install as install_identification_api
from gcs.server.api.missions import install as install_mission_api
from gcs.server.api.recordings import install as install_recording_api
from gcs.server.api.schema import install as install_schema_api
from gcs.server.api.security import SecurityMiddleware
from gcs.server.api.tuning import install as install_tuning_api
from gcs.server.api.vehicle import install as install_vehicle_api
from gcs.server.api.view3d_proxy import install as install_view3d
from gcs.server.api.ws import install as install_websocket
from gcs.server.station import Station
from gcs.shared.errors import Refusal
from sim.errors import RangeError

#: The dashboard's files: the repository's web/ folder, or GCS_WEB_DIR (used by the container
#: image, where the package is installed away from the source tree).
WEB_DIR = Path(os.environ.get("GCS_WEB_DIR", Path(__file__).resolve().parents[3] / "web"))

_DETAIL = {"content": {"application/json": {"schema": {"type": "object", "properties": {
    "detail": {"anyOf": [{"type": "string"}, {"type": "array", "items": {"type": "object"}}]}}}}}}
#: Answers any endpoint may give, documented once for all of them.
COMMON_RESPONSES = {
    400: {"description": "malformed request body (not JSON)", **_DETAIL},
    401: {"description": "missing or wrong token", **_DETAIL},
    403: {"description": "an observer token commands nothing", **_DETAIL},
    409: {"description": "another pilot holds control, replay is on, or the link is not the simulator",
          **_DETAIL},
    413: {"description": "request body too large", **_DETAIL},
    422: {"description": "refused input: field, value and allowed range", **_DETAIL},
    429: {"description": "too many wrong tokens from this address", **_DETAIL},
}


def create_app(station: Station, web_dir: Path = WEB_DIR) -> FastAPI:
    @asynccontextmanager
    async def lifespan(app: FastAPI):
        await station.start()
        try:
            yield
        finally:
            await station.stop()

    # docs_url/redoc_url None: FastAPI's own pages load their viewer from a CDN; /docs is
    # served from web/node_modules instead (gcs/server/api/docs_ui.py)
    app = FastAPI(title="L2ROV ground-control station", version="1.0.0", lifespan=lifespan,
                  docs_url=None, redoc_url=None,
                  description="Mission scripts depend on these names; changes are additive. Every "
                              "endpoint but the health check needs `Authorization: Bearer <token>` "
                              "(or `?token=`).",
                  responses=COMMON_RESPONSES)
    app.state.station = station
    app.add_exception_handler(RangeError, range_error_handler)
    app.add_exception_handler(RequestValidationError, validation_error_handler)
    app.add_exception_handler(Refusal, command_refused_handler)

    async def command(request: Request, c: cmd.Command) -> dict:
        """Hand a flight command to the control loop as this caller; the control state after it."""
        _, state = await station.command(c, **caller_identity(request))
        return state

    @app.get("/api/v1/health", responses={503: {"description": "the control loop is not running"}})
    async def health():
        """200 while the control loop runs; 503 naming the problem while it does not (a health
        check that said ok over a dead control process would hide a vehicle nobody controls)."""
        if not station.port.up:
            return JSONResponse(status_code=503, content={
                "ok": False, "problem": f"the control process is gone ({station.port.lost_why}): restarting it"})
        return {"ok": True}

    @app.get("/api/v1/events")
    async def events(after: int = 0):
        """Failsafe and link events, oldest first; ``after`` = the last id already seen."""
        return [e for e in station.events if e["id"] > after]

    @app.get("/api/v1/status")
    async def status(window_ticks: int | None = None):
        """``window_ticks``: compute the loop's timing percentiles over the last N ticks only."""
        if window_ticks is not None and not 1 <= window_ticks <= 4000:
            raise RangeError("window_ticks", window_ticks, "[1, 4000]")
        return station.status(await station.port.query_status(window_ticks))

    @app.get("/api/v1/telemetry", responses={503: {"description": "the loop has not ticked yet"}})
    async def telemetry():
        tel = station.last_telemetry
        if tel is None:
            raise HTTPException(503, "no telemetry yet: the loop has not ticked")
        if not station.port.up:
            raise HTTPException(503, f"the control process is gone ({station.port.lost_why}): the last "
                                     f"sample (t = {tel.t:.2f} s) is not the vehicle's state")
        return tel.to_dict()

    @app.post("/api/v1/arm")
    async def arm(request: Request, accept_vehicle_failsafes: Literal["true", "false"] = "false"):
        """``accept_vehicle_failsafes`` (``true`` or ``false``, nothing else): arm a MAVLink
        vehicle whose failsafe parameters are not what the station requires (docs/mavlink.md)."""
        accept_vehicle_failsafes = accept_vehicle_failsafes == "true"
        at_risk = station.recording_risk()  # before the dive that the arm starts changes it
        await command(request, cmd.Arm(accept_vehicle_failsafes=accept_vehicle_failsafes))
        return {**station.status(), "warnings": station.arm_warnings(at_risk)}  # e.g. the dive not recorded

    @app.post("/api/v1/disarm")
    async def disarm(request: Request):
        await command(request, cmd.Disarm())
        return station.status()

    @app.get("/api/v1/modes")
    async def get_modes():
        return station.modes()

    @app.put("/api/v1/modes")
    async def put_modes(request: Request, body: ModesIn):
        return (await command(request, cmd.SetModes(auto_depth=body.auto_depth,
                                                    auto_heading=body.auto_heading)))["modes"]

    @app.get("/api/v1/gains")
    async def get_gains():
        return station.state()["gains"]

    @app.get("/api/v1/gains/presets")
    async def get_presets():
        return {name: g.to_json() for name, g in PRESETS.items()}

    @app.put("/api/v1/gains/{axis}")
    async def put_gains(request: Request, axis: str, body: GainsIn):
        if axis not in AXES:
            return unprocessable([problem("axis", axis, f"axis = {axis!r} is not a closed-loop axis; "
                                                        f"allowed: {', '.join(AXES)}")])
        new = AxisGains.from_json(body.model_dump())
        return (await command(request, cmd.SetGains(**{axis: new})))["gains"]

    @app.post("/api/v1/gains/preset")
    async def post_preset(request: Request, body: PresetIn):
        preset(body.name)  # an unknown name is refused here, with the allowed ones
        return (await command(request, cmd.ApplyPreset(preset=body.name)))["gains"]

    @app.get("/api/v1/setpoint")
    async def get_setpoint():
        return station.setpoint()

    @app.put("/api/v1/setpoint")
    async def put_setpoint(request: Request, body: SetpointIn):
        # the references in force after the command (both axes), what a GET then reads
        return (await command(request, cmd.SetSetpoint(depth_m=body.depth_m, yaw_deg=body.yaw_deg)))["setpoint"]

    @app.post("/api/v1/trajectory")
    async def post_trajectory(request: Request, body: TrajectoryIn):
        if body.depth_m is None and body.yaw_deg is None:
            return unprocessable([problem("body", None, "give depth_m, yaw_deg or both")])
        state = await command(request, cmd.SetTrajectory(depth_m=body.depth_m, yaw_deg=body.yaw_deg))
        return station.trajectory(state["trajectory"])

    @app.get("/api/v1/trajectory")
    async def get_trajectory():
        return station.trajectory()

    @app.delete("/api/v1/trajectory")
    async def delete_trajectory(request: Request):
        return station.trajectory((await command(request, cmd.CancelTrajectory()))["trajectory"])

    def _sim_only():
        if not station.config.link == "sim":
            raise HTTPException(409, "disturbances exist only on the simulator; this link is hardware")

    @app.get("/api/v1/sim/disturbance")
    async def get_disturbance():
        _sim_only()
        return station.state()["environment"]

    @app.post("/api/v1/sim/disturbance")
    async def post_disturbance(request: Request, body: DisturbanceIn):
        _sim_only()
        c = cmd.SetDisturbance(buoyancy_n=body.buoyancy_n, damping_scale=dict(body.damping_scale),
                               current_mps=tuple(body.current_mps))
        c.environment()  # validated here too, so a bad value is refused with its field
        return (await command(request, c))["environment"]

    install_schema_api(app, station)  # /api/v1/schema (gcs/server/api/schema.py)
    install_websocket(app, station)  # /api/v1/ws (gcs/server/api/ws.py)
    install_control_api(app, station)  # /api/v1/control (gcs/server/api/control.py)
    install_recording_api(app, station)  # /api/v1/recordings, /api/v1/replay (gcs/server/api/recordings.py)
    install_tuning_api(app, station)  # /api/v1/tuning, /api/v1/gains/user-presets (gcs/server/api/tuning.py)
    install_vehicle_api(app, station)  # /api/v1/vehicle/mode: a MAVLink vehicle's own mode (gcs/server/api/vehicle.py)
    install_alarm_api(app, station)  # /api/v1/alarms (gcs/server/api/alarms.py)
    install_history_api(app, station)  # /api/v1/telemetry/history, /api/v1/replay/overview (gcs/server/api/history.py)
    install_mission_api(app, station)  # /api/v1/missions (gcs/server/api/missions.py)
    install_identification_api(app, station)  # /api/v1/identification, /api/v1/model (gcs/server/api/identification.py)
    install_view3d(app, station)  # /view3d/: the viser 3D view behind the tokens (gcs/server/api/view3d_proxy.py)
    install_docs_ui(app)  # /docs: Swagger UI from web/node_modules (gcs/server/api/docs_ui.py)
    if (web_dir / "node_modules").is_dir():
        app.mount(VENDOR_URL, StaticFiles(directory=web_dir / "node_modules"), name="vendor")
    if web_dir.is_dir():
        app.mount("/", StaticFiles(directory=web_dir, html=True), name="web")
    # added last, so it runs first: nothing is reached without a valid token
    app.add_middleware(SecurityMiddleware, tokens=station.tokens, throttle=station.throttle,
                       identify=station.client_by_secret, impostor=station.impostor)
    return app
