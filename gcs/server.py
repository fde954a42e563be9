"""`gcs run`: the station on uvicorn, with the viser 3D view in the same process.

uvicorn owns the process's signals: Ctrl-C or SIGTERM starts its graceful shutdown, whose
lifespan hook disarms and commands neutral thrust before the loop and the 3D view stop. The
graceful-shutdown timeout is kept short so the whole stop takes well under 2 s even with
browsers still connected.
"""

from __future__ import annotations

import logging
import signal
import sys

import uvicorn

from gcs.api.app import create_app
from gcs.station import Station
from sim.dynamics import warm_up
from sim.simulator import DEFAULT_FLOOR_M

log = logging.getLogger("gcs")


def make_view(station_vehicle, host: str, port: int):
    from gcs.view3d import VehicleView, ViewGeometry

    v = station_vehicle
    geometry = ViewGeometry(
        hull_size_m=v.hull_size_m,
        thruster_positions_m=tuple(t.position_m for t in v.thrusters),
        thruster_directions=tuple(t.direction for t in v.thrusters),
        thruster_limits_n=tuple(t.max_forward_n for t in v.thrusters),
        floor_depth_m=DEFAULT_FLOOR_M,
    )
    return VehicleView(geometry, host=host, port=port)


def run(args) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    warm_up()
    if args.link != "sim":
        print(f"link = {args.link!r} is not available in this version; allowed: sim", file=sys.stderr)
        return 2
    from sim.vehicle import load_vehicle

    try:
        vehicle = load_vehicle(args.vehicle)
        view = None if args.no_view else make_view(vehicle, args.host, args.viser_port)
        station = Station(vehicle, rate_hz=args.rate, time_scale=args.time_scale, view=view,
                          seed=args.seed, initial_depth_m=args.initial_depth)
    except ValueError as exc:
        print(f"gcs run: {exc}", file=sys.stderr)
        return 2
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        log.warning("listening on %s without TLS or access control: anyone on this network can fly "
                    "the vehicle", args.host)
    app = create_app(station)
    config = uvicorn.Config(app, host=args.host, port=args.port, log_level="warning",
                            timeout_graceful_shutdown=1, ws_ping_interval=5, ws_ping_timeout=5)
    server = uvicorn.Server(config)
    print(f"gcs: dashboard http://{args.host}:{args.port}/  (API docs /docs)", flush=True)
    if view is not None:
        print(f"gcs: 3D view http://{args.host}:{view.port}/", flush=True)
    print(f"gcs: vehicle {vehicle.name} over {station.link.kind}, {args.rate:g} Hz, "
          f"time scale {args.time_scale:g}", flush=True)
    # uvicorn re-raises the stop signal once it has shut down; with these handlers in place that
    # re-raise only records it, so the process can report and exit 0 after a clean stop.
    stop_signals: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop_signals.append(signum))
    server.run()
    if not server.started:
        if view is not None:
            view.close()
        print(f"gcs run: could not listen on {args.host}:{args.port}", file=sys.stderr)
        return 1
    print("gcs: stopped", flush=True)
    return 0
