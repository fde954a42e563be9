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


def step_line(state: dict, index: int) -> str:
    """``step 3/7  hold 20 s``: a step's line in the log of a run whose output is no terminal."""
    return f"step {index + 1}/{state['steps_total']}  {state['steps'][index]['label']}"


class Follower:
    """What `gcs mission run` prints while the mission flies (``on_progress`` of wait_mission).

    On a terminal, one progress bar redrawn in place. Anywhere else (a log, a pipe, CI), a
    redrawn bar would be five lines a second, so there is one line per step, printed once when
    the step is first seen (a step flown between two polls still gets its line, so a log lists
    every step), and one when the mission's state changes (``paused at step 3/7``, ``running at
    step 3/7``). The outcome is printed after, once."""

    def __init__(self, *, tty: bool, quiet: bool):
        self.tty, self.quiet = tty, quiet
        self.last_bar = ""
        self.step = -1  # the last step printed
        self.state = "running"  # the mission's state last printed (it starts running)

    def __call__(self, state: dict) -> None:
        if self.quiet:
            return
        if self.tty:
            line = progress_line(state)
            if line != self.last_bar:
                self.last_bar = line
                print("\r" + line.ljust(100), end="", flush=True)
            return
        index = min(state["step_index"], state["steps_total"] - 1)
        for i in range(self.step + 1, index + 1):
            print(step_line(state, i), flush=True)
        self.step = max(self.step, index)
        if state["active"] and state["state"] != self.state:  # an ended mission's outcome comes after
            self.state = state["state"]
            print(f"{self.state} at step {index + 1}/{state['steps_total']}", flush=True)

    def end(self) -> None:
        """Leave the terminal's progress bar's line before the outcome is printed."""
        if self.tty and not self.quiet:
            print()


def run(args) -> int:
    import httpx

    from gcs.client import Refused, Station, StationError
    from gcs.client.endpoints import settings

    follower = Follower(tty=sys.stdout.isatty(), quiet=args.quiet)
    try:
        url, token = settings(args.url, args.token, token_option="--token TOKEN")
        with Station(url, token, name="gcs mission") as st:
            state = st.start_mission(args.file)
            if not args.quiet:
                print(f"mission {state['name']!r} ({state['id']}): {state['steps_total']} steps", flush=True)
            final = st.wait_mission(state["id"], on_progress=follower)
    except Refused as exc:
        print(f"{args.file}: refused\n{_problems(exc.problems)}", file=sys.stderr)
        return 2
    except (StationError, ValueError, OSError, httpx.HTTPError) as exc:
        print(f"gcs mission run: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\nstopped following; the mission goes on in the station", file=sys.stderr)
        return 1
    follower.end()
    print(f"mission {final['name']!r}: {final['outcome']}: {final['reason']}")
    return 0 if final["outcome"] == "completed" else 1


def main(args) -> int:
    return check(args) if args.mission_command == "check" else run(args)
