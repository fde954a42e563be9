"""`gcs device`: the command-line face of the virtual board, its options and its life cycle
(open the port, print its path, serve until SIGINT or SIGTERM, tidy up the symlink).

Kept out of the board and transport modules so they import nothing of argparse, signals or
stdout, and the station's own CLI only needs :func:`add_arguments` and :func:`main`.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading

from gcs.devices.board.board import VirtualVehicle
from gcs.devices.board.faults import Faults
from gcs.devices.board.realtime import serve
from gcs.devices.board.transports import PtyTransport, SerialTransport
from gcs.link import protocol as proto
from sim.vehicle import load_vehicle


def add_arguments(p: argparse.ArgumentParser) -> None:
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--pty", action="store_true",
                       help="create a pseudo-terminal; its path is the first line of stdout")
    where.add_argument("--port", help="serve a real serial port, e.g. /dev/ttyUSB0")
    where.add_argument("--mavlink", metavar="ENDPOINT",
                       help="a virtual ArduSub vehicle (bluerov2) speaking MAVLink on tcp:HOST:PORT, "
                            "udpout:HOST:PORT, udpin:HOST:PORT, pty or serial:PATH (see gcs/devices/ardusub)")
    p.add_argument("--symlink", metavar="PATH",
                   help="with --pty: also make PATH a symlink to it (a stable path across restarts)")
    p.add_argument("--baud", type=int, default=proto.DEFAULT_BAUD, help="line rate, also the pty's pacing (115200)")
    p.add_argument("--vehicle", default=None, help="preset name or vehicle file (l2rov; bluerov2 with --mavlink)")
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed")
    p.add_argument("--initial-depth", type=float, default=0.0, help="start depth, m")
    p.add_argument("--rate", type=float, default=None, help="sensor rate, Hz (default: the vehicle's)")
    p.add_argument("--name", default=None, help="board name in Hello (default: the vehicle's)")
    p.add_argument("--pressure-only", action="store_true", help="send depth_m as NaN: the station derives it")
    f = p.add_argument_group("fault injection (vehicle time, s)")
    f.add_argument("--leak-after", type=float, metavar="S", help="the leak sensor goes wet")
    f.add_argument("--depth-fails-after", type=float, metavar="S", help="pressure and depth become NaN")
    f.add_argument("--depth-freezes-after", type=float, metavar="S",
                   help="pressure and depth repeat their reading of that moment (a stuck sensor)")
    f.add_argument("--heading-freezes-after", type=float, metavar="S",
                   help="the heading repeats its reading of that moment")
    f.add_argument("--battery-sag", type=float, default=0.0, metavar="V_PER_S", help="battery voltage drop rate")
    f.add_argument("--silent-after", type=float, metavar="S",
                   help="the board stops sending (port stays open); --mavlink: S after the first "
                        "message from a ground station")
    f.add_argument("--protocol-version", type=int, default=proto.PROTOCOL_VERSION,
                   help="play a board of another protocol version")
    m = p.add_argument_group("--mavlink (virtual ArduSub)")
    m.add_argument("--sysid", type=int, default=1, help="the vehicle's MAVLink system id (1)")
    m.add_argument("--prearm-failure", metavar="TEXT", help="refuse to arm, saying 'PreArm: TEXT'")
    m.add_argument("--no-message-interval", action="store_true",
                   help="answer MAV_CMD_SET_MESSAGE_INTERVAL as unsupported (older firmware)")
    m.add_argument("--garbage-every", type=float, metavar="S",
                   help="every S seconds send random bytes, a truncated packet and one with a bad CRC")


def _symlink(target: str, link: str) -> None:
    tmp = f"{link}.{os.getpid()}.tmp"
    os.symlink(target, tmp)
    os.replace(tmp, link)  # atomic: a station never sees the path missing mid-restart


def main(args: argparse.Namespace) -> int:
    def log(msg: str) -> None:
        print(f"gcs device: {msg}", file=sys.stderr, flush=True)

    if args.mavlink:
        from gcs.devices.ardusub.cli import main as ardusub_main

        return ardusub_main(args)
    try:
        vehicle = load_vehicle(args.vehicle or "l2rov")
        if args.baud <= 0:
            raise ValueError(f"baud = {args.baud} must be a positive integer")
        faults = Faults(leak_after_s=args.leak_after, depth_fails_after_s=args.depth_fails_after,
                        battery_sag_vps=args.battery_sag, silent_after_s=args.silent_after,
                        depth_freezes_after_s=args.depth_freezes_after,
                        heading_freezes_after_s=args.heading_freezes_after)
        vv = VirtualVehicle(vehicle, seed=args.seed, initial_depth_m=args.initial_depth, faults=faults,
                            sensor_rate_hz=args.rate, name=args.name or vehicle.name,
                            protocol_version=args.protocol_version, pressure_only=args.pressure_only,
                            log=log)
    except ValueError as exc:
        print(f"gcs device: {exc}", file=sys.stderr)
        return 2
    from gcs.flight.process import realtime
    from sim.dynamics import warm_up

    warm_up()
    # the board is firmware on a processor of its own: below the station's loop, above the rest
    rt = realtime(priority=5)
    if not rt["realtime"]:
        log(f"not real-time: {rt.get('why')}")
    try:
        transport = PtyTransport.open() if args.pty else SerialTransport(args.port, args.baud)
    except Exception as exc:
        print(f"gcs device: cannot open port: {exc}", file=sys.stderr)
        return 1
    path = transport.path
    if args.pty and args.symlink:
        _symlink(transport.path, args.symlink)
        path = args.symlink
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.set())
    print(path, flush=True)
    log(f"{vehicle.name} on {transport.path}, {args.baud} baud, sensors at {1 / vv.sensor_period_s:g} Hz, "
        f"protocol version {vv.version}")
    try:
        serve(transport, vv, baud=args.baud, stop=stop)
    finally:
        transport.close()
        if args.pty and args.symlink:
            try:
                if os.readlink(args.symlink) == transport.path:
                    os.unlink(args.symlink)
            except OSError:
                pass
        log("stopped")
    return 0
