"""The recorder when the disk fills mid-dive: an alarm, a loop that never waits, and a file that
the next start recovers up to the last flush. The recorder runs in-process here, its file
writes going to a real file that starts refusing bytes (ENOSPC) past a size limit.

No test here times anything. The full-disk tests drive the writer's side themselves
(``thread=False`` and :meth:`Recorder.pump` on a stepped clock), so what reaches the disk is the
same on every run, and check that no file is opened or written while ``on_tick`` runs. The
stuck-disk test holds the real writer thread inside a flush with an event, and shows that every
tick is taken while it is held. How long ``on_tick`` takes is a benchmark figure
(``gcs bench recording``), not a test's."""

import errno
import threading

import pytest

from gcs.recording import schemas, writer
from gcs.recording.library import DiveLibrary
from gcs.recording.writer import ALARM_FAILED, Recorder
from gcs.shared.alarms import Alarms
from tests.recording_files import read_dive, sample

pytestmark = pytest.mark.station

LIMIT = 60_000
PERIOD_S = 0.05  # the samples' 20 Hz grid; also the stepped clock's step


class FillingDisk:
    """What the recorder opens for writing: real files that raise ENOSPC once LIMIT bytes were
    written in all, as a full disk does. Counts the file work done while ``ticking`` is set."""

    def __init__(self):
        self.written = 0
        self.writes = 0
        self.ticking = False
        self.io_during_tick = 0

    def open(self, path, mode="r", *args, **kw):
        self.io_during_tick += self.ticking
        f = open(path, mode, *args, **kw)
        return FillingFile(f, self) if "x" in mode else f


class FillingFile:
    def __init__(self, f, disk: FillingDisk):
        self._f = f
        self._disk = disk

    def write(self, data):
        disk = self._disk
        disk.io_during_tick += disk.ticking
        if disk.written + len(data) > LIMIT:
            raise OSError(errno.ENOSPC, "No space left on device")
        disk.written += len(data)
        disk.writes += 1
        return self._f.write(data)

    def __getattr__(self, name):
        return getattr(self._f, name)


@pytest.fixture()
def filling_disk(monkeypatch):
    disk = FillingDisk()
    monkeypatch.setattr(writer, "open", disk.open, raising=False)
    return disk


def tick(rec: Recorder, disk: FillingDisk, s) -> None:
    """The loop's side: one on_tick, with the disk watching for file work during it."""
    disk.ticking = True
    try:
        rec.on_tick(s)
    finally:
        disk.ticking = False


def fill_the_disk(rec, disk, alarms, flushed=None) -> int:
    """Arm and tick (writing each tick on the stepped clock) until the failure alarm is up;
    returns the last tick's index."""
    tick(rec, disk, sample(0, armed=False))
    i = 0
    while ALARM_FAILED not in alarms:
        i += 1
        assert i < 20_000, "the disk never filled"
        tick(rec, disk, sample(i))
        if flushed is not None:
            flushed["tick"] = i
        rec.pump(i * PERIOD_S)
    return i


def test_disk_full_mid_dive(tmp_path, filling_disk, monkeypatch):
    disk = filling_disk
    real_flush = writer.DiveFile.flush
    flushed = {"tick": 0, "last": None, "failed": None}

    def flush(self):
        try:
            real_flush(self)
        except OSError:
            flushed["failed"] = flushed["tick"]
            raise
        flushed["last"] = flushed["tick"]  # the ticks up to here are on the disk

    monkeypatch.setattr(writer.DiveFile, "flush", flush)
    alarms = Alarms()
    rec = Recorder(tmp_path, lambda: {"vehicle": "l2rov", "link": "sim", "rate_hz": 20.0}, alarms=alarms,
                   flush_interval_s=0.25, thread=False)
    i = fill_the_disk(rec, disk, alarms, flushed)
    taken = 0
    for _ in range(50):  # the loop keeps flying: ticks after the failure are taken as usual
        i += 1
        tick(rec, disk, sample(i))
        taken += rec.pump(i * PERIOD_S)
    tick(rec, disk, sample(i + 1, armed=False))
    rec.close()
    # on_tick only queues: no file was opened or written while it ran, however full the disk
    assert disk.writes > 0 and disk.io_during_tick == 0
    assert taken == 50 and rec.dropped == 0 and rec.status()["queued"] == 0
    alarm = next(a for a in alarms.active() if a.code == ALARM_FAILED)
    assert "No space left on device" in alarm.message and rec.error == alarm.message
    # next start: the partial file is recovered, everything up to the last flush in it
    (path,) = tmp_path.glob("*.mcap")
    lib = DiveLibrary(tmp_path)
    assert lib.recover_all() == [path.stem]
    d = read_dive(path)
    tel = [m for _, _, m in d["messages"][schemas.TELEMETRY]]
    assert flushed["last"] > 20, "the disk filled after some flushes"
    assert [m["seq"] for m in tel] == list(range(1, len(tel) + 1))
    # all that the last good flush wrote, and no more than the failing one held (its chunk
    # may have reached the disk before the write that failed)
    assert flushed["last"] <= len(tel) <= flushed["failed"]
    assert lib.list()[0]["recovered"] is True


def test_the_failure_clears_when_recording_works_again(tmp_path, filling_disk, monkeypatch):
    disk = filling_disk
    alarms = Alarms()
    rec = Recorder(tmp_path, lambda: {"vehicle": "l2rov"}, alarms=alarms, flush_interval_s=0.05, thread=False)
    i = fill_the_disk(rec, disk, alarms)
    tick(rec, disk, sample(i + 1, armed=False))
    rec.pump((i + 1) * PERIOD_S)
    monkeypatch.undo()  # space again
    for j in range(i + 2, i + 12):
        rec.on_tick(sample(j))
        rec.pump(j * PERIOD_S)
    assert rec.error is None, "the next dive's file opened"
    rec.on_tick(sample(i + 13, armed=False))
    assert ALARM_FAILED not in alarms
    rec.close()
    assert rec.error is None and rec.dives_written == 1


def test_a_stuck_disk_never_holds_up_the_loop(tmp_path, monkeypatch):
    """The writer hangs in a flush (a slow or hung disk) until the test lets it go: ticks keep
    being taken at once, wait in the queue, and all reach the file in the end."""
    real_flush = writer.DiveFile.flush
    stuck, release = threading.Event(), threading.Event()
    released = []  # per flush: True when the test let it go, False when its wait expired

    def hung_flush(self):
        stuck.set()
        released.append(release.wait(30.0))
        real_flush(self)

    monkeypatch.setattr(writer.DiveFile, "flush", hung_flush)
    rec = Recorder(tmp_path, lambda: {"vehicle": "l2rov"}, flush_interval_s=0.05)
    try:
        rec.on_tick(sample(0, armed=False))
        rec.on_tick(sample(1))  # the dive starts: the writer opens its file and hangs in the first flush
        assert stuck.wait(30.0), "the writer never reached the disk"
        for i in range(2, 301):
            rec.on_tick(sample(i))
        # all 300 ticks were taken while the writer was still held in that flush
        assert released == [], "the ticks waited for the disk"
        assert rec.status()["queued"] == 300
    finally:
        release.set()
    rec.on_tick(sample(301, armed=False))
    rec.close(timeout=30)
    assert released[0] is True
    (path,) = tmp_path.glob("*.mcap")
    assert [m["seq"] for _, _, m in read_dive(path)["messages"][schemas.TELEMETRY]] == list(range(1, 301))


class RefusingFile:
    """A file on a disk with no space left: made, but every write refused (ENOSPC)."""

    def __init__(self, f):
        self._f = f

    def write(self, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    def __getattr__(self, name):
        return getattr(self._f, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._f.close()


def refusing_open(path, mode="r", *args, **kw):
    f = open(path, mode, *args, **kw)
    return RefusingFile(f) if "w" in mode or "x" in mode else f


def test_a_probe_on_a_full_disk_leaves_no_file_behind(tmp_path, monkeypatch):
    monkeypatch.setattr(writer, "open", refusing_open, raising=False)
    rec = Recorder(tmp_path, lambda: {}, thread=False)
    assert rec.error == f"recordings folder {tmp_path} is not writable: No space left on device"
    assert rec._probe() is False and rec._probe() is False  # the writer's retries
    assert list(tmp_path.iterdir()) == []  # no .probe-<pid> files piling up


def test_arming_with_little_space_left_is_answered_with_a_warning(tmp_path, monkeypatch):
    rec = Recorder(tmp_path, lambda: {}, thread=False)
    assert rec.arm_warning() is None
    monkeypatch.setattr(writer.shutil, "disk_usage", lambda p: type("U", (), {"free": 10 * 2**20})())
    assert rec.arm_warning() == (f"only 10.0 MiB free in {tmp_path} (under 100 MiB): the dive stops being "
                                 "recorded when the disk is full")
    rec.error = "recordings folder x is not writable: No space left on device"
    assert rec.arm_warning() == f"this dive will not be recorded: {rec.error}"


def test_arming_where_nothing_can_be_recorded_says_so_in_the_answer(tmp_path):
    from gcs.offline.bench.launch import StationProcess

    (tmp_path / "file").write_text("not a folder")
    st = StationProcess("--recordings", str(tmp_path / "file" / "rec"))
    try:
        r = st.client.post("/api/v1/arm")
        assert r.status_code == 200 and r.json()["armed"] is True  # arming is never refused for it
        why = f"recordings folder {tmp_path / 'file' / 'rec'} is not writable: Not a directory"
        assert r.json()["warnings"] == [f"this dive will not be recorded: {why}"]
        ev = [e for e in st.client.get("/api/v1/events").json() if e["code"] == "recording_at_risk"]
        assert len(ev) == 1 and ev[0]["severity"] == "warning"
    finally:
        st.stop()


def test_a_salvage_on_a_still_full_disk_leaves_the_file_as_it_was_and_nothing_else(tmp_path, monkeypatch, caplog):
    import logging

    from gcs.recording import recovery
    from gcs.recording.scan import inspect
    from tests.recording_files import synthetic_dive

    whole = synthetic_dive(tmp_path / "made", 200)
    folder = tmp_path / "rec"
    folder.mkdir()
    cut = folder / whole.name
    data = whole.read_bytes()[: len(whole.read_bytes()) * 2 // 3]  # cut short, as by a crash
    cut.write_bytes(data)
    monkeypatch.setattr(recovery, "open", refusing_open, raising=False)
    with pytest.raises(recovery.SalvageFailed, match="No space left on device"):
        recovery.salvage(cut)
    assert cut.read_bytes() == data and sorted(p.name for p in folder.rglob("*")) == [cut.name, "quarantine"]
    # at start-up: one line in the log, no traceback, and the same clean folder
    with caplog.at_level(logging.WARNING):
        assert DiveLibrary(folder, None).recover_all() == []
    (rec,) = [r for r in caplog.records if "could not be salvaged" in r.getMessage()]
    assert rec.exc_info is None and rec.levelno == logging.WARNING
    assert sorted(p.name for p in folder.rglob("*")) == [cut.name, "quarantine"]
    monkeypatch.undo()  # space again: the next start salvages it
    assert DiveLibrary(folder, None).recover_all() == [cut.stem]
    assert inspect(cut).state == "complete" and (folder / "quarantine" / cut.name).read_bytes() == data
