"""Dive recording: every armed period becomes one MCAP file, written by a thread off the loop.

The control loop's side (:meth:`Recorder.on_tick`, :meth:`Recorder.note`) only appends tuples
to a deque; it never opens, writes or waits on a file. A ``dive-recorder`` thread takes them
off, encodes them as JSON, writes them and, every ``flush_interval_s`` (0.25 s), closes the open
MCAP chunk, flushes and fsyncs.

Why close a chunk on every flush: the mcap writer keeps the open chunk in memory and only writes
it when it is finished, so a ``kill -9`` loses the open chunk whatever the chunk size. Closing
it every 0.25 s bounds the loss to about 0.25 s plus the thread's poll period (0.02 s), inside
the 0.5 s promised, and fsync gives the same bound on a power cut. The price is small chunks
(5 ticks at 20 Hz): about 30 % more bytes than large chunks would compress to and a larger
chunk index; both matter only while the dive is recorded, since a finished dive is compacted
(below; ``gcs bench recording``).

Times. ``log_time`` is vehicle time (the telemetry's ``t``), placed on the wall clock at the
dive's first tick: ``log_time = wall_time(first tick) + (t - t(first tick))``. A replay, a seek
and Foxglove's timeline therefore run in vehicle time (also when the simulator runs faster than
real time) while showing a real date. ``publish_time`` is the wall clock when the station
handled the message. Commands, alarms and events are stamped with the vehicle time of the last
tick before them. If the vehicle's clock ever steps back, the mapping is re-anchored so that
telemetry log times keep increasing.

Failure. Any error opening or writing a file (unwritable folder, disk full) ends that dive's
recording, is kept in :attr:`Recorder.error` and turned into the ``recording_failed`` alarm by
the loop's side; the loop itself never sees an exception. A partly written file is salvaged on
the next start (:mod:`gcs.recording.recovery`).

When a dive ends normally its file is rewritten once into larger chunks by a lower-priority
process this thread waits for (:func:`gcs.recording.recovery.compact`), after which it opens in
milliseconds.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import errno
import fcntl
import logging
import math
import os
import shutil
import threading
import time
from collections import deque
from pathlib import Path

from mcap.writer import CompressionType, Writer

from gcs.recording import schemas
from gcs.recording.summary import SummaryBuilder
from gcs.scene import foxglove as scene
from gcs.scene.geometry import ViewGeometry
from gcs.shared.telemetry import TelemetrySample

log = logging.getLogger(__name__)

FLUSH_INTERVAL_S = 0.25
#: The scene in Foxglove's well-known types, beside the dive's own channels (gcs.scene.foxglove):
#: the frame tree at every tick, the drawn vehicle at most every SCENE_PERIOD_S of vehicle time
#: (it changes with the thrust), the pool with it every POOL_PERIOD_S, each event as a log line.
SCENE_TYPES = {scene.TRANSFORMS_TOPIC: scene.fm.FrameTransforms, scene.SCENE_TOPIC: scene.fm.SceneUpdate,
               scene.LOG_TOPIC: scene.fm.Log}
SCENE_PERIOD_S = 0.1
#: Chunks are closed by every flush long before they reach this size.
CHUNK_SIZE = 1 << 20
#: Data items (ticks, commands...) waiting for the thread beyond which new ones are dropped.
QUEUE_LIMIT = 20_000
IDLE_POLL_S = 0.02
#: How often an unusable folder is probed again while no dive is recorded.
REPROBE_S = 5.0
ALARM_FAILED = "recording_failed"
#: Arming with less free space than this in the recordings folder is answered with a warning
#: (a dive at 20 Hz takes about 1 MiB a minute: this is well over an hour's worth).
MIN_FREE_BYTES = 100 * 2**20
ALARM_BEHIND = "recording_behind"


def software_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("l2rov-gcs")
    except PackageNotFoundError:
        return "unknown"


def dive_id(start_wall: float) -> str:
    """``dive-YYYYmmdd-HHMMSS`` in UTC; the caller adds ``-2``, ``-3``... if it is taken."""
    return "dive-" + dt.datetime.fromtimestamp(start_wall, dt.UTC).strftime("%Y%m%d-%H%M%S")


class DiveFile:
    """One MCAP file being written. Never overwrites a file; holds an exclusive ``flock`` on it
    so that a second station on the same folder does not take it for a crashed one."""

    def __init__(self, path: Path, meta: dict, *, scene_channels: bool = False):
        self.path = path
        self._f = open(path, "xb")
        try:
            fcntl.flock(self._f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            # the data CRC lets a reader check the whole file in one pass (gcs.recording.scan)
            self._w = Writer(self._f, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD,
                             enable_data_crcs=True)
            self._w.start(profile="", library=f"l2rov-gcs/{software_version()}")
            self._channels = {}
            for topic, schema in schemas.SCHEMAS.items():
                sid = self._w.register_schema(schema["title"], "jsonschema", schemas.encode(schema))
                self._channels[topic] = self._w.register_channel(topic, "json", sid)
            if scene_channels:  # after the dive's own, whose channel ids recovery knows by order
                for topic, kind in SCENE_TYPES.items():
                    sc = kind.get_schema()
                    sid = self._w.register_schema(sc.name, sc.encoding, sc.data)
                    self._channels[topic] = self._w.register_channel(topic, "protobuf", sid)
            self._w.add_metadata(schemas.META_DIVE, schemas.meta_encode(meta))
            self.flush()  # header and metadata on disk now: even a very short dive is recoverable
        except BaseException:
            self.abandon()
            path.unlink(missing_ok=True)
            raise
        self.dirty = False

    def write(self, topic: str, log_ns: int, publish_ns: int, data: bytes, seq: int) -> None:
        self._w.add_message(self._channels[topic], log_ns, data, publish_ns, seq)
        self.dirty = True

    def flush(self) -> None:
        """Close the open chunk, write it out and fsync: everything so far survives a crash."""
        self._w.flush()
        os.fsync(self._f.fileno())
        self.dirty = False

    def finish(self, summary: dict) -> None:
        """Summary metadata, then the summary section and footer: a complete, indexed file."""
        self._w.add_metadata(schemas.META_SUMMARY, schemas.meta_encode(summary))
        self._w.finish()
        self._f.flush()
        os.fsync(self._f.fileno())
        self._f.close()

    def abandon(self) -> None:
        try:
            self._f.close()
        except OSError:
            pass


class _Dive:
    """Thread-side state of the dive being written."""

    def __init__(self, file: DiveFile | None, t0: float, wall0: float):
        self.file = file
        self.scene_t = -math.inf  # vehicle time of the last /scene message
        self.pool_t = -math.inf  # ... and of the last one with the pool
        self.t0 = t0
        self.anchor_ns = int(round(wall0 * 1e9))
        self.start_ns = self.anchor_ns
        self.last_tel_ns = self.anchor_ns - 1
        self.last_t = t0
        self.seq = 0
        self.summary = SummaryBuilder()
        #: the dive's metadata (start, vehicle...), for the dive list while it is recorded
        self.meta: dict = {}

    def log_ns(self, t: float, telemetry: bool) -> int:
        ns = self.anchor_ns + int(round((t - self.t0) * 1e9))
        if telemetry:
            if ns <= self.last_tel_ns:  # the vehicle clock stepped back: re-anchor
                ns = self.last_tel_ns + 1
                self.anchor_ns = ns - int(round((t - self.t0) * 1e9))
            self.last_tel_ns = ns
            self.last_t = t
        return max(ns, self.start_ns)


class Recorder:
    """Records every armed period of the station's loop into ``folder``.

    ``describe()`` is called on the loop's side when a dive starts and returns the dive's
    metadata (vehicle, link, rate...) plus the gains and environment in effect, which are also
    written as the first messages of their channels. ``thread=False`` starts no writer thread:
    the caller drives :meth:`pump` itself (the benchmark does, with a simulated clock).
    """

    def __init__(self, folder: Path | str, describe, *, alarms=None,
                 flush_interval_s: float = FLUSH_INTERVAL_S, queue_limit: int = QUEUE_LIMIT,
                 thread: bool = True, compact: bool = True, geometry: ViewGeometry | None = None):
        self.folder = Path(folder)
        #: the vehicle as drawn: with it, each dive also carries the scene (SCENE_TYPES)
        self.geometry = geometry
        #: rewrite each finished dive into large chunks (gcs.recording.recovery.compact)
        self.compact = compact
        self.describe = describe
        self.alarms = alarms
        self.flush_interval_s = flush_interval_s
        self.queue_limit = queue_limit
        #: Why recording does not work right now (None when it does). Set by the thread only.
        self.error: str | None = None
        self.dropped = 0
        self.dives_written = 0
        #: Id of the dive whose file is open, or None. Set by the thread only.
        self.active_id: str | None = None
        self._q: deque = deque()
        self._pending: deque = deque(maxlen=256)
        self._lock = threading.Lock()  # guards diving/pending against commands from other threads
        self._diving = False
        self._last_drop = -1e9
        self._closing = False
        self._live: _Dive | None = None
        self._last_flush = -math.inf
        self._probe()
        self._thread = None
        if thread:
            self._thread = threading.Thread(target=self._run, name="dive-recorder", daemon=True)
            self._thread.start()

    # --- loop side (never blocks) --------------------------------------------------------------
    def on_tick(self, tel: TelemetrySample) -> None:
        if tel.armed:
            if not self._diving:
                with self._lock:
                    self._q.append(("start", self.describe(), tel.t, tel.wall_time))
                    while self._pending:
                        self._put(self._pending.popleft())
                    self._diving = True
            self._put(("tel", tel))
        else:
            if self._diving:
                with self._lock:
                    self._diving = False
                    self._q.append(("end",))
            self._pending.clear()
        self._sync_alarms()

    def end_dive(self) -> None:
        """Close the dive in progress now, not at the next disarmed tick: the control process
        that flew it is gone, so no tick will come to end it (its last event is already in)."""
        with self._lock:
            if self._diving:
                self._diving = False
                self._q.append(("end",))
            self._pending.clear()

    def note(self, topic: str, payload: dict) -> None:
        """A command, alarm or event (``payload["t"]`` = vehicle time of the last tick)."""
        item = ("msg", topic, payload, time.time())
        with self._lock:
            if self._diving:
                self._put(item)
            else:
                self._pending.append(item)  # may belong to the dive the next tick starts

    def _put(self, item) -> None:
        if len(self._q) >= self.queue_limit:
            self.dropped += 1
            self._last_drop = time.monotonic()
            return
        self._q.append(item)

    def _sync_alarms(self) -> None:
        if self.alarms is None:
            return
        err = self.error
        self.alarms.set(ALARM_FAILED, err is not None, err or "", "warning")
        self.alarms.set(ALARM_BEHIND, time.monotonic() - self._last_drop < 5.0,
                        "the recorder is falling behind: samples are not being recorded", "warning")

    def arm_warning(self) -> str | None:
        """Why the dive an arm starts may not be recorded, or None: the pilot is told in the arm's
        answer (arming is never refused for it). Cheap: a statvfs, in the server."""
        if self.error is not None:
            return f"this dive will not be recorded: {self.error}"
        try:
            free = shutil.disk_usage(self.folder).free
        except OSError as exc:
            return f"this dive may not be recorded: {self.folder}: {exc.strerror or exc}"
        if free < MIN_FREE_BYTES:
            return (f"only {free / 2**20:.1f} MiB free in {self.folder} (under {MIN_FREE_BYTES // 2**20} MiB): "
                    "the dive stops being recorded when the disk is full")
        return None

    # --- status --------------------------------------------------------------------------------
    def status(self) -> dict:
        return {"folder": str(self.folder), "ok": self.error is None, "error": self.error,
                "active": self.active_id, "dropped": self.dropped, "queued": len(self._q),
                "flush_interval_s": self.flush_interval_s}

    def live_summary(self) -> dict | None:
        """Summary of the dive being recorded so far (None when no dive is being recorded)."""
        d = self._live
        return None if d is None else d.summary.snapshot().result()

    def live_meta(self) -> dict:
        """Metadata of the dive being recorded (start, vehicle...), {} when none is."""
        d = self._live
        return {} if d is None else dict(d.meta)

    def close(self, timeout: float = 3.0) -> None:
        """End the dive in progress (if any), write everything and stop the thread."""
        with self._lock:
            if self._diving:
                self._diving = False
                self._q.append(("end",))
            self._closing = True
        if self._thread is None:  # driven by pump() (the benchmark)
            while self.pump(float("inf")):
                pass
            if self._live is not None:
                self._end()
            return
        self._thread.join(timeout)
        if self._thread.is_alive():
            log.error("recorder: the writer thread did not finish within %.1f s", timeout)

    # --- writer thread -------------------------------------------------------------------------
    def _probe(self) -> bool:
        """Is the folder usable? Sets or clears :attr:`error` accordingly."""
        probe = self.folder / f".probe-{os.getpid()}"
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            with open(probe, "wb") as f:
                f.write(b"ok")
                f.flush()
                os.fsync(f.fileno())  # a full disk may refuse the bytes only here
        except OSError as exc:
            self.error = f"recordings folder {self.folder} is not writable: {exc.strerror or exc}"
            return False
        finally:
            with contextlib.suppress(OSError):  # one that was made but not written is removed too
                probe.unlink()
        self.error = None
        return True

    def _run(self) -> None:
        last_probe = time.monotonic()
        while True:
            now = time.monotonic()
            if self.pump(now):
                continue
            if self._closing:
                if self._live is not None:
                    self._end()
                return
            if self._live is None and self.error is not None and now - last_probe >= REPROBE_S:
                last_probe = now
                self._probe()
            time.sleep(IDLE_POLL_S)

    def pump(self, now: float, limit: int = 200) -> int:
        """The writer thread's unit of work: write up to ``limit`` queued items, then flush if
        ``flush_interval_s`` has passed since the last flush. Returns the items written.
        (Public so that ``gcs bench recording`` can drive it with a simulated clock.)"""
        n = 0
        q = self._q
        while n < limit:
            try:
                item = q.popleft()
            except IndexError:
                break
            n += 1
            try:
                self._handle(item)
            except Exception as exc:  # keep the thread alive whatever a message holds
                self._fail(exc)
        d = self._live
        if d is not None and d.file is not None and d.file.dirty and now - self._last_flush >= self.flush_interval_s:
            try:
                d.file.flush()
            except Exception as exc:
                self._fail(exc)
            self._last_flush = now
        return n

    def _handle(self, item) -> None:
        kind = item[0]
        if kind == "tel":
            d = self._live
            if d is None:
                return
            tel = item[1]
            msg = tel.to_dict()
            ns = d.log_ns(tel.t, telemetry=True)
            d.summary.add(schemas.TELEMETRY, msg)
            if d.file is not None:
                d.seq += 1
                publish_ns = int(tel.wall_time * 1e9)
                d.file.write(schemas.TELEMETRY, ns, publish_ns, schemas.encode(msg), d.seq)
                if self.geometry is not None:
                    self._write_scene(d, tel.t, msg, ns, publish_ns)
        elif kind == "msg":
            d = self._live
            if d is None:
                return
            _, topic, payload, wall = item
            self._write(d, topic, payload, wall)
        elif kind == "start":
            if self._live is not None:
                self._end()
            self._start(*item[1:])
        elif kind == "end":
            if self._live is not None:
                self._end()

    def _write_scene(self, d: _Dive, t: float, msg: dict, ns: int, publish_ns: int) -> None:
        """The frame tree at this tick, and the drawn scene when SCENE_PERIOD_S has passed,
        stamped with the tick's log time (so Foxglove's timeline shows them with the telemetry)."""
        assert d.file is not None and self.geometry is not None
        stamp_s = ns / 1e9
        d.seq += 1
        d.file.write(scene.TRANSFORMS_TOPIC, ns, publish_ns, scene.transforms(msg, stamp_s).encode(), d.seq)
        if t - d.scene_t >= SCENE_PERIOD_S - 1e-9 or t < d.scene_t:
            d.scene_t = t
            pool = t - d.pool_t >= scene.POOL_PERIOD_S - 1e-9 or t < d.pool_t
            if pool:
                d.pool_t = t
            d.seq += 1
            d.file.write(scene.SCENE_TOPIC, ns, publish_ns, scene.scene(msg, self.geometry, stamp_s, pool).encode(),
                         d.seq)

    def _write(self, d: _Dive, topic: str, payload: dict, wall: float) -> None:
        t = payload.get("t")
        ns = d.log_ns(t if isinstance(t, (int, float)) else d.last_t, telemetry=False)
        d.summary.add(topic, payload)
        if d.file is not None:
            d.seq += 1
            d.file.write(topic, ns, int(wall * 1e9), schemas.encode(payload), d.seq)
            if topic == schemas.EVENTS and self.geometry is not None:
                d.seq += 1
                line = scene.log_entry(str(payload.get("kind")), str(payload.get("severity")),
                                       str(payload.get("message")), ns / 1e9)
                d.file.write(scene.LOG_TOPIC, ns, int(wall * 1e9), line.encode(), d.seq)

    def _start(self, desc: dict, t0: float, wall0: float) -> None:
        desc = dict(desc)
        gains = desc.pop("gains", None)
        env = desc.pop("environment", None)
        model = desc.pop("model", None)
        file = None
        base = dive_id(wall0)
        meta = {**desc, "start_unix": wall0,
                "start": dt.datetime.fromtimestamp(wall0, dt.UTC).isoformat().replace("+00:00", "Z"),
                "software_version": software_version(), "flush_interval_s": self.flush_interval_s,
                "log_time": "vehicle time, anchored at the wall clock of the first tick"}
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            for n in range(1, 1000):
                rid = base if n == 1 else f"{base}-{n}"
                path = self.folder / f"{rid}.mcap"
                if path.exists():
                    continue
                self.active_id = rid
                try:
                    file = DiveFile(path, {"id": rid, **meta}, scene_channels=self.geometry is not None)
                    break
                except FileExistsError:
                    continue
            else:
                raise OSError(errno.EEXIST, "no free dive file name", str(self.folder / base))
            self.error = None
        except OSError as exc:
            self.active_id = None
            self.error = f"cannot record the dive in {self.folder}: {exc.strerror or exc}"
            log.error("recorder: %s", self.error)
        d = _Dive(file, t0, wall0)
        d.meta = {"id": self.active_id, **meta}
        self._live = d
        if gains is not None:
            self._write(d, schemas.GAINS, {"t": t0, "source": "dive start", **gains}, wall0)
        if env is not None:
            self._write(d, schemas.DISTURBANCE, {"t": t0, "source": "dive start", **env}, wall0)
        if model is not None:
            self._write(d, schemas.MODEL, {"t": t0, "source": "dive start", **model}, wall0)

    def _end(self) -> None:
        d = self._live
        self._live = None
        if d is not None and d.file is not None:
            try:
                d.file.finish(d.summary.result())
                self.dives_written += 1
            except Exception as exc:
                self._fail(exc, d)
            else:
                # the file is whole now: listed and usable at once; the compacted copy replaces
                # it atomically later (readers keep the file they opened)
                self.active_id = None
                if self.compact and not self._closing:  # a station stopping does not wait for it
                    if self._thread is None:  # driven by pump(): done before pump() returns
                        self._compact(d.file.path)
                    else:
                        # on a thread of its own: the writer goes straight on with the next dive
                        # (its 0.25 s flushes are the crash-safety promise; compacting takes seconds)
                        threading.Thread(target=self._compact, args=(d.file.path,), name="dive-compact",
                                         daemon=True).start()
        self.active_id = None

    @staticmethod
    def _compact(path: Path) -> None:
        """The finished dive rewritten into larger chunks: crash safety mattered only while it
        was recorded, and larger chunks open a one-hour dive in milliseconds. The rewrite is
        heavy Python work, so it runs in a process of its own at a lower priority (a thread of
        the recorder only waits for it); a failure leaves the file as it was (whole either way)."""
        import subprocess
        import sys

        try:
            r = subprocess.run([sys.executable, "-m", "gcs.recording.recovery", "compact", str(path)],
                               capture_output=True, text=True, timeout=600)
            if r.returncode not in (0, 1):
                log.error("recorder: compacting %s failed: %s", path.name, r.stderr.strip()[-500:])
        except (OSError, subprocess.SubprocessError) as exc:
            log.error("recorder: could not compact %s (%s); it stays as recorded", path.name, exc)

    def _fail(self, exc: Exception, d: _Dive | None = None) -> None:
        """Stop writing this dive (it keeps its summary), remember why; the file is recovered
        on the next start as far as it got."""
        d = d or self._live
        what = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
        path = d.file.path if d is not None and d.file is not None else self.folder
        self.error = f"recording stopped: {what} ({path})"
        log.error("recorder: %s", self.error, exc_info=not isinstance(exc, OSError))
        if d is not None and d.file is not None:
            d.file.abandon()
            d.file = None
