"""`gcs bench loop --stress`: the control loop's timing under a station's worst ordinary day.

The same loaded scenario runs three times, once per configuration:

1. ``process, real-time``: the default `gcs run`, the loop in its control process, which asks
   for SCHED_FIFO and locked memory;
2. ``process, no real-time``: the same control process, started with ``GCS_REALTIME=0`` in
   its environment, which tells it to ask for neither SCHED_FIFO nor locked memory;
3. ``single-process``: `gcs run --single-process`, the loop as a task of the server's event
   loop: the baseline.

Every configuration is a `gcs run` at 50 Hz with the 3D view and dive recording on, armed with
auto-depth and auto-heading holding, and for the whole run:

* 50 websocket clients reading telemetry (observers, one asyncio process of their own);
* a headless Chromium showing the dashboard (Playwright, a process of its own);
* CSV exports of a long dive, one after the other (a process of its own);
* replay of that dive opened, seeked to random times and closed, over and over (another);
* one CPU-bound busy loop per core;
* beside it, rt-tests' ``cyclictest`` at the loop's priority and period: the wake-up latency
  the machine itself gives a C thread under the same load, the floor the loop is judged
  against (a kernel built without full preemption, or a hypervisor taking the CPU away, shows
  up there first).

The long dive is flown first by a short-lived station of its own at a high time scale (an hour
of vehicle time in about 36 s of wall time at 10 Hz), and its file copied into each
configuration's recordings folder. The load runs in processes separate from this one, so this
process's interpreter lock has no say in what is measured; it only sleeps and reads the
station's status. Every process is on 127.0.0.1, bounded in time, and stopped by its PID.

What is reported comes from the station's own status: ticks, missed deadlines and overruns
during the load (differences of the counters from just before the load started to its end),
wake-up jitter p50/p99 over the last ticks (``window_ticks``, at most 4000), the worst p99 of
the 10 s windows polled during the run, and the cumulative maximum since the station started.
``realtime`` and the scheduler are what each station says it really got.

This module is the driver: it starts the stations and the load, reads the stations' status and
prints the table. The load itself, the clients of the station, is its own module,
:mod:`gcs.offline.bench.stress_load`, run as ``python -m gcs.offline.bench.stress_load ROLE
CONFIG_JSON`` in each load process (which so imports none of the driver); each prints one JSON
line of its counts when its time is up. ``GCS_BENCH_KEEP=1`` keeps the work folder (the dives,
the load processes' error output, a screenshot of each dashboard).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

from gcs.offline.bench.launch import ROOT, StationProcess
from gcs.server.control_port import pid_alive

RATE_HZ = 50.0
CLIENTS = 50
POLL_S = 10.0  # status poll period during the load, and the window of each poll

CONFIGS = (
    {"name": "process, real-time", "args": (), "env": {}},
    {"name": "process, no real-time", "args": (), "env": {"GCS_REALTIME": "0"}},
    {"name": "single-process", "args": ("--single-process",), "env": {}},
)

#: What the load processes run (``python -m LOAD ROLE CONFIG_JSON``): the roles, apart.
LOAD = "gcs.offline.bench.stress_load"


class Worker:
    """One load process (:data:`LOAD` with a role), its output read when it ends."""

    def __init__(self, role: str, cfg: dict, log_dir: Path, tag: str):
        self.role = role
        self.err_path = log_dir / f"{tag}.err"
        self._err = open(self.err_path, "w")
        # a process group of its own, led by the worker: what it starts (Chromium and the
        # Playwright driver) is stopped with it, by the worker's PID
        self.proc = subprocess.Popen([sys.executable, "-m", LOAD, role, json.dumps(cfg)],
                                     cwd=ROOT, stdout=subprocess.PIPE, stderr=self._err,
                                     stdin=subprocess.DEVNULL, start_new_session=True)

    def result(self, timeout: float) -> dict:
        try:
            stdout, _ = self.proc.communicate(timeout=max(0.1, timeout))
        except subprocess.TimeoutExpired:
            self.kill()
            stdout, _ = self.proc.communicate()
            return {"error": "did not finish in time: killed"}
        finally:
            self._err.close()
        lines = [ln for ln in stdout.decode(errors="replace").splitlines() if ln.startswith("{")]
        if self.proc.returncode != 0 or not lines:
            tail = self.err_path.read_text(errors="replace").strip().splitlines()[-3:]
            return {"error": f"exit {self.proc.returncode}: {' | '.join(tail)}"[:300]}
        return json.loads(lines[-1])

    def kill(self) -> None:
        """SIGKILL the worker's process group (its id is the worker's PID), if any of it is left."""
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.proc.pid, signal.SIGKILL)
        if self.proc.poll() is None:
            self.proc.wait()


def _stop_station(station: StationProcess, control_pid: int | None) -> None:
    """Stop the server by its PID; then make sure its control process went too (by its PID)."""
    station.stop()
    deadline = time.monotonic() + 5.0
    while pid_alive(control_pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    if pid_alive(control_pid):
        print(f"  control process {control_pid} outlived its server: killed", file=sys.stderr)
        with contextlib.suppress(ProcessLookupError):
            os.kill(control_pid, signal.SIGKILL)


@contextlib.contextmanager
def _environment(extra: dict):
    """``extra`` in os.environ while the station (and its control process) starts."""
    saved = {k: os.environ.get(k) for k in extra}
    os.environ.update(extra)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _check(r: httpx.Response, what: str) -> dict:
    if r.status_code != 200:
        raise RuntimeError(f"{what}: HTTP {r.status_code} {r.text[:200]}")
    return r.json()


def _status(c: httpx.Client, window: int | None = None, tries: int = 3) -> dict:
    """The station's status, patient with a station that is slow to answer under the load."""
    params = {} if window is None else {"window_ticks": window}
    for k in range(tries):
        try:
            return _check(c.get("/api/v1/status", params=params, timeout=20.0), "status")
        except httpx.HTTPError:
            if k == tries - 1:
                raise
            time.sleep(0.5)
    raise AssertionError("unreachable")


def _arm_and_hold(c: httpx.Client) -> None:
    _check(c.post("/api/v1/arm"), "arm")
    _check(c.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True}), "modes")


def record_long_dive(folder: Path, wall_s: float) -> dict:
    """Fly a dive at time scale 100 (10 Hz) for ``wall_s`` seconds; its id, file and length."""
    station = StationProcess("--rate", "10", "--recordings", str(folder), view=False, time_scale=100.0)
    control_pid = None
    try:
        c = station.client
        control_pid = c.get("/api/v1/status").json()["control_process"].get("pid")
        _arm_and_hold(c)
        t_end = time.monotonic() + wall_s
        k = 0
        while time.monotonic() < t_end:  # a few set-point changes, so the dive has a shape
            depth = (0.4, 1.2, 0.8, 2.0)[k % 4]
            yaw = (0.0, 90.0, -45.0, 30.0)[k % 4]
            c.put("/api/v1/setpoint", json={"depth_m": depth, "yaw_deg": yaw})
            k += 1
            time.sleep(min(3.0, max(0.0, t_end - time.monotonic())))
        st = c.get("/api/v1/status").json()
        _check(c.post("/api/v1/disarm"), "disarm")
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            rows = c.get("/api/v1/recordings").json()
            done = [r for r in rows if r["complete"] and not r["active"]]
            if done:
                row = done[0]
                break
            time.sleep(0.2)
        else:
            raise RuntimeError("the long dive was never completed")
    finally:
        _stop_station(station, control_pid)
        station.log_path.unlink(missing_ok=True)
    return {"id": row["id"], "path": folder / f"{row['id']}.mcap", "duration_s": row["duration_s"],
            "size_bytes": row["size_bytes"], "loop": st["loop"]}


def run_config(conf: dict, dive: dict, seconds: float, work: Path) -> dict:
    """One configuration under the whole load; what its station says about its loop."""
    name = conf["name"]
    tag = name.replace(",", "").replace(" ", "-")
    folder = work / tag
    folder.mkdir()
    shutil.copy2(dive["path"], folder / dive["path"].name)
    row: dict = {"config": name, "seconds": seconds, "rate_hz": RATE_HZ}
    with _environment(conf["env"]):
        station = StationProcess("--rate", f"{RATE_HZ:g}", "--recordings", str(folder), *conf["args"],
                                 view=True)
    workers: list[Worker] = []
    control_pid = None
    try:
        c = station.client
        st0 = _status(c)
        cp = st0["control_process"]
        control_pid = cp.get("pid") if cp.get("mode") == "process" else None
        _arm_and_hold(c)
        deadline = time.time() + seconds
        base = {"base": station.url, "token": station.token, "dive": dive["id"], "deadline": deadline}
        workers.append(Worker("clients", {"url": station.ws_url("observer", "stress"), "n": CLIENTS,
                                          "deadline": deadline}, work, f"{tag}-clients"))
        workers.append(Worker("browser", {"url": station.page_url("/"), "deadline": deadline,
                                          "screenshot": str(work / f"{tag}.png")}, work, f"{tag}-browser"))
        workers.append(Worker("exports", base, work, f"{tag}-exports"))
        workers.append(Worker("replay", {**base, "seed": 7}, work, f"{tag}-replay"))
        for i in range(os.cpu_count() or 1):
            workers.append(Worker("hog", {"deadline": deadline}, work, f"{tag}-hog{i}"))
        workers.append(Worker("probe", {"deadline": deadline, "rate_hz": RATE_HZ}, work,
                              f"{tag}-probe"))
        # the counters just before the load starts
        before = _status(c)["loop"]
        t_start = time.time()
        worst_p99 = 0.0
        polls = 0
        next_poll = t_start + POLL_S
        while next_poll < deadline - 0.5:
            time.sleep(max(0.0, next_poll - time.time()))
            next_poll += POLL_S
            try:
                loop = _status(c, int(POLL_S * RATE_HZ), tries=1)["loop"]
                worst_p99 = max(worst_p99, loop["jitter_p99_ms"])
                polls += 1
            except httpx.HTTPError:
                pass
        time.sleep(max(0.0, deadline - 0.5 - time.time()))
        # the end of the load: the station's own view of it
        after_all = _status(c)
        load_ticks = after_all["loop"]["ticks"] - before["ticks"]
        window = max(1, min(4000, load_ticks))
        end = _status(c, window)
        loop = end["loop"]
        proc = end["control_process"]
        row.update({
            "realtime": bool(end["realtime"]),
            "mode": proc.get("mode"),
            "scheduler": proc.get("scheduler", "SCHED_OTHER"),
            "priority": proc.get("priority", 0),
            "memory_locked": bool(proc.get("memory_locked")),
            "why": proc.get("why"),
            "pid": proc.get("pid"),
            "ticks": load_ticks,
            "expected_ticks": int(round((time.time() - t_start) * RATE_HZ)),
            "missed_deadlines": loop["missed_deadlines"] - before["missed_deadlines"],
            "overruns": loop["overruns"] - before["overruns"],
            "window_ticks": loop["window_ticks"],
            "jitter_p50_ms": loop["jitter_p50_ms"],
            "jitter_p99_ms": loop["jitter_p99_ms"],
            "jitter_p99_worst_10s_ms": worst_p99,
            "jitter_max_ms": loop["jitter_max_ms"],
            "jitter_max_before_load_ms": before["jitter_max_ms"],
            "tick_p99_ms": loop["tick_p99_ms"],
            "ticks_total": loop["ticks"],
            "missed_total": loop["missed_deadlines"],
            "overruns_total": loop["overruns"],
            "armed": end.get("armed"),
            "modes": end.get("modes"),
            "alarms": sorted({a.get("code", "?") for a in end.get("alarms", [])}),
            "telemetry_dropped": end.get("telemetry_dropped"),
            "polls": polls,
        })
        for w in workers:
            res = w.result(timeout=deadline + 90.0 - time.time())
            if w.role == "hog":
                row.setdefault("hogs", []).append(res)
            else:
                row[w.role] = res
        row["alive_after"] = station.proc.poll() is None
        with contextlib.suppress(Exception):
            c.post("/api/v1/control/take", json={"name": "stress"})
            c.post("/api/v1/disarm")
    finally:
        for w in workers:
            w.kill()
        _stop_station(station, control_pid)
        row["station_log_tail"] = station.output().strip().splitlines()[-5:]
        station.log_path.unlink(missing_ok=True)
    return row


def _f(v, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def table(rows: list[dict], dive: dict) -> str:
    head = (f"{'configuration':<22} {'realtime':>8} {'sched':>11} {'mlock':>5} {'ticks':>6} {'expect':>6} "
            f"{'missed':>6} {'overrun':>7} {'jit p50':>8} {'jit p99':>8} {'p99 w10s':>8} {'jit max':>8} "
            f"{'tick p99':>8} {'os p99':>7} {'os max':>7}")
    lines = [f"loop under stress: {RATE_HZ:g} Hz, 3D view and recording on, armed holding depth and heading; "
             f"{CLIENTS} websocket clients, headless Chromium on the dashboard, CSV exports of a "
             f"{dive['duration_s'] / 60:.0f} min dive ({dive['size_bytes'] / 1e6:.1f} MB), replay open/seek, "
             f"{os.cpu_count()} busy-loop processes; {rows[0]['seconds']:g} s per configuration (ms)", head]
    for r in rows:
        if "error" in r:
            lines.append(f"{r['config']:<22} failed: {r['error']}")
            continue
        sched = r["scheduler"].replace("SCHED_", "") + (f"/{r['priority']}" if r["priority"] else "")
        mlock = "yes" if r["memory_locked"] else "no"
        lines.append(
            f"{r['config']:<22} {str(r['realtime']).lower():>8} {sched:>11} {mlock:>5} "
            f"{r['ticks']:>6d} {r['expected_ticks']:>6d} {r['missed_deadlines']:>6d} {r['overruns']:>7d} "
            f"{r['jitter_p50_ms']:>8.3f} {r['jitter_p99_ms']:>8.3f} {r['jitter_p99_worst_10s_ms']:>8.3f} "
            f"{r['jitter_max_ms']:>8.3f} {r['tick_p99_ms']:>8.3f} "
            f"{_f((r.get('probe') or {}).get('p99_ms'), '>7.3f')} {_f((r.get('probe') or {}).get('max_ms'), '>7.3f')}")
    lines.append(f"jit p50/p99: the last {min(4000, max((r.get('window_ticks') or 0) for r in rows))} ticks; "
                 "p99 w10s: the worst p99 of the 10 s windows polled; jit max: since the station started; "
                 "ticks, missed, overrun: during the load; os p99/max: cyclictest beside it, same priority "
                 "and period, same load (the machine's own floor)")
    load = [f"{'configuration':<22} {'ws live':>8} {'ws replay':>9} {'ws lat p99':>10} {'ws err':>6} {'dropped':>8} "
            f"{'csv':>4} {'csv MB':>6} {'csv s':>6} {'replays':>7} {'seeks':>6} {'seek max':>8} {'page seq':>8} "
            f"{'pg err':>6} {'alarms'}"]
    for r in rows:
        if "error" in r:
            continue
        cl, ex, rp, br = (r.get(k) or {} for k in ("clients", "exports", "replay", "browser"))
        seq = (br.get("seq_last") or 0) - (br.get("seq_first") or 0) if br.get("seq_last") is not None else None
        load.append(
            f"{r['config']:<22} {_f(cl.get('telemetry'), '>8d')} {_f(cl.get('replayed'), '>9d')} "
            f"{_f(cl.get('latency_p99_ms'), '>10.1f')} "
            f"{_f(cl.get('errors'), '>6d')} {_f(r.get('telemetry_dropped'), '>8d')} {_f(ex.get('exports'), '>4d')} "
            f"{_f(ex.get('bytes', 0) / 1e6 if ex else None, '>6.1f')} "
            f"{_f(ex.get('export_s_p50'), '>6.1f')} {_f(rp.get('opens'), '>7d')} {_f(rp.get('seeks'), '>6d')} "
            f"{_f(rp.get('seek_ms_max'), '>8.0f')} {_f(seq, '>8d')} "
            f"{_f((br.get('page_errors') or 0) + (br.get('console_errors') or 0) if br else None, '>6d')} "
            f"{','.join(r.get('alarms') or []) or '-'}")
        for k in ("clients", "exports", "replay", "browser", "probe"):
            if (r.get(k) or {}).get("error"):
                load.append(f"  {k}: {r[k]['error']}")
    return "\n".join(lines + ["", "the load, as the load processes saw it:"] + load)


def main(args) -> int:
    seconds = 20.0 if args.quick else float(args.duration)
    if not seconds > 0:
        print("gcs bench loop --stress: --duration must be positive", file=sys.stderr)
        return 2
    work = Path(tempfile.mkdtemp(prefix="gcs-stress-"))
    keep = os.environ.get("GCS_BENCH_KEEP") == "1"
    try:
        dive_wall = 6.0 if args.quick else 36.0
        print(f"flying the long dive: {dive_wall:g} s at time scale 100 ...", file=sys.stderr, flush=True)
        (work / "dive").mkdir()
        dive = record_long_dive(work / "dive", dive_wall)
        print(f"  {dive['id']}: {dive['duration_s']:.0f} s of vehicle time, {dive['size_bytes'] / 1e6:.1f} MB",
              file=sys.stderr, flush=True)
        rows: list[dict] = []
        for i, conf in enumerate(CONFIGS):
            print(f"configuration {i + 1}: {conf['name']}, {seconds:g} s under load ...", file=sys.stderr, flush=True)
            try:
                r = run_config(conf, dive, seconds, work)
            except Exception as exc:  # noqa: BLE001 - one failed configuration leaves the others
                # the end of the message: where a station's log says why it stopped
                text = " | ".join(ln.strip() for ln in str(exc).splitlines() if ln.strip())
                r = {"config": conf["name"], "seconds": seconds, "error": f"{type(exc).__name__}: {text[-600:]}"}
            rows.append(r)
            if "error" not in r:
                print(f"  realtime {r['realtime']}, {r['scheduler']}, missed {r['missed_deadlines']}, "
                      f"jitter p99 {r['jitter_p99_ms']:.3f} ms"
                      + (f" ({r['why']})" if r.get("why") else ""), file=sys.stderr, flush=True)
        print(table(rows, dive))
        summary = {"dive": {k: v for k, v in dive.items() if k != "path"}, "rows": rows}
        print("JSON " + json.dumps(summary, default=str))
        if keep:
            print(f"kept: {work}", file=sys.stderr)
    finally:
        if not keep:
            shutil.rmtree(work, ignore_errors=True)
    return 0
