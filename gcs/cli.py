"""The `gcs` command: run the station, reproduce the paper, benchmark."""

from __future__ import annotations

import argparse
import sys


def _build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="gcs", description="Ground-control station for small ROVs/AUVs")
    sub = p.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="start the station (dashboard, API, 3D view, control loop)")
    run.add_argument("--host", default="127.0.0.1")
    run.add_argument("--port", type=int, default=8000)
    run.add_argument("--viser-port", type=int, default=8080, help="3D view port (viser moves to the next free one)")
    run.add_argument("--vehicle", default="l2rov", help="preset name (l2rov, bluerov2) or a vehicle file")
    run.add_argument("--link", default="sim", help="sim (default) or serial:PATH[?baud=N], e.g. serial:/dev/ttyUSB0")
    run.add_argument("--rate", type=float, default=20.0, help="control rate, Hz, 10-100 (default 20)")
    run.add_argument("--time-scale", type=float, default=1.0, help="simulated world speed (simulator only)")
    run.add_argument("--seed", type=int, default=0, help="sensor-noise seed of the simulator")
    run.add_argument("--initial-depth", type=float, default=0.0, help="simulator start depth, m")
    run.add_argument("--no-view", action="store_true", help="do not start the 3D view")
    run.add_argument("--token", help="the pilot token (default: $GCS_TOKEN, else a generated one)")
    run.add_argument("--observer-token", help="the observer token (default: $GCS_OBSERVER_TOKEN, else generated)")
    run.add_argument("--recordings", metavar="DIR",
                     help="dive recordings folder (default: recordings in the user data directory)")
    from gcs.failsafe import FailsafeConfig

    FailsafeConfig.add_arguments(run)

    d = sub.add_parser("device", help="the simulator as a virtual vehicle board on a serial port or a pty")
    from gcs.device import add_arguments as add_device_arguments

    add_device_arguments(d)

    rp = sub.add_parser("replay", help="open a dive recording (.mcap) in the dashboard, replay only")
    rp.add_argument("file", help="the .mcap file of a dive")
    rp.add_argument("--host", default="127.0.0.1")
    rp.add_argument("--port", type=int, default=8000)
    rp.add_argument("--viser-port", type=int, default=8080)
    rp.add_argument("--vehicle", default=None, help="vehicle of the 3D view (default: the recorded one)")
    rp.add_argument("--no-view", action="store_true", help="do not start the 3D view")
    rp.add_argument("--token", help="the pilot token (default: $GCS_TOKEN, else a generated one)")
    rp.add_argument("--observer-token", help="the observer token (default: $GCS_OBSERVER_TOKEN, else generated)")

    r = sub.add_parser("reproduce", help="re-run the paper's experiments in simulation")
    r.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    r.add_argument("--plots", metavar="DIR", help="write PNG figures in the manner of Figs 5, 10-13")
    r.add_argument("--seed", type=int, default=1, help="sensor-noise seed (default 1)")

    b = sub.add_parser("bench", help="print speed figures")
    b.add_argument("what", nargs="?", default="sim", choices=["sim", "loop", "recording"],
                   help="sim: simulator and reproduction; loop: station loop jitter and latency; "
                        "recording: dive recorder cost, open and seek time")
    b.add_argument("--quick", action="store_true", help="shorter runs")
    b.add_argument("--soak", type=float, default=0.0, metavar="S",
                   help="loop: also run S seconds at 20 Hz and report missed deadlines")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _build_parser().parse_args(argv)
    if args.command == "run":
        from gcs.server import run

        return run(args)
    if args.command == "replay":
        from gcs.server import replay

        return replay(args)
    if args.command == "device":
        from gcs.device import main as device_main

        return device_main(args)
    if args.command == "reproduce":
        from gcs.reproduce import main as reproduce_main

        return reproduce_main(args)
    if args.command == "bench" and args.what == "recording":
        from gcs.bench_recording import main as recording_bench_main

        return recording_bench_main(args)
    if args.command == "bench":
        from gcs import bench

        return bench.main(args)
    return 2


if __name__ == "__main__":
    sys.exit(main())
