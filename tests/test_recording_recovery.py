"""Recovery of files cut anywhere (a crash mid-write, a power cut leaving zeros or junk), and what
a station feeds the recorder (events, alarms), in-process with a stepped clock."""

import asyncio
import shutil

import pytest

from gcs.recording import schemas
from gcs.recording.library import DiveLibrary
from gcs.recording.recovery import salvage
from gcs.recording.scan import inspect
from gcs.server.station import Station
from gcs.shared.clock import SteppedClock
from tests.recording_files import read_dive, synthetic_dive


@pytest.fixture(scope="module")
def original(tmp_path_factory):
    """A 400-tick dive written as the live recorder writes it (a flush every 0.25 s)."""
    path = synthetic_dive(tmp_path_factory.mktemp("original"), 400)
    tel = [m for _, _, m in read_dive(path)["messages"][schemas.TELEMETRY]]
    assert len(tel) == 400
    return path, tel


@pytest.mark.parametrize("tail", [b"", b"\0" * 4096, bytes(range(256)) * 8], ids=["cut", "zeros", "junk"])
def test_a_file_cut_anywhere_recovers_to_a_prefix_of_the_dive(original, tmp_path, tail):
    path, tel = original
    data = path.read_bytes()
    kept = []
    for frac in [i / 23 for i in range(1, 23)]:
        cut = tmp_path / f"dive-cut-{int(frac * 1000)}.mcap"
        cut.write_bytes(data[: int(len(data) * frac)] + tail)
        assert inspect(cut).state == "incomplete"
        meta = salvage(cut)
        assert inspect(cut).state == "complete" and meta["recovered"] is True
        assert (tmp_path / "quarantine" / cut.name).read_bytes() == data[: int(len(data) * frac)] + tail
        got = [m for _, _, m in read_dive(cut)["messages"].get(schemas.TELEMETRY, [])]
        assert got == tel[: len(got)]  # nothing invented, nothing reordered
        kept.append(len(got))
    assert kept == sorted(kept) and kept[-1] > 350  # the later the cut, the more is kept


def test_what_is_not_an_mcap_file_is_kept_in_quarantine_and_listed_damaged(tmp_path):
    junk = tmp_path / "dive-junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    assert DiveLibrary(tmp_path).recover_all() == []
    assert (tmp_path / "quarantine" / "dive-junk.mcap").read_bytes() == b"not an mcap file at all"
    assert [(r["complete"], r["state"]) for r in DiveLibrary(tmp_path).list()] == [(False, "damaged")]


def test_a_file_another_process_writes_is_not_touched(original, tmp_path):
    import fcntl

    path, _ = original
    busy = tmp_path / "dive-busy.mcap"
    shutil.copy(path, busy)
    data = busy.read_bytes()
    busy.write_bytes(data[: len(data) // 2])
    with open(busy, "rb") as f:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX)  # as the writer of a running station holds it
        assert DiveLibrary(tmp_path).recover_all() == []
    assert inspect(busy).state == "incomplete"
    assert DiveLibrary(tmp_path).recover_all() == ["dive-busy"]


def test_station_events_and_alarms_are_recorded(tmp_path):
    clock = SteppedClock()
    st = Station("l2rov", clock=clock, recordings=tmp_path)

    def tick(n=1):
        for _ in range(n):
            clock.advance(st.loop.period_s)
            st.loop.tick()

    tick(2)
    st.core.arm()
    tick(5)
    st.record_event("test_event", "something happened", "warning")
    st.alarms.raise_("test_alarm", "look at this")
    tick(5)
    st.alarms.clear("test_alarm")
    tick(2)
    st.core.disarm()
    tick(2)
    asyncio.run(st.stop())
    (path,) = tmp_path.glob("*.mcap")
    d = read_dive(path)
    ev = [m for _, _, m in d["messages"][schemas.EVENTS]]
    assert [(e["kind"], e["message"], e["severity"]) for e in ev if e["kind"] == "test_event"] == \
        [("test_event", "something happened", "warning")]
    al = [(m["event"], m["code"]) for _, _, m in d["messages"][schemas.ALARMS] if m["code"] == "test_alarm"]
    assert al == [("raised", "test_alarm"), ("cleared", "test_alarm")]
    assert len(d["messages"][schemas.TELEMETRY]) == 12
    summary = DiveLibrary(tmp_path).details(path.stem)["summary"]
    assert [a["code"] for a in summary["alarms"]] == ["test_alarm"]
    # stamped with the last tick's vehicle time: raised after the 5th dive tick, cleared after the 10th
    assert summary["alarms"][0]["raised_s"] == pytest.approx(0.20, abs=1e-9)
    assert summary["alarms"][0]["cleared_s"] == pytest.approx(0.45, abs=1e-9)
