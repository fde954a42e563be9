"""The `gcs` command: run the station, replay a dive, a virtual vehicle, reproduce the paper, benchmark.

The command line is the only place that knows about argparse: it turns options into a
:class:`gcs.server.config.StationConfig` (and a :class:`gcs.flight.failsafe.FailsafeConfig`, one option per
field of it), which the server takes.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path

from gcs.flight.failsafe.config import FailsafeConfig


def add_failsafe_arguments(parser: argparse.ArgumentParser) -> None:
    """One ``gcs run`` option per FailsafeConfig field, with the default and unit in the help."""
    g = parser.add_argument_group("failsafes (see docs/failsafes.md)")
    for f in dataclasses.fields(FailsafeConfig):
        m = f.metadata
        kind = {"int": int, "float": float, "str": str}[str(f.type).split(" ")[0]]
        default = "the vehicle's rating" if f.default is None else f"{f.default:g}" if isinstance(
            f.default, float) else str(f.default)
        unit = f" {m['unit']}" if m["unit"] and f.default is not None else ""
        metavar = None if m["allowed"] else (m["unit"] or "X").upper().replace("PERIODS", "N")
        g.add_argument(m["flag"], dest=f"failsafe_{f.name}", type=kind, default=None, metavar=metavar,
                       choices=m["allowed"], help=f"{m['help']} (default {default}{unit})")


def failsafe_from_args(args: argparse.Namespace) -> FailsafeConfig:
    given = {f.name: getattr(args, f"failsafe_{f.name}", None) for f in dataclasses.fields(FailsafeConfig)}
    return FailsafeConfig(**{k: v for k, v in given.items() if v is not None})


def add_foxglove_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--foxglove-port", type=int, default=8765, metavar="PORT",
                   help="Foxglove's WebSocket protocol on --host:PORT, with the station's tokens (8765)")
    p.add_argument("--no-foxglove", action="store_true", help="serve no Foxglove port")


def foxglove_port(args: argparse.Namespace) -> int | None:
    return None if args.no_foxglove else args.foxglove_port


def _build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="gcs", description="Ground-control station for small ROVs/AUVs")
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="start the station (dashboard, API, 3D view, control loop)")
    run.add_argument("--host", default="127.0.0.1")
    run.add_argument("--port", type=int, default=8000)
    run.add_argument("--viser-port", type=int, default=8080, help="3D view port (viser moves to the next free one)")
    run.add_argument("--vehicle", default="l2rov", help="preset name (l2rov, bluerov2) or a vehicle file")
    run.add_argument("--link", default="sim", help="sim (default), serial:PATH[?baud=N] (e.g. serial:/dev/ttyUSB0), or "
                          "mavlink:URL for ArduSub (e.g. mavlink:udpin:0.0.0.0:14550; docs/ardusub.md)")
    run.add_argument("--rate", type=float, default=20.0, help="control rate, Hz, 10-100 (default 20)")
    run.add_argument("--time-scale", type=float, default=1.0, help="simulated world speed (simulator only)")
    run.add_argument("--seed", type=int, default=0, help="sensor-noise seed of the simulator")
    run.add_argument("--initial-depth", type=float, default=0.0, help="simulator start depth, m")
    run.add_argument("--no-view", action="store_true", help="do not start the 3D view")
    add_foxglove_arguments(run)
    run.add_argument("--token", help="the pilot token (default: $GCS_TOKEN, else a generated one)")
    run.add_argument("--observer-token", help="the observer token (default: $GCS_OBSERVER_TOKEN, else generated)")
    run.add_argument("--recordings", metavar="DIR",
                     help="dive recordings folder (default: recordings in the user data directory)")
    run.add_argument("--single-process", action="store_true",
                     help="run the control loop inside the server process (debugging, benchmark baseline)")
    run.add_argument("--control-socket", metavar="PATH",
                     help="the control process's socket (default: one per --port in the user runtime dir)")
    run.add_argument("--orphan-timeout", type=float, default=30.0, metavar="S",
                     help="a control process left without any server for S seconds disarms and exits (30)")
    run.add_argument("--gains", metavar="FILE", help="start with these gains (a preset name or a gain file, "
                                                     "e.g. from gcs tune --out)")
    # access: proxies and slow clients (docs/access.md)
    run.add_argument("--trusted-proxy", metavar="ADDR",
                     help="believe X-Forwarded-For only from this address (a local TLS proxy); default: never")
    run.add_argument("--client-timeout", type=float, default=10.0, metavar="S",
                     help="a request's headers must arrive within S seconds, its body within 3 S (10)")
    run.add_argument("--model", metavar="FILE",
                     help="vehicle overlay (gcs identify --out) as the nominal model of the controller")
    add_failsafe_arguments(run)

    d = sub.add_parser("device", help="the simulator as a virtual vehicle board on a serial port or a pty, "
                                      "or as a virtual ArduSub vehicle over MAVLink (--mavlink)")
    from gcs.devices.board.cli import add_arguments as add_device_arguments

    add_device_arguments(d)
    fw = d.add_argument_group("--mavlink firmware (virtual ArduSub)")
    fw.add_argument("--firmware", choices=("4.1", "4.7"), default="4.1",
                    help="the ArduSub generation to play: 4.1 (SYSID_MYGCS, fixed 2.5 s GCS failsafe; reports "
                         "4.1.2) or 4.7 (MAV_GCS_SYSID, FS_GCS_TIMEOUT; reports 4.7.0-dev) (4.1)")
    fw.add_argument("--gcs-sysid", type=int, default=None, metavar="N",
                    help="the ground station's system id the vehicle obeys (SYSID_MYGCS / MAV_GCS_SYSID; 255)")
    fw.add_argument("--js-gain", type=float, default=None, metavar="G",
                    help="JS_GAIN_DEFAULT before boot: the joystick gain the vehicle starts with (0.5); "
                         "outside JS_GAIN_MIN..JS_GAIN_MAX (0.25..1) the firmware starts mid-ladder instead")
    fw.add_argument("--water-baro", type=int, choices=(0, 1, 2), default=1, metavar="N",
                    help="the barometer instance that is the water sensor (Bar30): 0 SCALED_PRESSURE, "
                         "1 SCALED_PRESSURE2 (a Pixhawk's external I2C, the default), 2 SCALED_PRESSURE3")

    rp = sub.add_parser("replay", help="open a dive recording (.mcap) in the dashboard, replay only")
    rp.add_argument("file", help="the .mcap file of a dive")
    rp.add_argument("--host", default="127.0.0.1")
    rp.add_argument("--port", type=int, default=8000)
    rp.add_argument("--viser-port", type=int, default=8080)
    rp.add_argument("--vehicle", default=None, help="vehicle of the 3D view (default: the recorded one)")
    rp.add_argument("--no-view", action="store_true", help="do not start the 3D view")
    add_foxglove_arguments(rp)
    rp.add_argument("--token", help="the pilot token (default: $GCS_TOKEN, else a generated one)")
    rp.add_argument("--observer-token", help="the observer token (default: $GCS_OBSERVER_TOKEN, else generated)")

    r = sub.add_parser("reproduce", help="re-run the paper's experiments in simulation")
    r.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    r.add_argument("--plots", metavar="DIR", help="write PNG figures in the manner of Figs 5, 10-13 "
                                                  "(needs the 'paper' extra: matplotlib)")
    r.add_argument("--seed", type=int, default=1, help="sensor-noise seed (default 1)")

    from gcs.tuning.cli import add_parsers as add_tuning_parsers

    add_tuning_parsers(sub)  # gcs study, gcs tune

    ms = sub.add_parser("mission", help="run a mission file on a station, or check one offline")
    from gcs.mission.cli import add_arguments as add_mission_arguments

    add_mission_arguments(ms)

    idf = sub.add_parser("identify", help="identify the vehicle's heave and yaw parameters from a dive")
    idf.add_argument("dive", help="a dive file (.mcap) or a dive id of the dive log")
    idf.add_argument("--axes", help="heave, yaw or heave,yaw (default: every axis the dive can give)")
    idf.add_argument("--json", action="store_true", help="print one JSON object")
    idf.add_argument("--plots", metavar="DIR", help="write measured-against-predicted and residual plots "
                                                    "(needs the 'paper' extra: matplotlib)")
    idf.add_argument("--out", metavar="FILE", help="write the vehicle overlay (TOML) for gcs run --model")
    idf.add_argument("--recordings", metavar="DIR", help="the dive log's folder, for a dive id")

    from gcs.offline.bench import BENCHMARKS

    b = sub.add_parser("bench", help="print speed figures")
    b.add_argument("what", nargs="?", default="sim", choices=list(BENCHMARKS),
                   help="sim: simulator and reproduction; loop: station loop jitter and latency; "
                        "recording: dive recorder cost, open and seek time; tune: batch closed-loop runs; "
                        "mavlink: ATTITUDE-to-MANUAL_CONTROL latency against the virtual ArduSub; "
                        "mission: loop jitter with and without a mission flying; "
                        "identify: identification of a perturbed simulated vehicle, and its model flown")
    b.add_argument("--quick", action="store_true", help="shorter runs")
    b.add_argument("--soak", type=float, default=0.0, metavar="S",
                   help="loop: also run S seconds at 20 Hz and report missed deadlines")
    b.add_argument("--stress", action="store_true",
                   help="loop: the loaded run (websocket clients, browser, exports, replay, CPU hogs), "
                        "control process with and without real-time scheduling, and in-process")
    b.add_argument("--duration", type=float, default=600.0, metavar="S",
                   help="loop --stress: seconds per configuration (default 600); mavlink: measured "
                        "seconds (default 300 there)")
    b.add_argument("--direct", action="store_true",
                   help="mavlink: the virtual vehicle sending straight to the station, without the router")
    b.add_argument("--dask", type=int, default=0, metavar="N",
                   help="tune: also time an N-run study on a 2-worker local Dask cluster against in-process")
    return p


def tokens_from_args(args):
    from gcs.server.auth import Tokens

    return Tokens.create(getattr(args, "token", None) or os.environ.get("GCS_TOKEN") or None,
                         getattr(args, "observer_token", None) or os.environ.get("GCS_OBSERVER_TOKEN") or None)


def config_from_run_args(args):
    """The StationConfig of `gcs run`'s options (RangeError/ValueError name what is wrong)."""
    from gcs.recording.library import default_folder
    from gcs.server.config import StationConfig

    return StationConfig(
        vehicle=args.vehicle, link=args.link, rate_hz=args.rate, time_scale=args.time_scale,
        seed=args.seed, initial_depth_m=args.initial_depth, failsafe=failsafe_from_args(args),
        host=args.host, port=args.port, viser_port=args.viser_port, view=not args.no_view,
        foxglove_port=foxglove_port(args),
        recordings=Path(args.recordings) if args.recordings else default_folder(),
        single_process=args.single_process,
        control_socket=Path(args.control_socket) if args.control_socket else None,
        orphan_timeout_s=args.orphan_timeout, gains=_gains_arg(args.gains),
        trusted_proxy=args.trusted_proxy, client_timeout_s=args.client_timeout,
        model=args.model)


def _gains_arg(ref):
    """The --gains of `gcs run` as GainSet JSON (it crosses to the control process)."""
    if ref is None:
        return None
    from gcs.control.gains import load_gains

    return load_gains(ref).to_json()


def main(argv: list[str] | None = None) -> int:
    args = _build_parser().parse_args(argv)
    if args.command == "run":
        from gcs.server.run import run

        try:
            config, tokens = config_from_run_args(args), tokens_from_args(args)
        except ValueError as exc:
            print(f"gcs run: {exc}", file=sys.stderr)
            return 2
        return run(config, tokens)
    if args.command == "replay":
        from gcs.server.run import replay

        try:
            tokens = tokens_from_args(args)
        except ValueError as exc:
            print(f"gcs replay: {exc}", file=sys.stderr)
            return 2
        return replay(args, tokens)
    if args.command == "device":
        from gcs.devices.board.cli import main as device_main

        return device_main(args)
    if args.command == "reproduce":
        from gcs.offline.paper.reproduce import main as reproduce_main

        return reproduce_main(args)
    if args.command in ("study", "tune"):
        from gcs.tuning.cli import main as tuning_main

        return tuning_main(args)
    if args.command == "mission":
        from gcs.mission.cli import main as mission_main

        return mission_main(args)
    if args.command == "identify":
        from gcs.identify.report import main as identify_main

        return identify_main(args)
    if args.command == "bench":
        from gcs.offline.bench import main as bench_main

        return bench_main(args)
    return 2


if __name__ == "__main__":
    sys.exit(main())
