"""`gcs bench mavlink`: from an ATTITUDE arriving to the MANUAL_CONTROL it causes leaving.

Starts ``gcs device --mavlink udpout:...`` (the virtual ArduSub at its firmware's defaults) behind
a router that forwards as BlueOS's mavlink-router does (:mod:`gcs.devices.ardusub.router`, a process of
its own, as on the vehicle's companion computer; ``--direct``: no router, the vehicle sending
straight to the station) and
``gcs run --link mavlink:udpout:... --rate 50``, brings the vehicle to full authority (its pilot
gain starts at 0.5), arms, holds depth and heading with NLPD+, and flies for ``--duration``
seconds (300 unless given). The station measures each
MANUAL_CONTROL from the arrival of the ATTITUDE it was computed from to the moment it was
written to the socket (``link.latency`` in the status); a period whose MANUAL_CONTROL reused an
ATTITUDE already used is counted as stale. The virtual vehicle counts MANUAL_CONTROL gaps longer
than 1.5 periods; the loop counts its missed deadlines.
"""

from __future__ import annotations

import time

from gcs.devices.ardusub.process import ArduSubProcess, RouterProcess
from gcs.offline.bench.launch import StationProcess, free_port

RATE_HZ = 50.0
WARM_UP_S = 3.0


def main(args) -> int:
    duration = 300.0 if args.duration == 600.0 else args.duration  # --duration's default is loop's
    if args.quick:
        duration = 30.0
    router = None
    if getattr(args, "direct", False):
        port = free_port()
        device = ArduSubProcess(f"udpout:127.0.0.1:{port}")
        link = f"mavlink:udpin:127.0.0.1:{port}"
    else:
        router = RouterProcess("udpin:127.0.0.1:0", "udpin:127.0.0.1:0")
        vehicle_port, station_port = router.ports
        device = ArduSubProcess(f"udpout:127.0.0.1:{vehicle_port}")
        link = f"mavlink:udpout:127.0.0.1:{station_port}"
    station = StationProcess("--vehicle", "bluerov2", "--link", link, "--rate", f"{RATE_HZ:g}", "--battery-min", "14")
    try:
        api = station.client
        while api.get("/api/v1/status").json()["link"].get("params", {}).get("state") != "done":
            time.sleep(0.1)
        api.post("/api/v1/vehicle/authority").raise_for_status()
        while api.get("/api/v1/status").json()["link"]["authority"]["pilot_gain"] != 1.0:
            time.sleep(0.1)
        time.sleep(WARM_UP_S)
        api.post("/api/v1/arm").raise_for_status()
        api.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True}).raise_for_status()
        api.put("/api/v1/setpoint", json={"depth_m": 0.5, "yaw_deg": 30.0}).raise_for_status()
        before = api.get("/api/v1/status").json()
        t0 = api.get("/api/v1/telemetry").json()["t"]
        time.sleep(duration)
        s = api.get("/api/v1/status").json()
        tel = api.get("/api/v1/telemetry").json()
    finally:
        station.stop()
        summary = device.stop() or {}
        if router is not None:
            router.stop()
    link, loop = s["link"], s["loop"]
    gaps = [g for g in summary.get("gap_times", []) if t0 <= g <= tel["t"]]
    lat = link["latency"]
    sent = link["manual_control_sent"] - before["link"]["manual_control_sent"]
    via = "straight" if router is None else "through the router"
    print(f"MAVLink loop, {RATE_HZ:g} Hz, {duration:g} s over loopback UDP against gcs device --mavlink, {via}")
    print(f"ATTITUDE -> MANUAL_CONTROL latency   p50 {lat['p50_ms']:.3f} ms   p99 {lat['p99_ms']:.3f} ms   "
          f"max {lat['max_ms']:.3f} ms   ({lat['n']} samples)")
    print(f"MANUAL_CONTROL sent in the window     {sent} (expected {round(duration * RATE_HZ)})")
    print(f"periods flown on a reused ATTITUDE    {link['stale_periods']}")
    print(f"loop missed deadlines / overruns      {loop['missed_deadlines']} / {loop['overruns']}")
    print(f"gaps > 1.5 periods seen by the vehicle {len(gaps)} in the window "
          f"({summary.get('manual_control_gaps')} since it started)")
    print(f"loop jitter p50 / p99 / max           {loop['jitter_p50_ms']:.3f} / {loop['jitter_p99_ms']:.3f} / "
          f"{loop['jitter_max_ms']:.3f} ms")
    print(f"held: depth error {tel['depth_err_m'] * 1e3:.2f} mm, yaw error {tel['yaw_err_deg']:.3f} deg; "
          f"parser errors {link['parser']['errors']}")
    return 0
