"""The FastAPI application: REST API v1, the telemetry websocket, and the dashboard's files.

Handlers run on the same event loop as the control loop, between ticks, so they change the
station's state without locks; each one validates fully before it changes anything.
"""

from __future__ import annotations

import os
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, HTTPException
from fastapi.exceptions import RequestValidationError
from fastapi.staticfiles import StaticFiles

from gcs.api.control import CONTROL
from gcs.api.control import install as install_control_api
from gcs.api.errors import problem, range_error_handler, unprocessable, validation_error_handler
from gcs.api.recordings import install as install_recording_api
from gcs.api.schemas import DisturbanceIn, GainsIn, ModesIn, PresetIn, SetpointIn, TrajectoryIn
from gcs.api.security import SecurityMiddleware
from gcs.api.ws import install as install_websocket
from gcs.control.gains import PRESETS, AxisGains, GainSet, preset
from gcs.station import Station
from sim.environment import Environment
from sim.errors import RangeError

#: The dashboard's files: the repository's web/ folder, or GCS_WEB_DIR (used by the container
#: image, where the package is installed away from the source tree).
WEB_DIR = Path(os.environ.get("GCS_WEB_DIR", Path(__file__).resolve().parents[2] / "web"))
AXES = ("depth", "yaw")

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

    app = FastAPI(title="L2ROV ground-control station", version="1.0.0", lifespan=lifespan,
                  description="Mission scripts depend on these names; changes are additive. Every "
                              "endpoint but the health check needs `Authorization: Bearer <token>` "
                              "(or `?token=`).",
                  responses=COMMON_RESPONSES)
    app.state.station = station
    app.add_exception_handler(RangeError, range_error_handler)
    app.add_exception_handler(RequestValidationError, validation_error_handler)
    core = station.core

    @app.get("/api/v1/health")
    def health():
        return {"ok": True}

    @app.get("/api/v1/events")
    def events(after: int = 0):
        """Failsafe and link events, oldest first; ``after`` = the last id already seen."""
        return [e for e in station.events if e["id"] > after]

    @app.get("/api/v1/status")
    def status(window_ticks: int | None = None):
        """``window_ticks``: compute the loop's timing percentiles over the last N ticks only."""
        if window_ticks is not None and not 1 <= window_ticks <= 4000:
            raise RangeError("window_ticks", window_ticks, "[1, 4000]")
        return station.status(window_ticks)

    @app.get("/api/v1/telemetry", responses={503: {"description": "the loop has not ticked yet"}})
    def telemetry():
        if core.last is None:
            raise HTTPException(503, "no telemetry yet: the loop has not ticked")
        return core.last.to_dict()

    @app.post("/api/v1/arm", dependencies=CONTROL)
    def arm():
        core.arm()
        return station.status()

    @app.post("/api/v1/disarm", dependencies=CONTROL)
    def disarm():
        core.disarm()
        return station.status()

    @app.get("/api/v1/modes")
    def get_modes():
        return station.modes()

    @app.put("/api/v1/modes", dependencies=CONTROL)
    def put_modes(body: ModesIn):
        core.set_modes(auto_depth=body.auto_depth, auto_heading=body.auto_heading)
        return station.modes()

    @app.get("/api/v1/gains")
    def get_gains():
        return core.gains.to_json()

    @app.get("/api/v1/gains/presets")
    def get_presets():
        return {name: g.to_json() for name, g in PRESETS.items()}

    @app.put("/api/v1/gains/{axis}", dependencies=CONTROL)
    def put_gains(axis: str, body: GainsIn):
        if axis not in AXES:
            return unprocessable([problem("axis", axis, f"axis = {axis!r} is not a closed-loop axis; "
                                                        f"allowed: {', '.join(AXES)}")])
        new = AxisGains.from_json(body.model_dump())
        gs = core.gains
        core.set_gains(GainSet(depth=new, yaw=gs.yaw) if axis == "depth" else GainSet(depth=gs.depth, yaw=new))
        return core.gains.to_json()

    @app.post("/api/v1/gains/preset", dependencies=CONTROL)
    def post_preset(body: PresetIn):
        core.set_gains(preset(body.name))
        return core.gains.to_json()

    @app.get("/api/v1/setpoint")
    def get_setpoint():
        tel = core.last
        return {"depth_m": tel.depth_ref_m if tel else None, "yaw_deg": tel.yaw_ref_deg if tel else None}

    @app.put("/api/v1/setpoint", dependencies=CONTROL)
    def put_setpoint(body: SetpointIn):
        core.set_setpoint(depth_m=body.depth_m, yaw_deg=body.yaw_deg)
        return {"depth_m": body.depth_m, "yaw_deg": body.yaw_deg}

    @app.post("/api/v1/trajectory", dependencies=CONTROL)
    def post_trajectory(body: TrajectoryIn):
        if body.depth_m is None and body.yaw_deg is None:
            return unprocessable([problem("body", None, "give depth_m, yaw_deg or both")])
        core.set_trajectory(depth_m=body.depth_m, yaw_deg=body.yaw_deg)
        return station.trajectory()

    @app.get("/api/v1/trajectory")
    def get_trajectory():
        return station.trajectory()

    @app.delete("/api/v1/trajectory", dependencies=CONTROL)
    def delete_trajectory():
        core.cancel_trajectory()
        return station.trajectory()

    def _sim_only():
        if not station.link.simulated:
            raise HTTPException(409, "disturbances exist only on the simulator; this link is hardware")

    @app.get("/api/v1/sim/disturbance")
    def get_disturbance():
        _sim_only()
        return station.link.environment.to_dict()

    @app.post("/api/v1/sim/disturbance", dependencies=CONTROL)
    def post_disturbance(body: DisturbanceIn):
        _sim_only()
        env = Environment(buoyancy_n=body.buoyancy_n,
                          damping_scale={**dict.fromkeys(("surge", "sway", "heave", "roll", "pitch", "yaw"), 1.0),
                                         **body.damping_scale},
                          current_mps=tuple(body.current_mps))
        station.link.set_environment(env)
        return env.to_dict()

    install_websocket(app, station)  # /api/v1/ws (gcs/api/ws.py)
    install_control_api(app, station)  # /api/v1/control (gcs/api/control.py)
    install_recording_api(app, station)  # /api/v1/recordings, /api/v1/replay (gcs/api/recordings.py)
    if (web_dir / "node_modules").is_dir():
        app.mount("/vendor", StaticFiles(directory=web_dir / "node_modules"), name="vendor")
    if web_dir.is_dir():
        app.mount("/", StaticFiles(directory=web_dir, html=True), name="web")
    # added last, so it runs first: nothing is reached without a valid token
    app.add_middleware(SecurityMiddleware, tokens=station.tokens, throttle=station.throttle)
    return app
