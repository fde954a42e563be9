"""`gcs run`: the station on uvicorn, with the viser 3D view in the same process.

uvicorn owns the process's signals: Ctrl-C or SIGTERM starts its graceful shutdown, whose
lifespan hook disarms and commands neutral thrust before the loop and the 3D view stop. The
graceful-shutdown timeout is kept short so the whole stop takes well under 2 s even with
browsers still connected.
"""

from __future__ import annotations

import gc
import logging
import os
import signal
import sys

import uvicorn

from gcs.api.app import create_app
from gcs.api.ws import MAX_MESSAGE_BYTES
from gcs.auth import Tokens
from gcs.recording.library import default_folder as default_recordings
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


def open_serial_link(spec, vehicle, args):
    """The serial link of ``--link serial:PATH[?baud=N]``, open (SerialLinkError if it cannot be)."""
    from gcs.link.serial_link import SerialLink

    link = SerialLink(spec.path, baud=spec.baud, rho_g=vehicle.water_density_kgm3 * vehicle.gravity_mps2,
                      sensor_rate_hz=vehicle.sensors.rate_hz)
    if args.time_scale != 1.0:
        raise ValueError(f"time_scale = {args.time_scale}: only the simulator can run faster than "
                         "real time; allowed with a serial link: 1")
    link.open()
    return link


def run(args) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    warm_up()
    from gcs.failsafe import FailsafeConfig
    from gcs.link.serial_link import SerialLinkError, parse_link_spec
    from sim.vehicle import load_vehicle

    link = view = None
    replay_file = getattr(args, "replay_file", None)  # gcs replay FILE: no recordings, no live mode
    recordings = None if replay_file else (getattr(args, "recordings", None) or default_recordings())
    try:
        spec = parse_link_spec(args.link)
        failsafe = FailsafeConfig.from_args(args)
        vehicle = load_vehicle(args.vehicle)
        tokens = Tokens.create(getattr(args, "token", None) or os.environ.get("GCS_TOKEN") or None,
                               getattr(args, "observer_token", None) or os.environ.get("GCS_OBSERVER_TOKEN")
                               or None)
        if spec.kind == "serial":
            link = open_serial_link(spec, vehicle, args)
        view = None if args.no_view else make_view(vehicle, args.host, args.viser_port)
        station = Station(vehicle, rate_hz=args.rate, time_scale=args.time_scale, view=view,
                          seed=args.seed, initial_depth_m=args.initial_depth, link=link,
                          failsafe=failsafe, recordings=recordings, tokens=tokens)
        station.recording.replayer.replay_only_file = replay_file
    except (ValueError, SerialLinkError) as exc:
        for part in (link, view):
            if part is not None:
                part.close()
        print(f"gcs run: {exc}", file=sys.stderr)
        return 2
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        log.warning("listening on %s without TLS: tokens and telemetry cross the network in clear; "
                    "put the station behind a TLS proxy or a trusted network", args.host)
    app = create_app(station)
    config = uvicorn.Config(app, host=args.host, port=args.port, log_level="warning",
                            timeout_graceful_shutdown=1, ws_ping_interval=5, ws_ping_timeout=5,
                            ws_max_size=MAX_MESSAGE_BYTES)
    server = uvicorn.Server(config)
    # Everything built so far lives for the whole run: move it out of the collector's sight so
    # full collections (which stop the control loop's thread) stay short.
    gc.collect()
    gc.freeze()
    base = f"http://{args.host}:{args.port}/"
    print(f"gcs: pilot login    {base}?token={tokens.pilot}", flush=True)
    print(f"gcs: observer login {base}?token={tokens.observer}  (shareable: sees all, commands nothing)",
          flush=True)
    print(f"gcs: dashboard {base}  (API docs /docs; REST needs Authorization: Bearer <token>)", flush=True)
    if view is not None:
        print(f"gcs: 3D view http://{args.host}:{view.port}/", flush=True)
    print(f"gcs: vehicle {vehicle.name} over {station.link.kind}, {args.rate:g} Hz, "
          f"time scale {args.time_scale:g}", flush=True)
    print(f"gcs: replaying {replay_file} (replay only)" if replay_file else f"gcs: recordings {recordings}",
          flush=True)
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


def replay(args) -> int:
    """`gcs replay FILE.mcap`: the dashboard and 3D view on one recording, replay only. A
    disarmed simulator of the recorded vehicle runs behind it; commands are refused."""
    from pathlib import Path

    from gcs.cli import _build_parser
    from gcs.recording.reader import is_complete, read_info
    from sim.vehicle import load_vehicle

    path = Path(args.file)
    if not path.is_file():
        print(f"gcs replay: {path}: no such file", file=sys.stderr)
        return 2
    if not is_complete(path):
        print(f"gcs replay: {path} is incomplete (not closed properly); start `gcs run --recordings "
              f"{path.parent}` once to recover it", file=sys.stderr)
        return 2
    vehicle = args.vehicle or read_info(path).metadata.get("dive", {}).get("vehicle") or "l2rov"
    try:
        load_vehicle(vehicle)
    except (ValueError, OSError):
        vehicle = "l2rov"
    argv = ["run", "--host", args.host, "--port", str(args.port), "--viser-port", str(args.viser_port),
            "--vehicle", str(vehicle)] + (["--no-view"] if args.no_view else [])
    run_args = _build_parser().parse_args(argv)
    run_args.replay_file = path.resolve()
    run_args.token, run_args.observer_token = args.token, args.observer_token
    return run(run_args)
