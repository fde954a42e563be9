"""`gcs bench loop`: jitter of the live control loop and telemetry latency, measured end to end.

For each configuration it starts `gcs run` (with the 3D view) as a subprocess on free loopback
ports, connects N websocket clients from this process, and after a warm-up measures for a fixed
time: each client timestamps every telemetry message on receipt and subtracts the tick's
``wall_time`` (same machine, same clock), and the station's own status gives the loop's wake-up
jitter, overruns and missed deadlines over the window.
"""

from __future__ import annotations

import asyncio
import json
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
import time

import httpx
import numpy as np


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


TOKEN = secrets.token_urlsafe(18)
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def _start(rate: float, recordings: str) -> tuple[subprocess.Popen, int]:
    port, vport = _free_port(), _free_port()
    p = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "run", "--port", str(port), "--viser-port", str(vport),
         "--rate", str(rate), "--token", TOKEN, "--recordings", recordings],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/v1/health", timeout=1).status_code == 200:
                return p, port
        except httpx.TransportError:
            time.sleep(0.05)
    p.kill()
    raise RuntimeError("gcs run did not start")


async def _clients(port: int, n: int, warmup: float, seconds: float) -> list[float]:
    import websockets

    latencies: list[float] = []
    t_start = time.time() + warmup
    t_end = t_start + seconds

    async def one():
        async with websockets.connect(f"ws://127.0.0.1:{port}/api/v1/ws?token={TOKEN}", max_queue=None) as ws:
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


def measure(rate: float, clients: int, seconds: float, warmup: float = 3.0) -> dict:
    recordings = tempfile.mkdtemp(prefix="gcs-bench-")
    proc, port = _start(rate, recordings)
    try:
        lat = asyncio.run(_clients(port, clients, warmup, seconds))
        # the loop's own view of the window: jitter percentiles over the last ticks
        window = int(seconds * rate)
        status = httpx.get(f"http://127.0.0.1:{port}/api/v1/status",
                           params={"window_ticks": min(window, 4000)}, headers=AUTH, timeout=5).json()["loop"]
    finally:
        proc.terminate()
        proc.wait(timeout=10)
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
    }


def main(args) -> int:
    seconds = 8.0 if args.quick else 30.0
    rows = [measure(rate, n, seconds) for rate in (20.0, 50.0) for n in (0, 20)]
    if getattr(args, "soak", 0):
        rows.append(measure(20.0, 1, float(args.soak)))
    print(f"{'rate':>6} {'clients':>7} {'jit p50':>8} {'jit p99':>8} {'jit max':>8} {'overrun':>7} "
          f"{'missed':>6} {'lat p50':>8} {'lat p99':>8} {'ticks':>7}   (ms; 3D view on)")
    for r in rows:
        print(f"{r['rate_hz']:>6.0f} {r['clients']:>7d} {r['jitter_p50_ms']:>8.3f} {r['jitter_p99_ms']:>8.3f} "
              f"{r['jitter_max_ms']:>8.3f} {r['overruns']:>7d} {r['missed_deadlines']:>6d} "
              f"{r['latency_p50_ms']:>8.3f} {r['latency_p99_ms']:>8.3f} {r['ticks']:>7d}")
    return 0
