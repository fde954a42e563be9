"""The load of `gcs bench loop --stress`: the clients that load the station while its loop is timed.

Each role is one process of its own, started by the driver (:mod:`gcs.offline.bench.stress`) as
``python -m gcs.offline.bench.stress_load ROLE CONFIG_JSON``; it loads the station until the
deadline in its configuration and prints one JSON line of its counts:

* ``clients``: ``n`` websocket clients reading telemetry (observers, in one asyncio loop), with
  the latency of a sample of them;
* ``browser``: a headless Chromium showing the dashboard (Playwright);
* ``exports``: CSV exports of the long dive, one after the other;
* ``replay``: that dive opened in replay, seeked to random times and closed, over and over;
* ``hog``: one CPU-bound busy loop (the driver starts one per core);
* ``probe``: rt-tests' ``cyclictest`` at the loop's priority and period, the machine's own
  wake-up latency under the same load.

It is its own module because these are the station's clients, not its benchmark: what runs in
the load processes imports only this (httpx, and websockets or Playwright in their roles), not
the driver's station launcher, and a role can be run by hand against any station. The driver
starts the stations, reads their status and prints the table.
"""

from __future__ import annotations

import contextlib
import json
import math
import random
import shutil
import subprocess
import sys
import time

import httpx

BROWSER_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-background-networking", "--no-first-run"]
CHROMIUM = "/usr/bin/chromium"


def _pct(values: list[float], q: float) -> float | None:
    if not values:
        return None
    v = sorted(values)
    k = (len(v) - 1) * q / 100.0
    lo, hi = math.floor(k), math.ceil(k)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def role_clients(cfg: dict) -> dict:
    """``cfg["n"]`` websocket clients reading telemetry until the deadline."""
    import asyncio

    from websockets.asyncio.client import connect

    deadline = cfg["deadline"]
    out = {"clients": cfg["n"], "telemetry": 0, "replayed": 0, "status": 0, "connects": 0,
           "errors": 0, "last_error": None}
    lat: list[float] = []

    async def one(i: int):
        while time.time() < deadline:
            try:
                async with connect(cfg["url"], max_queue=None, open_timeout=10,
                                   close_timeout=2) as ws:
                    out["connects"] += 1
                    while time.time() < deadline:
                        try:
                            wait = max(0.05, min(1.0, deadline - time.time()))
                            text = await asyncio.wait_for(ws.recv(), timeout=wait)
                        except TimeoutError:
                            continue
                        now = time.time()
                        msg = json.loads(text)
                        kind = msg.get("type")
                        if kind == "telemetry":
                            if msg.get("mode") == "replay":
                                out["replayed"] += 1
                            else:
                                out["telemetry"] += 1
                                if i % 5 == 0:  # a sample of the clients is enough for latency
                                    lat.append(now - msg["data"]["wall_time"])
                        elif kind == "status":
                            out["status"] += 1
            except Exception as exc:  # noqa: BLE001 - counted and retried until the deadline
                out["errors"] += 1
                out["last_error"] = f"{type(exc).__name__}: {exc}"[:200]
                await asyncio.sleep(0.5)

    async def all_clients():
        await asyncio.gather(*(one(i) for i in range(cfg["n"])))

    asyncio.run(all_clients())
    out["latency_p50_ms"] = None if not lat else _pct(lat, 50) * 1e3
    out["latency_p99_ms"] = None if not lat else _pct(lat, 99) * 1e3
    return out


def role_browser(cfg: dict) -> dict:
    """A headless Chromium showing the dashboard until the deadline."""
    from playwright.sync_api import sync_playwright

    deadline = cfg["deadline"]
    out = {"loaded": False, "ws_open": False, "page_errors": 0, "console_errors": 0, "seq_first": None,
           "seq_last": None, "checks": 0, "last_error": None}
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=BROWSER_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1500, "height": 950})

            def page_error(e):
                out["page_errors"] += 1
                out["last_error"] = str(e)[:200]

            def console(m):
                if m.type == "error":
                    out["console_errors"] += 1

            page.on("pageerror", page_error)
            page.on("console", console)
            page.goto(cfg["url"], timeout=30000)
            out["loaded"] = True
            with contextlib.suppress(Exception):
                page.wait_for_selector('#status-ws[data-state="open"]', timeout=20000)
                out["ws_open"] = True
            while time.time() < deadline:
                with contextlib.suppress(Exception):
                    seq = page.evaluate("window.gcs && window.gcs.store.latest ? window.gcs.store.latest.seq : null")
                    if seq is not None:
                        out["seq_first"] = seq if out["seq_first"] is None else out["seq_first"]
                        out["seq_last"] = seq
                    out["checks"] += 1
                page.wait_for_timeout(min(5000, max(1, (deadline - time.time()) * 1000)))
            if cfg.get("screenshot"):
                with contextlib.suppress(Exception):
                    page.screenshot(path=cfg["screenshot"], timeout=10000)
        finally:
            browser.close()
    return out


def _client(cfg: dict, timeout: float = 30.0) -> httpx.Client:
    return httpx.Client(base_url=cfg["base"], timeout=timeout,
                        headers={"Authorization": f"Bearer {cfg['token']}"})


def role_exports(cfg: dict) -> dict:
    """CSV exports of the long dive, one after the other, until the deadline."""
    deadline = cfg["deadline"]
    out = {"exports": 0, "partial": 0, "bytes": 0, "rows_per_export": None, "errors": 0, "last_error": None}
    took: list[float] = []
    with _client(cfg, timeout=60.0) as c:
        while time.time() < deadline:
            t0 = time.monotonic()
            size = lines = 0
            cut = False
            try:
                with c.stream("GET", f"/api/v1/recordings/{cfg['dive']}/csv") as r:
                    if r.status_code != 200:
                        raise RuntimeError(f"HTTP {r.status_code}")
                    for chunk in r.iter_bytes():
                        size += len(chunk)
                        lines += chunk.count(b"\n")
                        if time.time() >= deadline:  # bounded: the last one is cut at the deadline
                            cut = True
                            break
            except Exception as exc:  # noqa: BLE001
                out["errors"] += 1
                out["last_error"] = f"{type(exc).__name__}: {exc}"[:200]
                time.sleep(0.5)
                continue
            out["bytes"] += size
            if cut:
                out["partial"] += 1
                break
            out["exports"] += 1
            out["rows_per_export"] = lines - 1
            took.append(time.monotonic() - t0)
    out["export_s_p50"] = _pct(took, 50)
    out["export_s_max"] = max(took) if took else None
    return out


def role_replay(cfg: dict) -> dict:
    """Open the long dive in replay, seek to random times, return to live; until the deadline."""
    deadline = cfg["deadline"]
    rng = random.Random(cfg.get("seed", 1))
    out = {"opens": 0, "seeks": 0, "closes": 0, "errors": 0, "last_error": None}
    open_s: list[float] = []
    seek_s: list[float] = []
    with _client(cfg, timeout=20.0) as c:
        while time.time() < deadline:
            try:
                t0 = time.monotonic()
                r = c.post("/api/v1/replay", json={"recording": cfg["dive"]})
                if r.status_code != 200:
                    raise RuntimeError(f"open: HTTP {r.status_code} {r.text[:100]}")
                open_s.append(time.monotonic() - t0)
                out["opens"] += 1
                duration = float(r.json()["replay"]["duration_s"])
                for k in range(20):
                    if time.time() >= deadline:
                        break
                    t0 = time.monotonic()
                    r = c.post("/api/v1/replay/control",
                               json={"action": "seek", "time_s": rng.uniform(0.0, duration)})
                    if r.status_code != 200:
                        raise RuntimeError(f"seek: HTTP {r.status_code} {r.text[:100]}")
                    seek_s.append(time.monotonic() - t0)
                    out["seeks"] += 1
                    if k == 10:  # play a little between seeks, as a person scrubbing would
                        c.post("/api/v1/replay/control", json={"action": "play"})
                    time.sleep(0.1)
            except Exception as exc:  # noqa: BLE001
                out["errors"] += 1
                out["last_error"] = f"{type(exc).__name__}: {exc}"[:200]
                time.sleep(0.5)
            finally:
                with contextlib.suppress(Exception):
                    if c.delete("/api/v1/replay").status_code == 200:
                        out["closes"] += 1
            time.sleep(0.2)
    out["open_ms_p50"] = None if not open_s else _pct(open_s, 50) * 1e3
    out["open_ms_max"] = None if not open_s else max(open_s) * 1e3
    out["seek_ms_p50"] = None if not seek_s else _pct(seek_s, 50) * 1e3
    out["seek_ms_max"] = None if not seek_s else max(seek_s) * 1e3
    return out


def role_hog(cfg: dict) -> dict:
    """Burn one core until the deadline."""
    deadline = cfg["deadline"]
    spins = 0
    x = 0
    while time.time() < deadline:
        for i in range(20000):
            x ^= i * i
        spins += 1
    return {"spins": spins}


PROBE_HIST_US = 20000  # cyclictest's histogram range; beyond it a wake-up counts as an overflow


def role_probe(cfg: dict) -> dict:
    """The machine's own wake-up latency under the same load: rt-tests' ``cyclictest``, a C
    thread at the control process's priority (SCHED_FIFO 10) and period, memory locked. What
    it sees is the floor no user program can go below here (the kernel's preemption model, the
    hypervisor); what the loop sees above it is the station's own. ``cfg["rate_hz"]`` is the
    loop's rate."""
    exe = shutil.which("cyclictest")
    if exe is None:
        return {"error": "cyclictest not installed (Debian: apt-get install rt-tests)"}
    seconds = max(1, int(cfg["deadline"] - time.time()))
    period_us = int(round(1e6 / cfg["rate_hz"]))
    out = subprocess.run([exe, "-m", "-q", "-t", "1", "-p", str(cfg.get("priority", 10)), "-i", str(period_us),
                          "-D", f"{seconds}s", "-h", str(PROBE_HIST_US)], capture_output=True, text=True)
    hist: dict[int, int] = {}
    res: dict = {"seconds": seconds}
    for line in out.stdout.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[0].isdigit() and parts[1].isdigit():
            if int(parts[1]):
                hist[int(parts[0])] = int(parts[1])
        elif line.startswith("# Max Latencies:"):
            res["max_ms"] = int(parts[-1]) / 1e3
        elif line.startswith("# Histogram Overflows:"):
            res["overflows"] = int(parts[-1])
    n = sum(hist.values()) + res.get("overflows", 0)
    if out.returncode != 0 or not n:
        return {"error": f"cyclictest exit {out.returncode}: {out.stderr.strip()[-200:]}"}

    def pct(q: float) -> float:
        k, acc = q / 100.0 * n, 0
        for us in sorted(hist):
            acc += hist[us]
            if acc >= k:
                return us / 1e3
        return PROBE_HIST_US / 1e3

    res.update(samples=n, p50_ms=pct(50), p99_ms=pct(99), over_1ms=sum(c for us, c in hist.items() if us > 1000)
               + res.get("overflows", 0))
    return res


ROLES = {"clients": role_clients, "browser": role_browser, "exports": role_exports,
         "replay": role_replay, "hog": role_hog, "probe": role_probe}


def _role_main(argv: list[str]) -> int:
    role, cfg = argv[0], json.loads(argv[1])
    out = ROLES[role](cfg)
    print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(_role_main(sys.argv[1:]))
