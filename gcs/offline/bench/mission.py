"""`gcs bench mission`: what a flying mission costs the control loop.

The mission runner is an asyncio task of the server (gcs/mission/runner.py) that reads every
telemetry sample and sends the loop commands. This starts one `gcs run` (50 Hz, no 3D view),
arms it holding depth and heading, and measures the loop over alternating windows of the same
length: without a mission, then with one flying (a depth move, settling, holds, heading moves:
a command every few seconds and every sample read), three times each. The loop's own status
gives its wake-up jitter over each window (``?window_ticks``), so the two columns compare the
same station in the same minutes.
"""

from __future__ import annotations

import statistics
import tempfile
import time

from gcs.offline.bench.launch import StationProcess

RATE_HZ = 50.0
MISSION = {"name": "bench", "steps": [
    {"type": "goto", "depth_m": 0.5, "duration_s": 3.0},
    {"type": "wait_settled", "depth_tol_m": 0.05, "yaw_tol_deg": 5.0, "for_s": 1.0},
    {"type": "hold", "duration_s": 2.0},
    {"type": "goto", "yaw_deg": 90.0, "duration_s": 3.0},
    {"type": "goto", "depth_m": 0.3, "yaw_deg": 0.0, "duration_s": 3.0},
] * 20}


def _window(st, seconds: float) -> dict:
    time.sleep(seconds)
    loop = st.status(window_ticks=int(seconds * RATE_HZ))["loop"]
    return {k: loop[k] for k in ("jitter_p50_ms", "jitter_p99_ms", "missed_deadlines")}


def main(args) -> int:
    from gcs.client import Station

    seconds = 5.0 if args.quick else 20.0
    rows = {"no mission": [], "mission flying": []}
    with tempfile.TemporaryDirectory(prefix="gcs-bench-") as rec:
        station = StationProcess("--rate", f"{RATE_HZ:g}", "--recordings", rec, "--initial-depth", "0.3")
        try:
            with Station(station.url, station.token) as st:
                st.arm()
                st.set_modes(auto_depth=True, auto_heading=True)
                for _ in range(3):
                    rows["no mission"].append(_window(st, seconds))
                    run = st.start_mission(MISSION)
                    rows["mission flying"].append(_window(st, seconds))
                    state = st.mission(run["id"])
                    if state["active"]:
                        st.abort_mission(run["id"])
                    else:  # pre-empted (a loop stall on a loaded machine is a critical event)
                        print(f"the mission ended during the window: {state['outcome']}: {state['reason']}")
                st.disarm()
        finally:
            station.stop()
            station.log_path.unlink(missing_ok=True)
    print(f"loop at {RATE_HZ:g} Hz, {seconds:g} s windows, median of 3 (ms)")
    print(f"{'':16} {'jit p50':>8} {'jit p99':>8}")
    for name, ws in rows.items():
        med = {k: statistics.median(w[k] for w in ws) for k in ("jitter_p50_ms", "jitter_p99_ms")}
        print(f"{name:16} {med['jitter_p50_ms']:>8.3f} {med['jitter_p99_ms']:>8.3f}")
    print(f"missed deadlines over the whole run: {rows['mission flying'][-1]['missed_deadlines']}")
    return 0
