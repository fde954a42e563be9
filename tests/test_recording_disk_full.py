"""The recorder when the disk fills mid-dive: an alarm, a loop that never waits, and a file that
the next start recovers up to the last flush. The recorder runs in-process here, its file
writes going to a real file that starts refusing bytes (ENOSPC) past a size limit."""

import errno
import time

import pytest

from gcs.alarms import Alarms
from gcs.recording import schemas, writer
from gcs.recording.library import DiveLibrary
from gcs.recording.writer import ALARM_FAILED, Recorder
from tests.recording_files import read_dive, sample

LIMIT = 60_000


class FillingFile:
    """A real file that raises ENOSPC once LIMIT bytes were written, as a full disk does."""

    def __init__(self, f):
        self._f = f
        self.written = 0

    def write(self, data):
        if self.written + len(data) > LIMIT:
            raise OSError(errno.ENOSPC, "No space left on device")
        self.written += len(data)
        return self._f.write(data)

    def __getattr__(self, name):
        return getattr(self._f, name)


@pytest.fixture()
def filling_disk(monkeypatch):
    real_open = open

    def fake_open(path, mode="r", *args, **kw):
        f = real_open(path, mode, *args, **kw)
        return FillingFile(f) if "x" in mode else f

    monkeypatch.setattr(writer, "open", fake_open, raising=False)


def test_disk_full_mid_dive(tmp_path, filling_disk):
    alarms = Alarms()
    rec = Recorder(tmp_path, lambda: {"vehicle": "l2rov", "link": "sim", "rate_hz": 20.0}, alarms=alarms,
                   flush_interval_s=0.05)
    slowest = 0.0
    i = 0
    rec.on_tick(sample(i, armed=False))
    while ALARM_FAILED not in alarms:
        i += 1
        assert i < 20_000, "the disk never filled"
        t0 = time.perf_counter()
        rec.on_tick(sample(i))
        slowest = max(slowest, time.perf_counter() - t0)
        time.sleep(0.001)
    for _ in range(50):  # the loop keeps flying: ticks after the failure are taken as usual
        i += 1
        t0 = time.perf_counter()
        rec.on_tick(sample(i))
        slowest = max(slowest, time.perf_counter() - t0)
    rec.on_tick(sample(i + 1, armed=False))
    rec.close()
    # on_tick never waits for the writer: it appends to a deque. It can still wait for the GIL
    # while the writer thread runs Python (up to the 5 ms switch interval, more on a loaded
    # machine), so the bound is loose; blocking on a file would take far longer.
    assert slowest < 0.05, f"on_tick took {slowest * 1e3:.1f} ms"
    alarm = next(a for a in alarms.active() if a.code == ALARM_FAILED)
    assert "No space left on device" in alarm.message and rec.error == alarm.message
    # next start: the partial file is recovered, everything up to the last flush in it
    (path,) = tmp_path.glob("*.mcap")
    lib = DiveLibrary(tmp_path)
    assert lib.recover_all() == [path.stem]
    d = read_dive(path)
    tel = [m for _, _, m in d["messages"][schemas.TELEMETRY]]
    assert len(tel) > 20 and [m["seq"] for m in tel] == list(range(1, len(tel) + 1))
    assert lib.list()[0]["recovered"] is True


def test_the_failure_clears_when_recording_works_again(tmp_path, filling_disk, monkeypatch):
    alarms = Alarms()
    rec = Recorder(tmp_path, lambda: {"vehicle": "l2rov"}, alarms=alarms, flush_interval_s=0.05)
    rec.on_tick(sample(0, armed=False))
    i = 0
    while ALARM_FAILED not in alarms:
        i += 1
        assert i < 20_000
        rec.on_tick(sample(i))
        time.sleep(0.001)
    rec.on_tick(sample(i + 1, armed=False))
    monkeypatch.undo()  # space again
    for j in range(i + 2, i + 12):
        rec.on_tick(sample(j))
        time.sleep(0.01)
    rec.on_tick(sample(i + 13, armed=False))
    rec.close()
    assert rec.error is None and rec.dives_written == 1


def test_a_stuck_disk_never_holds_up_the_loop(tmp_path, monkeypatch):
    """The writer stalls for a second on every flush (a slow or hung disk): ticks keep being
    taken at once, wait in the queue, and all reach the file in the end."""
    real_flush = writer.DiveFile.flush

    def slow_flush(self):
        time.sleep(1.0)
        real_flush(self)

    monkeypatch.setattr(writer.DiveFile, "flush", slow_flush)
    rec = Recorder(tmp_path, lambda: {"vehicle": "l2rov"}, flush_interval_s=0.05)
    rec.on_tick(sample(0, armed=False))
    slowest = 0.0
    for i in range(1, 301):
        t0 = time.perf_counter()
        rec.on_tick(sample(i))
        slowest = max(slowest, time.perf_counter() - t0)
        time.sleep(0.002)
    queued = rec.status()["queued"]
    rec.on_tick(sample(301, armed=False))
    rec.close(timeout=10)
    assert slowest < 0.05, f"on_tick took {slowest * 1e3:.1f} ms"
    assert queued > 50  # the writer was stuck while the ticks kept coming
    (path,) = tmp_path.glob("*.mcap")
    assert len(read_dive(path)["messages"][schemas.TELEMETRY]) == 300
