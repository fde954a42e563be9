"""`gcs bench recording`: what recording costs, and how fast a long dive opens and seeks.

A synthetic one-hour dive (72,000 ticks at 20 Hz, noisy full-precision telemetry, a command
every 10 s) is recorded by the real :class:`~gcs.recording.writer.Recorder`, its writer driven
by :meth:`~gcs.recording.writer.Recorder.pump` on a simulated clock, so the file has exactly
the chunks a live 20 Hz dive gets (one chunk per 0.25 s flush, each fsynced). Reported:

* the loop's side: the cost of :meth:`Recorder.on_tick` (what the control loop pays per tick);
* the writer's side: CPU per message (JSON encoding, summary, MCAP, zstd, flushes, fsyncs) and
  per hour of diving, and bytes per message and per hour;
* opening the hour-long file for replay and seeking in it (random positions), the dive list's
  read of one file, a CSV export, and the recovery of the same file cut short.

Figures are printed, never asserted in tests.
"""

from __future__ import annotations

import math
import random
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from mcap.reader import make_reader

from gcs.recording import csv_export, schemas
from gcs.recording.reader import DiveReader
from gcs.recording.recovery import compact, salvage
from gcs.recording.scan import inspect
from gcs.recording.writer import FLUSH_INTERVAL_S, Recorder
from gcs.scene.geometry import ViewGeometry
from gcs.shared.telemetry import TelemetrySample
from sim.vehicle import load_vehicle

RATE_HZ = 20.0
HOUR_TICKS = 72_000


def synthetic_sample(i: int, rng: random.Random, wall0: float) -> TelemetrySample:
    t = i / RATE_HZ
    g = rng.gauss
    depth = 0.5 + 0.3 * math.sin(t / 60.0) + g(0, 0.003)
    return TelemetrySample(
        t=t, wall_time=wall0 + t, seq=i, depth_m=depth, depth_ref_m=0.5 + 0.3 * math.sin(t / 60.0),
        depth_err_m=g(0, 0.01), depth_rate_mps=g(0, 0.01), depth_rate_ref_mps=0.005 * math.cos(t / 60.0),
        yaw_deg=30 + g(0, 0.5), yaw_ref_deg=30.0, yaw_err_deg=g(0, 0.5), yaw_rate_dps=g(0, 1.0),
        yaw_rate_ref_dps=0.0, roll_deg=g(0, 0.2), pitch_deg=g(0, 0.2), tau_surge_n=0.0, tau_sway_n=0.0,
        tau_heave_n=g(10, 1), tau_roll_nm=0.0, tau_pitch_nm=0.0, tau_yaw_nm=g(0, 0.1),
        thrust_n=tuple(g(0, 2) for _ in range(6)), saturated=False, armed=True, auto_depth=True,
        auto_heading=True)


def record_synthetic(folder: Path, ticks: int, seed: int = 1, scene: bool = True) -> dict:
    """Record ``ticks`` ticks through the real recorder; returns timings and the file."""
    rng = random.Random(seed)
    wall0 = time.time()
    samples = [synthetic_sample(i, rng, wall0) for i in range(1, ticks + 1)]
    gains = {"depth": {"b_p": 20.0, "d_p": 0.05, "mu_p": 0.1, "b_d": 13.0, "d_d": 0.25, "mu_d": 0.2,
                       "k_i": 0.0, "i_limit": 0.0}, "yaw": {"b_p": 4.0, "d_p": None, "mu_p": 1.0,
                                                          "b_d": 1.0, "d_d": None, "mu_d": 1.0, "k_i": 0.0,
                                                          "i_limit": 0.0}}
    # as the station records (with the scene for Foxglove: gcs.recording.writer.SCENE_TYPES), or
    # with ``scene=False`` the dive's own channels only
    geometry = ViewGeometry.from_vehicle(load_vehicle("l2rov")) if scene else None
    rec = Recorder(folder, lambda: {"vehicle": "l2rov", "link": "sim", "rate_hz": RATE_HZ, "gains": gains},
                   thread=False, compact=False, geometry=geometry)  # compacted by main(), timed on its own
    off = TelemetrySample(**{**samples[0].to_dict(), "armed": False, "seq": 0, "thrust_n": (0.0,) * 6})
    rec.on_tick(off)
    loop_s = writer_cpu = 0.0
    for i, s in enumerate(samples):
        if i % 200 == 0:
            rec.note(schemas.COMMANDS, {"t": s.t, "command": "set_setpoint", "args": {"depth_m": 0.5, "yaw_deg": None}})
        t0 = time.perf_counter()
        rec.on_tick(s)
        loop_s += time.perf_counter() - t0
        c0 = time.process_time()
        rec.pump(now=s.t)  # simulated clock: a flush (and fsync) per 0.25 s of diving
        writer_cpu += time.process_time() - c0
    c0 = time.process_time()
    rec.on_tick(TelemetrySample(**{**samples[-1].to_dict(), "armed": False, "thrust_n": (0.0,) * 6}))
    rec.close()
    finish_cpu = time.process_time() - c0
    (path,) = folder.glob("*.mcap")
    with open(path, "rb") as f:
        messages = make_reader(f).get_summary().statistics.message_count
    return {"path": path, "ticks": ticks, "loop_s": loop_s, "writer_cpu_s": writer_cpu, "finish_cpu_s": finish_cpu,
            "bytes": path.stat().st_size, "messages": messages}


def open_with_the_library(path: Path) -> float:
    """The baseline: how replay opened a dive before (the mcap library's seeking reader: the
    whole summary with its chunk index, then the first and last telemetry messages)."""
    t0 = time.perf_counter()
    with open(path, "rb") as f:
        reader = make_reader(f)
        reader.get_summary()
        next(reader.iter_messages(topics=[schemas.TELEMETRY]))
        next(reader.iter_messages(topics=[schemas.TELEMETRY], reverse=True))
    return time.perf_counter() - t0


def open_and_seek(path: Path, seeks: int = 20, seed: int = 2) -> dict:
    t0 = time.perf_counter()
    check = inspect(path)
    reader = DiveReader(path, check)
    opened = time.perf_counter() - t0
    t0 = time.perf_counter()
    DiveReader(path, check).close()  # the dive library's replay: the file's check is cached
    cached = time.perf_counter() - t0
    rng = random.Random(seed)
    times = []
    for _ in range(seeks):
        x = rng.uniform(0, reader.duration_s)
        t0 = time.perf_counter()
        s = reader.at(x)
        after = reader.after(s)
        next(after)  # and the next sample, as play and step need
        times.append(time.perf_counter() - t0)
    reader.close()
    t0 = time.perf_counter()
    inspect(path)  # what the dive list does for a file it has not seen: the whole-file check
    info = time.perf_counter() - t0
    return {"open_s": opened, "cached_open_s": cached, "seek_mean_s": statistics.fmean(times), "seek_max_s": max(times),
            "open_and_seek_s": opened + max(times), "list_read_s": info}


def main(args) -> int:
    ticks = 7_200 if getattr(args, "quick", False) else HOUR_TICKS
    hours = ticks / RATE_HZ / 3600.0
    tmp = Path(tempfile.mkdtemp(prefix="gcs-bench-recording-"))
    try:
        (tmp / "own").mkdir()
        own = record_synthetic(tmp / "own", ticks, scene=False)  # the baseline, in this process
        r = record_synthetic(tmp, ticks)
        n = r["messages"]
        print(f"synthetic dive: {ticks:,} ticks at {RATE_HZ:g} Hz ({hours * 60:.0f} min), {n:,} messages, "
              f"flush + fsync every {FLUSH_INTERVAL_S} s")
        print(f"loop side, on_tick                       {r['loop_s'] / ticks * 1e6:>10.2f} us per tick")
        per_msg = (r["writer_cpu_s"] + r["finish_cpu_s"]) / n
        print(f"writer CPU                               {per_msg * 1e6:>10.1f} us per message")
        print(f"writer CPU per hour of diving            {per_msg * n / hours:>10.1f} s  "
              f"({per_msg * n / hours / 36:.2f} % of one core)")
        print(f"  of which closing the file              {r['finish_cpu_s'] * 1e3:>10.1f} ms")
        print(f"file size                                {r['bytes'] / n:>10.1f} bytes per message")
        print(f"file size per hour of diving             {r['bytes'] / hours / 1e6:>10.1f} MB")
        own_cpu = own["writer_cpu_s"] + own["finish_cpu_s"]
        print(f"baseline: the dive's own channels only   {own_cpu / hours:>10.1f} s CPU, "
              f"{own['bytes'] / hours / 1e6:.1f} MB per hour ({own['messages']:,} messages)")
        print(f"  the scene's channels cost              x{per_msg * n / own_cpu:>9.2f} writer CPU, "
              f"x{r['bytes'] / own['bytes']:.2f} bytes")
        base = min(open_with_the_library(r["path"]) for _ in range(3))
        print(f"baseline: mcap library open, as recorded {base * 1e3:>10.1f} ms  (summary, first/last)")
        raw = open_and_seek(r["path"])
        print(f"as recorded (0.25 s chunks): open        {raw['open_s'] * 1e3:>10.1f} ms, "
              f"open and seek {raw['open_and_seek_s'] * 1e3:.1f} ms")
        t0 = time.perf_counter()
        assert compact(r["path"])
        print(f"compact the finished dive (own process)  {time.perf_counter() - t0:>10.2f} s "
              f"({r['path'].stat().st_size / 1e6:.1f} MB after)")
        o = min((open_and_seek(r["path"]) for _ in range(3)), key=lambda x: x["open_s"])
        print(f"open for replay (check, first/last)      {o['open_s'] * 1e3:>10.1f} ms "
              f"({base / o['open_s']:.1f} x faster than the baseline)")
        print(f"  with the dive list's check cached      {o['cached_open_s'] * 1e3:>10.1f} ms")
        print(f"seek to a random time (+ next sample)    {o['seek_mean_s'] * 1e3:>10.1f} ms mean, "
              f"{o['seek_max_s'] * 1e3:.1f} ms max")
        print(f"open and seek                            {o['open_and_seek_s'] * 1e3:>10.1f} ms")
        print(f"dive list: check one file (CRCs, index)  {o['list_read_s'] * 1e3:>10.2f} ms")
        t0 = time.perf_counter()
        reader = DiveReader(r["path"])
        size = sum(len(part) for part in csv_export.lines(reader.telemetry()))
        reader.close()
        print(f"CSV export                               {time.perf_counter() - t0:>10.2f} s "
              f"({size / 1e6:.1f} MB)")
        cut = tmp / "cut.mcap"
        data = r["path"].read_bytes()
        cut.write_bytes(data[: len(data) * 2 // 3])
        t0 = time.perf_counter()
        rep = salvage(cut)
        print(f"salvage the file cut at 2/3              {time.perf_counter() - t0:>10.2f} s "
              f"({rep['messages']:,} messages kept)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0
