"""`gcs bench loop`: jitter of the live control loop and telemetry latency, measured end to end.

For each configuration it starts `gcs run` (with the 3D view) as a subprocess on free loopback
ports (:class:`gcs.offline.bench.launch.StationProcess`, as the tests do), connects N websocket clients
from this process, and after a warm-up measures for a fixed time: each client timestamps every
telemetry message on receipt and subtracts the tick's ``wall_time`` (same machine, same clock),
and the station's own status gives the loop's wake-up jitter, overruns and missed deadlines over
the window.

``--stress`` runs the loaded scenario of :mod:`gcs.offline.bench.stress` instead: the control process
with and without real-time scheduling, and the single-process station, under websocket
clients, a browser, exports, replay and a busy loop per core.
"""

from __future__ import annotations

import asyncio
import json
import os
import shutil
import tempfile
import threading
import time

import numpy as np

from gcs.flight.loop import RATE_RANGE_HZ
from gcs.offline.bench.launch import StationProcess


async def _clients(url: str, n: int, warmup: float, seconds: float) -> list[float]:
    import websockets

    latencies: list[float] = []
    t_start = time.time() + warmup
    t_end = t_start + seconds

    async def one():
        async with websockets.connect(url, max_queue=None) as ws:
            while time.time() < t_end:
                try:
                    text = await asyncio.wait_for(ws.recv(), timeout=1.0)
                except TimeoutError:
                    continue
                now = time.time()
                msg = json.loads(text)
                if msg["type"] == "telemetry" and msg["data"]["wall_time"] >= t_start:
                    latencies.append(now - msg["data"]["wall_time"])

    await asyncio.gather(*(one() for _ in range(max(n, 0))))
    if n == 0:
        await asyncio.sleep(warmup + seconds)
    return latencies


async def _foxglove_clients(url: str, n: int, warmup: float, seconds: float) -> int:
    """``n`` Foxglove protocol clients subscribed to every channel; the messages they got in the
    window."""
    import websockets

    t_start = time.time() + warmup
    t_end = t_start + seconds
    counts = [0] * n

    async def one(i: int) -> None:
        async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"], max_queue=None) as ws:
            subscribed = False
            while time.time() < t_end:
                try:
                    m = await asyncio.wait_for(ws.recv(), timeout=1.0)
                except TimeoutError:
                    continue
                if isinstance(m, str):
                    d = json.loads(m)
                    if d.get("op") == "advertise" and not subscribed:
                        subscribed = True
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": k, "channelId": c["id"]} for k, c in enumerate(d["channels"])]}))
                elif time.time() >= t_start:
                    counts[i] += 1

    await asyncio.gather(*(one(i) for i in range(n)))
    return sum(counts)


def _cpu_s(pid: int) -> float:
    """Processor time (user + system) of process ``pid`` so far, s."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


#: The tuning job of the "tuning job" row: a Case 2 depth tune far longer than the window
#: (cancelled after it), over 16 Monte-Carlo vehicles as the tune benchmark.
TUNING_JOB = {"kind": "tune", "axes": ["depth"], "law": "case2", "scenario": "paper1", "n_trials": 4_000,
              "n_vehicles": 16, "uncertainty": "default", "batch": 20, "seed": 1}


def _start_job(station, spec: dict, timeout: float = 300.0) -> int:
    """Post a tuning job and return once its worker has evaluated a first batch (so the window
    measures the job computing, not its worker starting)."""
    r = station.client.post("/api/v1/tuning/jobs", json=spec)
    r.raise_for_status()
    job_id = r.json()["id"]
    deadline = time.monotonic() + timeout
    while station.client.get(f"/api/v1/tuning/jobs/{job_id}").json()["done"] == 0:
        if time.monotonic() > deadline:
            raise RuntimeError(f"tuning job {job_id} evaluated nothing in {timeout:g} s")
        time.sleep(0.5)
    return job_id


def largest_trajectory() -> tuple[bytes, int]:
    """The largest legal ``POST /trajectory`` body (just under the API's body limit): a depth
    trajectory of as many waypoints as fit, 10 ms apart, between 0.4 and 0.6 m."""
    from gcs.server.api.security import MAX_BODY_BYTES

    pts, size = [], len(b'{"depth_m":[]}')
    while True:
        i = len(pts)
        row = f"[{(i + 1) * 0.01:.2f},{0.5 + 0.1 * ((i % 20) - 10) / 10:.2f}]"
        if size + len(row) + 1 > MAX_BODY_BYTES - 64:
            break
        pts.append(row)
        size += len(row) + 1
    return ('{"depth_m":[' + ",".join(pts) + "]}").encode(), len(pts)


def largest_mission() -> tuple[bytes, int]:
    """The largest legal mission file (just under the body limit): one trajectory step holding
    as many waypoints as fit, as JSON (which a YAML mission file may be)."""
    body, n = largest_trajectory()
    head = b'{"name":"largest","steps":[{"type":"trajectory",'
    body = head + body[1:-1][: len(body) - len(head) - 80].rsplit(b"],", 1)[0] + b"]]}]}"
    return body, body.count(b"[") - 2  # the steps list and the depth list hold the waypoints


#: What each flood row sends, as fast as the station answers: (method, path, body, points).
def flood_request(kind: str) -> tuple[str, str, bytes | None, int]:
    if kind == "traj":
        body, n = largest_trajectory()
        return "POST", "/api/v1/trajectory", body, n
    if kind == "mission":
        body, n = largest_mission()
        return "POST", "/api/v1/missions/check", body, n
    if kind == "status":
        return "GET", "/api/v1/status?window_ticks=4000", None, 4000
    raise ValueError(f"flood = {kind!r}; allowed: traj, mission, status")


FLOOD_THREADS = 4  # clients flooding at once (a status window answers in well under a tick)


def _flood(station, request, stop, sent: list) -> None:
    """Send ``request`` as fast as the station answers, until ``stop`` is set."""
    method, path, body, _ = request
    while not stop.is_set():
        r = station.client.request(method, path, content=body, headers={"content-type": "application/json"})
        sent.append(r.status_code)


def measure(rate: float, clients: int, seconds: float, warmup: float = 3.0, job: dict | None = None,
            flood: str | None = None, foxglove: int = 0) -> dict:
    """One row. ``foxglove``: that many Foxglove clients subscribed to every channel (the
    Foxglove port is served in that row only)."""
    recordings = tempfile.mkdtemp(prefix="gcs-bench-")
    try:
        station = StationProcess("--rate", str(rate), "--recordings", recordings, view=True, foxglove=foxglove > 0)
    except BaseException:
        shutil.rmtree(recordings, ignore_errors=True)
        raise
    flooding, sent = threading.Event(), []
    try:
        job_id = _start_job(station, job) if job else None
        if flood:  # armed, holding, and the largest legal body sent as fast as it is answered
            station.client.post("/api/v1/arm").raise_for_status()
            station.client.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True}).raise_for_status()
            request = flood_request(flood)
            n_points = request[3]
            for _ in range(1 if flood == "traj" else FLOOD_THREADS):
                threading.Thread(target=_flood, args=(station, request, flooding, sent), daemon=True).start()
        async def clients_and_foxglove():
            fox = _foxglove_clients(f"ws://127.0.0.1:{station.foxglove_port}/?token={station.observer_token}",
                                    foxglove, warmup, seconds) if foxglove else asyncio.sleep(0, 0)
            cpu = asyncio.get_running_loop().call_later(warmup, lambda: cpu0.append(_cpu_s(station.proc.pid)))
            got = await asyncio.gather(_clients(station.ws_url("pilot"), clients, warmup, seconds), fox)
            cpu.cancel()
            return got

        cpu0: list[float] = []
        lat, fox_messages = asyncio.run(clients_and_foxglove())
        server_cpu = (_cpu_s(station.proc.pid) - cpu0[0]) / seconds if cpu0 else float("nan")
        flooding.set()
        # the loop's own view of the window: jitter percentiles over the last ticks
        window = int(seconds * rate)
        status = station.client.get("/api/v1/status", params={"window_ticks": min(window, 4000)}).json()["loop"]
        evaluations = None
        if job_id is not None:
            evaluations = station.client.get(f"/api/v1/tuning/jobs/{job_id}").json()["done"]
            station.client.delete(f"/api/v1/tuning/jobs/{job_id}")
    finally:
        flooding.set()
        station.stop()
        station.log_path.unlink(missing_ok=True)
        shutil.rmtree(recordings, ignore_errors=True)
    lat_ms = np.asarray(lat) * 1e3
    return {
        "rate_hz": rate,
        "clients": clients,
        "jitter_p50_ms": status["jitter_p50_ms"],
        "jitter_p99_ms": status["jitter_p99_ms"],
        "jitter_max_ms": status["jitter_max_ms"],
        "overruns": status["overruns"],
        "missed_deadlines": status["missed_deadlines"],
        "ticks": status["ticks"],
        "latency_p50_ms": float(np.percentile(lat_ms, 50)) if lat_ms.size else float("nan"),
        "latency_p99_ms": float(np.percentile(lat_ms, 99)) if lat_ms.size else float("nan"),
        "messages": int(lat_ms.size),
        "job": "tune" if job else flood or (f"fox{foxglove}" if foxglove else "-"),
        "server_cpu": server_cpu,
        "foxglove_messages": fox_messages,
        "job_evaluations": evaluations,
        "flood": (flood, len(sent), sum(1 for c in sent if c == 200), n_points) if flood else None,
    }


def main(args) -> int:
    if getattr(args, "stress", False):
        from gcs.offline.bench.stress import main as stress

        return stress(args)
    seconds = 8.0 if args.quick else 30.0
    rows = [measure(rate, n, seconds) for rate in (20.0, 50.0) for n in (0, 20)]
    # the loop at 20 Hz while a tuning job computes in the station's low-priority worker
    rows.insert(1, measure(20.0, 0, seconds, job=TUNING_JOB))
    # the loop at its highest rate while the largest legal trajectory, mission file or status
    # window is asked for as fast as the server answers
    rows += [measure(RATE_RANGE_HZ[1], 0, seconds, flood=kind) for kind in ("traj", "mission", "status")]
    # five Foxglove clients subscribed to everything at 50 Hz, beside the same rate without them
    rows.append(measure(50.0, 0, seconds, foxglove=5))
    if getattr(args, "soak", 0):
        rows.append(measure(20.0, 1, float(args.soak)))
    print(f"{'rate':>6} {'clients':>7} {'jit p50':>8} {'jit p99':>8} {'jit max':>8} {'overrun':>7} "
          f"{'missed':>6} {'lat p50':>8} {'lat p99':>8} {'ticks':>7} {'job':>5} {'server':>6}   "
          "(ms; server: cores; 3D view on)")
    for r in rows:
        print(f"{r['rate_hz']:>6.0f} {r['clients']:>7d} {r['jitter_p50_ms']:>8.3f} {r['jitter_p99_ms']:>8.3f} "
              f"{r['jitter_max_ms']:>8.3f} {r['overruns']:>7d} {r['missed_deadlines']:>6d} "
              f"{r['latency_p50_ms']:>8.3f} {r['latency_p99_ms']:>8.3f} {r['ticks']:>7d} {r['job']:>5} "
              f"{r['server_cpu']:>6.3f}")
    for r in rows:
        if r["flood"] is not None:
            kind, n, ok, pts = r["flood"]
            what = {"traj": f"trajectories of {pts} waypoints (the largest legal body) posted",
                    "mission": f"mission files of one {pts}-waypoint trajectory (the largest legal body) checked",
                    "status": f"status requests over a {pts}-tick window, {FLOOD_THREADS} clients at once"}[kind]
            print(f"  {kind}: {n} {what} during the window at {r['rate_hz']:g} Hz, {ok} answered 200")
        if r["foxglove_messages"]:
            print(f"  {r['job']}: {r['job'][3:]} Foxglove clients subscribed to every channel at {r['rate_hz']:g} Hz "
                  f"received {r['foxglove_messages']} messages in the window")
        if r["job_evaluations"] is not None:
            print(f"  job: a Case 2 depth tune over 16 Monte-Carlo vehicles in the station's worker (nice "
                  f"+10), {r['job_evaluations']} candidates evaluated by the end of the window")
    return 0
