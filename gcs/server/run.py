"""`gcs run`: the station's server process on uvicorn, with its control process beside it.

The server (FastAPI, websockets, the viser 3D view, the recorder, replay and exports) talks to
the control loop through a control port (:mod:`gcs.server.control_port`): by default a control process
of its own, started here before uvicorn (so a vehicle link that cannot open is a start-up error,
exit 2) or found still flying from a server that died; with ``--single-process`` the loop runs
on this event loop instead.

uvicorn owns the process's signals: Ctrl-C or SIGTERM starts its graceful shutdown, whose
lifespan hook has the control loop disarm and command neutral thrust before everything stops.
The graceful-shutdown timeout is kept short so the whole stop takes well under 2 s even with
browsers still connected.
"""

from __future__ import annotations

import gc
import logging
import signal
import sys

import uvicorn

from gcs.server.api.app import create_app
from gcs.server.api.connection_guard import protocol as guarded_protocol
from gcs.server.api.ws import MAX_MESSAGE_BYTES
from gcs.server.config import StationConfig
from gcs.server.station import Station

log = logging.getLogger("gcs")


def make_view(vehicle, port: int):
    """The viser 3D view, on the loopback address whatever ``--host`` is: viser checks no token,
    so browsers reach it only through the station's ``/view3d/`` (gcs/server/api/view3d_proxy.py)."""
    from gcs.server.view3d import VehicleView, ViewGeometry

    return VehicleView(ViewGeometry.from_vehicle(vehicle), host="127.0.0.1", port=port)


def build_station(config: StationConfig, tokens) -> Station:
    """The station of ``config``, its control process launched (RuntimeError/ValueError say why
    it cannot be)."""
    from gcs.link.serial_link import parse_link_spec
    from gcs.server.control_port import ControlProcessPort
    from sim.vehicle import load_vehicle

    parse_link_spec(config.link)  # an unknown link is refused before anything starts
    vehicle = load_vehicle(config.vehicle)
    port = None
    if not config.single_process:
        port = ControlProcessPort(config)
        port.launch()
    else:
        from sim.dynamics import warm_up

        warm_up()
    view = None
    try:
        view = make_view(vehicle, config.viser_port) if config.view else None
        station = Station(vehicle, config=config, view=view, tokens=tokens, port=port)
    except Exception:
        if view is not None:
            view.close()
        if port is not None and port.proc is not None:
            port._kill()
        raise
    station.replayer.replay_only_file = config.replay_file
    return station


def run(config: StationConfig, tokens) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        station = build_station(config, tokens)
    except (ValueError, RuntimeError) as exc:
        print(f"gcs run: {exc}", file=sys.stderr)
        return 2
    if config.host not in ("127.0.0.1", "localhost", "::1"):
        log.warning("listening on %s without TLS: tokens and telemetry cross the network in clear "
                    "(the dashboard's port%s); put the station behind a TLS proxy or a trusted network",
                    config.host, "" if config.foxglove_port is None
                    else f" and the Foxglove port {config.foxglove_port}")
    app = create_app(station)
    # X-Forwarded-For only from the proxy the operator names (uvicorn would believe any local
    # client); slow clients are cut off and each address holds a bounded number of connections
    uv = uvicorn.Config(app, host=config.host, port=config.port, log_level="warning",
                        timeout_graceful_shutdown=1, ws_ping_interval=5, ws_ping_timeout=5,
                        ws_max_size=MAX_MESSAGE_BYTES, proxy_headers=config.trusted_proxy is not None,
                        forwarded_allow_ips=config.trusted_proxy or "",
                        http=guarded_protocol(config.client_timeout_s, 3 * config.client_timeout_s))
    server = uvicorn.Server(uv)
    # Everything built so far lives for the whole run: move it out of the collector's sight so
    # full collections stay short.
    gc.collect()
    gc.freeze()
    base = f"http://{config.host}:{config.port}/"
    print(f"gcs: pilot login    {base}?token={tokens.pilot}", flush=True)
    print(f"gcs: observer login {base}?token={tokens.observer}  (shareable: sees all, commands nothing)",
          flush=True)
    print(f"gcs: dashboard {base}  (API docs /docs; REST needs Authorization: Bearer <token>)", flush=True)
    if station.view is not None:
        print(f"gcs: 3D view {base}view3d/?token={tokens.observer}  (either token; viser itself on "
              f"127.0.0.1:{station.view.port} only)", flush=True)
    if config.foxglove_port is not None:
        print(f"gcs: Foxglove ws://{config.host}:{config.foxglove_port}/?token={tokens.observer}  (either token; "
              "the pilot's sets parameters; SDK server on 127.0.0.1 only)", flush=True)
    where = "in the server process" if config.single_process else (
        f"in the control process on {station.port.path}" + (" (reattached)" if station.port.reattached else ""))
    print(f"gcs: vehicle {station.vehicle.name} over {config.link}, {config.rate_hz:g} Hz, "
          f"time scale {config.time_scale:g}, control loop {where}", flush=True)
    print(f"gcs: replaying {config.replay_file} (replay only)" if config.replay_file
          else f"gcs: recordings {config.recordings}", flush=True)
    # uvicorn re-raises the stop signal once it has shut down; with these handlers in place that
    # re-raise only records it, so the process can report and exit 0 after a clean stop.
    stop_signals: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop_signals.append(signum))
    server.run()
    if not server.started:
        if station.view is not None:
            station.view.close()
        if not config.single_process:
            station.port._kill()
        print(f"gcs run: could not start on {config.host}:{config.port}", file=sys.stderr)
        return 1
    print("gcs: stopped", flush=True)
    return 0


def replay_refusal(path, check) -> str | None:
    """Why `gcs replay` will not show this file (one line), or None."""
    from gcs.recording import schemas

    if check.state == "unreadable":
        return f"holds no dive: {check.reason}"
    folder = path.resolve().parent
    if check.state == "incomplete":
        return (f"was cut short ({check.summary_text()}); `gcs run --recordings {folder}` salvages it into "
                f"a new file and keeps this one in {folder / 'quarantine'}")
    if check.state == "damaged":
        return (f"is damaged ({check.summary_text()}; {check.reason}); `gcs run --recordings {folder}` "
                f"salvages what reads into a new file and keeps this one in {folder / 'quarantine'}")
    if not check.message_counts.get(schemas.TELEMETRY):
        return "holds no telemetry to replay"
    return None


def replay(args, tokens) -> int:
    """`gcs replay FILE.mcap`: the dashboard and 3D view on one recording, replay only. A
    disarmed simulator of the recorded vehicle runs behind it; commands are refused."""
    from pathlib import Path

    from gcs.recording.scan import inspect
    from sim.vehicle import load_vehicle

    path = Path(args.file)
    if not path.is_file():
        print(f"gcs replay: {path}: no such file", file=sys.stderr)
        return 2
    why = replay_refusal(path, inspect(path))
    if why is not None:
        print(f"gcs replay: {path} {why}", file=sys.stderr)
        return 2
    vehicle = args.vehicle or inspect(path).metadata.get("dive", {}).get("vehicle") or "l2rov"
    try:
        load_vehicle(vehicle)
    except (ValueError, OSError):
        vehicle = "l2rov"
    config = StationConfig(vehicle=str(vehicle), host=args.host, port=args.port, viser_port=args.viser_port,
                           foxglove_port=None if args.no_foxglove else args.foxglove_port,
                           view=not args.no_view, recordings=None, replay_file=path.resolve(),
                           single_process=True)
    return run(config, tokens)
