"""``gcs device --mavlink ENDPOINT``: the virtual ArduSub vehicle as a process.

Prints the endpoint's address as its first line of stdout, serves until SIGINT or SIGTERM, then
prints one JSON line summarising what it received (the benchmark reads it).
"""

from __future__ import annotations

import json
import signal
import sys
import threading

from gcs.devices.ardusub.endpoint import open_endpoint, serve
from gcs.devices.ardusub.vehicle import VirtualArduSub
from sim.vehicle import load_vehicle


def main(args) -> int:
    def log(msg: str) -> None:
        print(f"gcs device: {msg}", file=sys.stderr, flush=True)

    try:
        vehicle = load_vehicle(args.vehicle or "bluerov2")
        vv = VirtualArduSub(vehicle, seed=args.seed, initial_depth_m=args.initial_depth, sysid=args.sysid,
                            prearm_failure=args.prearm_failure, message_interval=not args.no_message_interval,
                            log=log, silent_after_s=args.silent_after, garbage_every_s=args.garbage_every,
                            firmware=getattr(args, "firmware", "4.1"), gcs_sysid=getattr(args, "gcs_sysid", None),
                            js_gain=getattr(args, "js_gain", None),
                            water_baro=getattr(args, "water_baro", 1))
        endpoint = open_endpoint(args.mavlink)
    except ValueError as exc:
        print(f"gcs device: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"gcs device: cannot open {args.mavlink}: {exc}", file=sys.stderr)
        return 1
    from gcs.flight.process import realtime
    from sim.dynamics import warm_up

    warm_up()
    # the vehicle has hardware of its own: below the station's loop, above everything else
    rt = realtime(priority=5)
    if not rt["realtime"]:
        log(f"not real-time: {rt.get('why')}")
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.set())
    host, port = endpoint.address[:2]
    print(f"serial:{port}" if host == "serial" else f"{args.mavlink.split(':')[0]}:{host}:{port}", flush=True)
    log(f"virtual ArduSub {vv.version} {vehicle.name} (system {args.sysid}, GCS "
        f"{int(vv.params[vv.gcs_sysid_param])}, frame {vehicle.ardusub.frame_config}, joystick gain "
        f"{vv.joystick.gain:g}) on {args.mavlink}")
    try:
        serve(endpoint, vv, stop, log=log)
    finally:
        endpoint.close()
        print(json.dumps(vv.summary()), flush=True)
        log("stopped")
    return 0
