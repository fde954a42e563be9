"""`gcs mission run FILE` (upload, follow with a progress bar, exit status from the outcome) and
`gcs mission check FILE` (the station's checks, offline).

Exit status: 0 when the mission completed (or the file is valid), 1 when it ended any other
way (aborted, pre-empted, timed out, failed), 2 when the file was refused or the station could
not be reached. Ctrl-C stops following, not the mission: it flies in the station.
"""

from __future__ import annotations

import argparse
import sys

BAR = 24


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="mission_command", required=True)
    run = sub.add_parser("run", help="upload a mission to a station and follow it")
    run.add_argument("file", help="the mission file (YAML or JSON)")
    run.add_argument("--url", help="the station (default: $GCS_URL, else http://127.0.0.1:8000)")
    run.add_argument("--token", help="the pilot token (default: $GCS_TOKEN)")
    run.add_argument("--quiet", action="store_true", help="print only the outcome")
    chk = sub.add_parser("check", help="validate a mission file offline")
    chk.add_argument("file", help="the mission file (YAML or JSON)")
    chk.add_argument("--vehicle", default="l2rov", help="vehicle preset or file (default l2rov)")
    chk.add_argument("--max-depth", type=float, default=None, metavar="M",
                     help="the station's maximum depth (default: the vehicle's rating)")
    chk.add_argument("--hardware", action="store_true", help="check for a hardware link (no disturbances)")


def _problems(items) -> str:
    return "\n".join(f"  {p.get('msg')}" for p in items)


def progress_line(state: dict) -> str:
    """``[#######.....] 3/7 hold 20 s  12.0/20.0 s  left 41 s`` for one GET of the mission."""
    done, total = state["steps_done"], state["steps_total"]
    step = state.get("step") or {}
    frac = done / total
    if step.get("progress") is not None and state["active"]:
        frac = (done + step["progress"]) / total
    filled = int(round(frac * BAR))
    parts = [f"[{'#' * filled}{'.' * (BAR - filled)}] {min(done + 1, total) if state['active'] else done}/{total}"]
    if step:
        parts.append(step["label"])
        if step.get("duration_s"):
            parts.append(f"{step['elapsed_s']:.1f}/{step['duration_s']:.1f} s")
        elif step.get("settled_s") is not None:
            parts.append(f"settled {step['settled_s']:.1f} s")
    if state.get("time_left_s") is not None and state["active"]:
        parts.append(f"left {state['time_left_s']:.0f} s")
    parts.append(state["state"])
    return "  ".join(parts)


def check(args) -> int:
    from gcs.mission import spec
    from sim.vehicle import load_vehicle

    try:
        m = spec.validate(spec.read_file(args.file), vehicle=load_vehicle(args.vehicle),
                          max_depth_m=args.max_depth, simulated=not args.hardware)
    except spec.MissionInvalid as exc:
        print(f"{args.file}: refused\n{_problems(exc.problems)}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"{args.file}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(f"{args.file}: mission {m.name!r}, {len(m.steps)} steps, valid")
    for i, s in enumerate(m.steps, 1):
        print(f"  {i:3d}. {spec.describe_step(s)}")
    return 0


def run(args) -> int:
    import httpx

    from gcs.client import Refused, Station, StationError

    tty = sys.stdout.isatty()
    last = [""]

    def show(state: dict) -> None:
        if args.quiet:
            return
        line = progress_line(state)
        if line == last[0]:
            return
        last[0] = line
        if tty:
            print("\r" + line.ljust(100), end="", flush=True)
        else:
            print(line, flush=True)

    try:
        with Station(args.url, args.token, name="gcs mission") as st:
            state = st.start_mission(args.file)
            if not args.quiet:
                print(f"mission {state['name']!r} ({state['id']}): {state['steps_total']} steps")
            final = st.wait_mission(state["id"], on_progress=show)
    except Refused as exc:
        print(f"{args.file}: refused\n{_problems(exc.problems)}", file=sys.stderr)
        return 2
    except (StationError, ValueError, OSError, httpx.HTTPError) as exc:
        print(f"gcs mission run: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\nstopped following; the mission goes on in the station", file=sys.stderr)
        return 1
    if tty and not args.quiet:
        print()
    print(f"mission {final['name']!r}: {final['outcome']}: {final['reason']}")
    return 0 if final["outcome"] == "completed" else 1


def main(args) -> int:
    return check(args) if args.mission_command == "check" else run(args)
