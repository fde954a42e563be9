"""Dive files that never lie: a corruption matrix generated here, salvaged and checked in-process.

Each case damages a copy of a real dive file (written by the recorder as a live dive is, one
chunk per 0.25 s) and checks that nothing is deleted or overwritten (the original
bytes are in quarantine/), every message of every chunk the damage did not touch is kept, nothing
is invented, and the state the library reports matches what the file holds.
"""

from __future__ import annotations

import json
import shutil
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from gcs.recording import csv_export, schemas
from gcs.recording.library import DiveBusy, DiveLibrary
from gcs.recording.reader import DiveReader
from gcs.recording.replay import ReplayFailed, ReplaySession
from gcs.recording.scan import inspect
from tests.recording_files import sample, synthetic_dive


@pytest.fixture(scope="module")
def original(tmp_path_factory):
    """A 400-tick dive as the live recorder writes it, with its chunks and every message."""
    path = synthetic_dive(tmp_path_factory.mktemp("original"), 400, note_every=50, note=lambda rec, i: rec.note(
        schemas.EVENTS, {"t": i * 0.05, "code": "test", "severity": "info", "message": f"e{i}"}))
    check = inspect(path)
    assert check.state == "complete" and len(check.chunks) > 70
    chunks = []
    with open(path, "rb") as f:
        reader = make_reader(f)
        for ix in reader.get_summary().chunk_indexes:
            seqs = {m.sequence for _, _, m in reader.iter_messages(starting_at=ix.message_start_time,
                                                                    ending_at=ix.message_end_time)}
            chunks.append((ix.chunk_start_offset, ix.chunk_start_offset + ix.chunk_length, seqs))
    return {"path": path, "bytes": path.read_bytes(), "check": check, "messages": messages_by_seq(path),
            "chunks": chunks}


def messages_by_seq(path) -> dict[int, tuple[str, int, bytes]]:
    with open(path, "rb") as f:
        return {m.sequence: (c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages()}


def intact_sequences(original, lo: int, hi: int) -> set[int]:
    """Sequence numbers of the messages in chunks lying wholly outside the bytes [lo, hi)."""
    out = set()
    for a, b, seqs in original["chunks"]:
        if b <= lo or a >= hi:
            out |= seqs
    return out


def salvage_case(original, tmp_path, data: bytes, damaged: tuple[int, int] | None) -> dict:
    """Write ``data`` as a dive, run the start-up salvage, check the promises; the new row.
    ``damaged``: the bytes of the original dive that ``data`` lost (None: ``data`` is not the
    dive at all, and nothing in it can be kept)."""
    folder = tmp_path / "rec"
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir()
    path = folder / "dive-x.mcap"
    path.write_bytes(data)
    lib = DiveLibrary(folder)
    before = lib.list()  # listing a damaged file never raises, and says it is not whole
    assert [r["id"] for r in before] == ["dive-x"]
    if data != original["bytes"]:
        assert before[0]["state"] == "damaged" and before[0]["complete"] is False and before[0]["damage"]
    done = lib.recover_all()
    kept = folder / "quarantine" / "dive-x.mcap"
    assert kept.read_bytes() == data  # nothing deleted or overwritten
    rows = lib.list()
    assert [r["id"] for r in rows] == ["dive-x"]  # listed once
    row = rows[0]
    if not path.exists():  # nothing in it at all
        assert damaged is None or not intact_sequences(original, *damaged), "gave up on whole chunks"
        assert done == [] and row["state"] == "damaged" and "nothing in it can be salvaged" in row["damage"][0]
        assert json.loads((folder / "quarantine" / "dive-x.json").read_text())["salvaged"] is False
        assert lib.recover_all() == [] and kept.read_bytes() == data  # never tried again
        return row
    assert damaged is not None, "salvaged something from a file that is not a dive"
    assert done == ["dive-x"] and row["state"] == "recovered" and row["complete"] is True
    got = messages_by_seq(path)
    for seq, msg in got.items():  # nothing invented, nothing changed
        assert original["messages"][seq] == msg
    lost = intact_sequences(original, *damaged) - set(got)
    assert not lost, f"messages of intact chunks lost: {sorted(lost)[:10]}"
    details = lib.details("dive-x")
    rec = details["recovery"]
    assert rec["messages"] == len(got) and rec["original"] == "quarantine/dive-x.mcap"
    assert rec["report"].startswith(f"{len(got)} ")
    assert details["channels"].get(schemas.TELEMETRY, 0) == sum(1 for t, _, _ in got.values()
                                                                  if t == schemas.TELEMETRY)
    assert lib.recover_all() == []  # a salvaged file is whole: not touched again
    return row


CASES = settings(max_examples=25, deadline=None, derandomize=True,
                 suppress_health_check=[HealthCheck.function_scoped_fixture])


@CASES
@given(frac=st.floats(0.01, 0.999))
def test_truncation_anywhere(original, tmp_path, frac):
    data = original["bytes"]
    cut = max(1, int(len(data) * frac))
    salvage_case(original, tmp_path, data[:cut], (cut, len(data) + 1))


@CASES
@given(frac=st.floats(0.02, 0.98), size=st.integers(1, 4096), fill=st.binary(min_size=1, max_size=64))
def test_garbage_block_anywhere(original, tmp_path, frac, size, fill):
    data = bytearray(original["bytes"])
    at = int(len(data) * frac)
    end = min(len(data), at + size)
    block = (fill * (size // len(fill) + 1))[: end - at]
    if bytes(data[at:end]) == block:
        return
    data[at:end] = block
    salvage_case(original, tmp_path, bytes(data), (at, end))


@CASES
@given(which=st.integers(0, 70))
def test_zeroed_chunk_header(original, tmp_path, which):
    data = bytearray(original["bytes"])
    ref = original["check"].chunks[which]
    data[ref.offset:ref.offset + 64] = bytes(64)
    row = salvage_case(original, tmp_path, bytes(data), (ref.offset, ref.offset + 64))
    assert row["state"] == "recovered"


def test_the_issues_case_garbage_at_a_quarter_truncated_at_three_quarters(original, tmp_path):
    data = bytearray(original["bytes"])
    n = len(data)
    data[n // 4:n // 4 + 2048] = bytes(range(256)) * 8
    row = salvage_case(original, tmp_path, bytes(data[: 3 * n // 4]), (n // 4, n + 1))
    lib = DiveLibrary(tmp_path / "rec")
    report = lib.details("dive-x")["recovery"]["report"]
    # the chunks after the garbage are kept: more than the quarter before it
    kept = lib.details("dive-x")["recovery"]["messages"]
    assert kept > 0.6 * len(original["messages"]) and " unreadable (" in report and row["state"] == "recovered"


def test_garbled_summary_keeps_every_message(original, tmp_path):
    data = bytearray(original["bytes"])
    data[-300:-200] = bytes(range(100))
    salvage_case(original, tmp_path, bytes(data), (len(data) - 300, len(data) - 200))
    assert len(messages_by_seq(tmp_path / "rec" / "dive-x.mcap")) == len(original["messages"])


@pytest.mark.parametrize("data,reason", [(b"", "the file is empty"), (b"PK\x03\x04" + bytes(500), "not an MCAP file")],
                         ids=["empty", "foreign"])
def test_files_with_no_dive_are_quarantined_once_with_the_reason(original, tmp_path, data, reason):
    row = salvage_case(original, tmp_path, data, None)
    assert row["damage"][0].startswith(reason)
    lib = DiveLibrary(tmp_path / "rec")
    with pytest.raises(DiveBusy, match="damaged beyond salvage"):
        lib.complete_facts(lib.path("dive-x"))
    lib.delete("dive-x")  # the operator may throw it away
    assert lib.list() == []


# --- damage found while the station runs: detected on read, reported, skipped ------------------------

@pytest.fixture()
def damaged_in_place(original, tmp_path):
    """The whole dive with one chunk overwritten in the middle (footer, summary intact)."""
    data = bytearray(original["bytes"])
    ref = original["check"].chunks[40]
    data[ref.offset + 30:ref.offset + 90] = b"\xff" * 60
    path = tmp_path / "dive-y.mcap"
    path.write_bytes(bytes(data))
    return path, ref


def test_damage_under_an_intact_footer_is_detected(original, damaged_in_place):
    path, ref = damaged_in_place
    lib = DiveLibrary(path.parent)
    (row,) = lib.list()
    assert row["state"] == "damaged" and row["complete"] is False
    (gap_text,) = row["damage"]
    details = lib.details("dive-y")
    telemetry = [m for m in original["messages"].values() if m[0] == schemas.TELEMETRY]
    # the details count what reads, not what the summary claims
    lost = sum(1 for t, ns, _ in telemetry if ref.start_ns <= ns <= ref.end_ns)
    assert details["channels"][schemas.TELEMETRY] == len(telemetry) - lost
    in_chunk = sum(1 for m in original["messages"].values() if ref.start_ns <= m[1] <= ref.end_ns)
    assert "unreadable" in gap_text and f"{in_chunk} messages lost" in gap_text


def test_csv_of_a_damaged_dive_names_the_gap_first_and_has_every_readable_row(original, damaged_in_place):
    path, ref = damaged_in_place
    lib = DiveLibrary(path.parent)
    facts = lib.complete_facts(path)
    reader = DiveReader(path, facts["check"])
    text = "".join(csv_export.lines(reader.telemetry(), notes=csv_export.damage_notes(
        facts["state"], facts["damage"], facts["recovery"])))
    lines = text.splitlines()
    assert lines[0].startswith("# damaged: rows are missing where the file does not read: t = ")
    assert lines[1].startswith("t [s],")
    seqs = [int(line.split(",")[2]) for line in lines[2:]]
    telemetry = sorted(json.loads(d)["seq"] for t, ns, d in original["messages"].values()
                       if t == schemas.TELEMETRY and not ref.start_ns <= ns <= ref.end_ns)
    assert seqs == telemetry


def test_replay_seeks_and_plays_across_the_damage(original, damaged_in_place):
    path, ref = damaged_in_place
    readable = sorted(json.loads(d)["seq"] for t, ns, d in original["messages"].values()
                      if t == schemas.TELEMETRY and not ref.start_ns <= ns <= ref.end_ns)
    events, shown = [], []
    reader = DiveReader(path)
    s = ReplaySession(reader, "dive-y", lambda sess, smp, data, rw: shown.append(data["seq"]),
                      on_event=lambda *e: events.append(e))
    try:
        (gap,) = reader.gaps
        s.seek((gap.start_s + gap.end_s) / 2)  # into the damage: the last sample before it
        assert s.current()["seq"] == shown[-1] and abs(s.time_s - gap.start_s) < 1e-6
        assert events[-1][0] == "replay_gap" and "damaged region" in events[-1][2]
        n = len(events)
        s.step(1)  # over it
        assert abs(s.time_s - gap.end_s) < 1e-6 and s.state()["notice"].startswith("skipped damage")
        assert s.state()["error"] is None
        s.seek(0.0)
        k = len(shown)
        s.step(1000)
        s.step(1000)  # plays through: every readable sample once, in order, nothing else
        assert shown[k - 1:] == readable
        assert all(e[0] == "replay_gap" for e in events[n:])
        assert s.state()["ended"] is True
    finally:
        s.close()


def test_a_failure_in_the_replay_thread_ends_the_replay_with_the_reason(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "dive-bad.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("t", "jsonschema", b"{}")
        cid = w.register_channel(schemas.TELEMETRY, "json", sid)
        for i in range(1, 40):
            data = b"this is not json" if i == 20 else json.dumps({"t": i * 0.05, "seq": i}).encode()
            w.add_message(cid, 1_000_000_000 + i * 50_000_000, data, 0, i)
        w.finish()
    events = []
    s = ReplaySession(DiveReader(path), "dive-bad", lambda *a: None, on_event=lambda *e: events.append(e))
    try:
        s.set_speed(16)
        s.play()
        for _ in range(500):  # wait for the thread to reach the bad sample (at most 5 s)
            if s.state()["error"]:
                break
            time.sleep(0.01)
        st_ = s.state()
        # it stopped at the sample that could not be read (the 20th, 0.95 s in), showing the one before
        assert st_["playing"] is False and "JSONDecodeError" in st_["error"] and st_["seq"] == 19
        assert events[-1][0] == "replay_failed" and "at t = 0.95 s" in events[-1][2]
        with pytest.raises(ReplayFailed, match="this replay stopped"):
            s.play()
    finally:
        s.close()


def test_a_finished_dive_is_compacted_with_every_message(original, tmp_path):
    """What the recorder does when a dive ends: the same messages, in far fewer chunks (not
    when the station is stopping: it does not wait for that)."""
    from gcs.recording.writer import Recorder

    rec = Recorder(tmp_path, lambda: {"vehicle": "l2rov", "link": "sim", "rate_hz": 20.0}, thread=False)
    rec.on_tick(sample(0, armed=False))
    for i in range(1, 401):
        rec.on_tick(sample(i))
        if i % 50 == 0:
            rec.note(schemas.EVENTS, {"t": i * 0.05, "code": "test", "severity": "info", "message": f"e{i}"})
        rec.pump(now=i * 0.05)
    rec.on_tick(sample(401, armed=False))
    rec.pump(now=100.0)  # the dive ends: the writer runs the compaction process and waits for it
    rec.close()
    (path,) = tmp_path.glob("*.mcap")
    check = inspect(path)
    assert check.state == "complete" and len(check.chunks) < len(original["check"].chunks) / 10
    got = messages_by_seq(path)
    assert sorted(got) == sorted(original["messages"])
    assert [(t, json.loads(d).get("seq")) for t, _, d in got.values()] == [
        (t, json.loads(d).get("seq")) for t, _, d in original["messages"].values()]
