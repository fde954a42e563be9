"""The FastAPI application: REST API v1, the telemetry websocket, and the dashboard's files.

Handlers run on the same event loop as the control loop, between ticks, so they change the
station's state without locks; each one validates fully before it changes anything.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import os
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, HTTPException, WebSocket, WebSocketDisconnect
from fastapi.exceptions import RequestValidationError
from fastapi.staticfiles import StaticFiles

from gcs.api.errors import problem, range_error_handler, unprocessable, validation_error_handler
from gcs.api.recordings import install as install_recording_api
from gcs.api.schemas import DisturbanceIn, GainsIn, ModesIn, PresetIn, SetpointIn, TrajectoryIn
from gcs.control.gains import PRESETS, AxisGains, GainSet, preset
from gcs.station import Station
from sim.environment import Environment
from sim.errors import RangeError

#: The dashboard's files: the repository's web/ folder, or GCS_WEB_DIR (used by the container
#: image, where the package is installed away from the source tree).
WEB_DIR = Path(os.environ.get("GCS_WEB_DIR", Path(__file__).resolve().parents[2] / "web"))
AXES = ("depth", "yaw")
STATUS_PERIOD_S = 1.0


def create_app(station: Station, web_dir: Path = WEB_DIR) -> FastAPI:
    @asynccontextmanager
    async def lifespan(app: FastAPI):
        await station.start()
        try:
            yield
        finally:
            await station.stop()

    app = FastAPI(title="L2ROV ground-control station", version="1.0.0", lifespan=lifespan,
                  description="Mission scripts depend on these names; changes are additive.")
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

    @app.get("/api/v1/telemetry")
    def telemetry():
        if core.last is None:
            raise HTTPException(503, "no telemetry yet: the loop has not ticked")
        return core.last.to_dict()

    @app.post("/api/v1/arm")
    def arm():
        core.arm()
        return station.status()

    @app.post("/api/v1/disarm")
    def disarm():
        core.disarm()
        return station.status()

    @app.get("/api/v1/modes")
    def get_modes():
        return station.modes()

    @app.put("/api/v1/modes")
    def put_modes(body: ModesIn):
        core.set_modes(auto_depth=body.auto_depth, auto_heading=body.auto_heading)
        return station.modes()

    @app.get("/api/v1/gains")
    def get_gains():
        return core.gains.to_json()

    @app.get("/api/v1/gains/presets")
    def get_presets():
        return {name: g.to_json() for name, g in PRESETS.items()}

    @app.put("/api/v1/gains/{axis}")
    def put_gains(axis: str, body: GainsIn):
        if axis not in AXES:
            return unprocessable([problem("axis", axis, f"axis = {axis!r} is not a closed-loop axis; "
                                                        f"allowed: {', '.join(AXES)}")])
        new = AxisGains.from_json(body.model_dump())
        gs = core.gains
        core.set_gains(GainSet(depth=new, yaw=gs.yaw) if axis == "depth" else GainSet(depth=gs.depth, yaw=new))
        return core.gains.to_json()

    @app.post("/api/v1/gains/preset")
    def post_preset(body: PresetIn):
        core.set_gains(preset(body.name))
        return core.gains.to_json()

    @app.get("/api/v1/setpoint")
    def get_setpoint():
        tel = core.last
        return {"depth_m": tel.depth_ref_m if tel else None, "yaw_deg": tel.yaw_ref_deg if tel else None}

    @app.put("/api/v1/setpoint")
    def put_setpoint(body: SetpointIn):
        core.set_setpoint(depth_m=body.depth_m, yaw_deg=body.yaw_deg)
        return {"depth_m": body.depth_m, "yaw_deg": body.yaw_deg}

    @app.post("/api/v1/trajectory")
    def post_trajectory(body: TrajectoryIn):
        if body.depth_m is None and body.yaw_deg is None:
            return unprocessable([problem("body", None, "give depth_m, yaw_deg or both")])
        core.set_trajectory(depth_m=body.depth_m, yaw_deg=body.yaw_deg)
        return station.trajectory()

    @app.get("/api/v1/trajectory")
    def get_trajectory():
        return station.trajectory()

    @app.delete("/api/v1/trajectory")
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

    @app.post("/api/v1/sim/disturbance")
    def post_disturbance(body: DisturbanceIn):
        _sim_only()
        env = Environment(buoyancy_n=body.buoyancy_n,
                          damping_scale={**dict.fromkeys(("surge", "sway", "heave", "roll", "pitch", "yaw"), 1.0),
                                         **body.damping_scale},
                          current_mps=tuple(body.current_mps))
        station.link.set_environment(env)
        return env.to_dict()

    @app.websocket("/api/v1/ws")
    async def ws(websocket: WebSocket):
        await websocket.accept()
        sub = station.hub.subscribe()
        station.pilot_opened(sub)

        def reply(obj: dict) -> None:
            if sub.queue.full():
                sub.queue.get_nowait()
            sub.queue.put_nowait(json.dumps(obj))

        async def sender():
            loop = asyncio.get_running_loop()
            next_status = loop.time()
            while True:
                timeout = max(0.0, next_status - loop.time())
                try:
                    text = await asyncio.wait_for(sub.queue.get(), timeout=timeout)
                    await websocket.send_text(text)
                except TimeoutError:
                    pass
                if loop.time() >= next_status:
                    next_status = loop.time() + STATUS_PERIOD_S
                    await websocket.send_text(station.status_message())

        async def receiver():
            while True:
                text = await websocket.receive_text()
                try:
                    handle_client_message(text)
                except RangeError as exc:
                    reply({"type": "error", "detail": [problem(exc.field, exc.value, str(exc))]})

        def handle_client_message(text: str) -> None:
            try:
                msg = json.loads(text)
            except ValueError:
                raise RangeError("message", text[:80], "a JSON object", "message is not valid JSON") from None
            if not isinstance(msg, dict):
                raise RangeError("message", msg, "a JSON object", "message must be a JSON object")
            kind = msg.get("type")
            if kind == "input":
                core.set_pilot_input(station.clock.now(), **{k: msg.get(k, 0.0)
                                                            for k in ("surge", "sway", "heave", "yaw")})
            elif kind == "rate":
                hz = msg.get("hz")
                top = station.loop.rate_hz
                if isinstance(hz, bool) or not isinstance(hz, (int, float)) or not math.isfinite(hz) \
                        or not 0 < hz <= top:
                    raise RangeError("hz", hz, f"(0, {top:g}]")
                sub.min_interval_s = 1.0 / hz
            else:
                raise RangeError("type", kind, "input, rate", f"type = {kind!r}: allowed: input, rate")

        tasks = [asyncio.create_task(sender()), asyncio.create_task(receiver())]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for t in tasks:
                t.cancel()
            for t in tasks:
                with contextlib.suppress(asyncio.CancelledError, WebSocketDisconnect, RuntimeError, Exception):
                    await t
            station.hub.unsubscribe(sub)
            station.pilot_closed(sub)

    install_recording_api(app, station)  # /api/v1/recordings, /api/v1/replay (gcs/api/recordings.py)
    if (web_dir / "node_modules").is_dir():
        app.mount("/vendor", StaticFiles(directory=web_dir / "node_modules"), name="vendor")
    if web_dir.is_dir():
        app.mount("/", StaticFiles(directory=web_dir, html=True), name="web")
    return app
