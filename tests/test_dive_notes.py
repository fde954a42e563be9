"""Notes on dives, short dives and downloads by ticket: the rules alone, then on a real `gcs run`
over a recordings folder holding two synthetic dives (one of 15 s down to 3 m, one of 0.2 s
at the surface), restarted once to show that a note outlives the server."""

from __future__ import annotations

import hashlib
import shutil
import socket

import httpx
import pytest

from gcs.offline.bench.launch import StationProcess
from gcs.recording import dive_notes
from gcs.recording.summary import is_short
from gcs.server.api.tickets import TTL_S, Tickets
from sim.errors import RangeError
from tests.recording_files import synthetic_dive
from tests.stations import running

LONG, SHORT = "dive-20260101-000000", "dive-20260101-000100"


# --- the rules ----------------------------------------------------------------------------------
@pytest.mark.parametrize("summary,short", [
    ({"duration_s": 9.99, "max_depth_m": 0.1}, True),
    ({"duration_s": 0.0, "max_depth_m": None}, True),  # armed and disarmed within a tick
    ({"duration_s": 10.0, "max_depth_m": 0.0}, False),
    ({"duration_s": 3.0, "max_depth_m": 0.1000001}, False),
    ({"duration_s": 1500.0, "max_depth_m": 0.6}, False),
    ({}, False),  # a summary that says nothing: shown
    ({"duration_s": None, "max_depth_m": 0.0}, False),
])
def test_a_short_dive_lasts_under_10_s_and_never_goes_below_0_1_m(summary, short):
    assert is_short(summary) is short


@pytest.mark.parametrize("text,value", [
    ("x" * 2001, "2001 characters"),
    ("bell \x07", "U+0007 at character 5"),
    ("nul \x00", "U+0000 at character 4"),
    ("half \ud83d of a fish", "U+D83D at character 5"),
])
def test_note_refusals_name_the_field_the_value_and_the_range(text, value):
    with pytest.raises(RangeError) as e:
        dive_notes.check_text(text)
    assert (e.value.field, e.value.value) == ("text", value)
    assert e.value.allowed in str(e.value) and value in str(e.value)


def test_notes_take_2000_code_points_tabs_and_line_breaks():
    assert dive_notes.check_text("🐟" * 2000) == "🐟" * 2000
    assert dive_notes.check_text("a\tb\r\nc") == "a\tb\r\nc"


def test_a_ticket_serves_once_and_lapses():
    now = [100.0]
    t = Tickets(clock=lambda: now[0])
    a, ta = t.issue(LONG, "csv")
    b, _ = t.issue(LONG, "mcap")
    assert len(a) == 43 and a != b
    assert t.redeem(a) == ta and (ta.recording, ta.format) == (LONG, "csv")
    assert t.redeem(a) is None, "one download"
    now[0] += TTL_S
    assert t.redeem(b) is None, "lapsed after a minute"
    assert t.redeem("made-up") is None


# --- on a station -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """The recordings folder with the two dives (each recorded alone, then named)."""
    root = tmp_path_factory.mktemp("notes")
    rec = root / "recordings"
    rec.mkdir()
    for rid, ticks in ((LONG, 300), (SHORT, 5)):
        (root / rid).mkdir()
        shutil.move(synthetic_dive(root / rid, ticks), rec / f"{rid}.mcap")
    return rec


@pytest.fixture(scope="module")
def station(folder):
    yield from running("--recordings", str(folder), time_scale=10.0)


def observer(station) -> httpx.Client:
    return httpx.Client(base_url=station.url, timeout=5.0,
                        headers={"Authorization": f"Bearer {station.observer_token}"})


def sha(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.station
def test_the_list_says_which_dives_are_short_from_their_summaries(station):
    rows = {r["id"]: r for r in station.client.get("/api/v1/recordings").json()}
    assert (rows[LONG]["duration_s"], rows[LONG]["max_depth_m"], rows[LONG]["short"]) == (14.95, 3.0, False)
    assert (rows[SHORT]["duration_s"], rows[SHORT]["max_depth_m"], rows[SHORT]["short"]) == (0.2, 0.05, True)
    assert rows[LONG]["note"] is None


@pytest.mark.station
def test_a_pilot_writes_a_note_and_an_observer_reads_it(station, folder):
    c = station.client
    mcap = sha(folder / f"{LONG}.mcap")
    assert c.get(f"/api/v1/recordings/{LONG}/note").json() == {
        "id": LONG, "text": "", "updated": None, "by": None, "max_chars": 2000, "editable": True}
    text = "Cable snagged at 0.4 m; π ≈ 3.14 🐟\nsecond line"
    r = c.put(f"/api/v1/recordings/{LONG}/note", json={"text": text}, headers={"X-GCS-Name": "lab bench"})
    assert r.status_code == 200, r.text
    assert (r.json()["text"], r.json()["by"]) == (text, "lab bench")
    with observer(station) as o:
        got = o.get(f"/api/v1/recordings/{LONG}/note").json()
        assert (got["text"], got["editable"]) == (text, False)
        r = o.put(f"/api/v1/recordings/{LONG}/note", json={"text": "an observer's"})
        assert r.status_code == 403 and "observer" in r.json()["detail"]
        row = next(x for x in o.get("/api/v1/recordings").json() if x["id"] == LONG)
        assert row["note"]["text"] == text
    # beside the file, which is not touched; the note is no dive
    on_disk = (folder / f"{LONG}.note.json").read_text(encoding="utf-8")
    assert "π ≈ 3.14 🐟" in on_disk
    assert sha(folder / f"{LONG}.mcap") == mcap
    assert sorted(r["id"] for r in c.get("/api/v1/recordings").json()) == [LONG, SHORT]


@pytest.mark.station
def test_bad_notes_are_refused_naming_field_value_and_range_and_change_nothing(station):
    c = station.client
    before = c.get(f"/api/v1/recordings/{SHORT}/note").json()
    url = f"/api/v1/recordings/{SHORT}/note"
    r = c.put(url, json={"text": "x" * 2001})
    assert r.status_code == 422
    assert r.json()["detail"] == [{"field": "text", "value": "2001 characters",
                                   "msg": "text is 2001 characters long: a note holds at most 2000 characters"}]
    (d,) = c.put(url, json={"text": "ring \x07"}).json()["detail"]
    assert (d["field"], d["value"]) == ("text", "U+0007 at character 5") and "tabs and line breaks" in d["msg"]
    json_type = {"Content-Type": "application/json"}
    (d,) = c.put(url, content=b'{"text": "half \\ud83d"}', headers=json_type).json()["detail"]
    assert d["field"] == "text" and "surrogate" in d["msg"]
    (d,) = c.put(url, content=b'{"text": "\xff"}', headers=json_type).json()["detail"]
    assert (d["field"], d["value"]) == ("body", "ff 22 7d") and "not valid UTF-8" in d["msg"]
    (d,) = c.put(url, json={"text": 5}).json()["detail"]
    assert d["field"] == "text" and d["value"] == 5
    assert c.put(url, json={"text": "a", "pinned": True}).json()["detail"][0]["field"] == "pinned"
    assert c.get(f"/api/v1/recordings/{SHORT}/note").json() == before
    assert c.put("/api/v1/recordings/dive-nope/note", json={"text": "a"}).status_code == 404
    (d,) = c.put("/api/v1/recordings/no.such/note", json={"text": "a"}).json()["detail"]
    assert (d["field"], d["value"]) == ("id", "no.such")
    # the longest note fits, and an empty one removes it
    assert c.put(url, json={"text": "🐟" * 2000}).status_code == 200
    assert c.put(url, json={"text": ""}).json()["text"] == ""
    assert c.get(url).json()["updated"] is None


@pytest.mark.station
def test_a_download_by_ticket_needs_no_token_and_serves_once(station, folder):
    c = station.client
    assert httpx.get(f"{station.url}/api/v1/recordings/{LONG}/ticket").status_code == 401
    with observer(station) as o:  # observers download too
        t = o.get(f"/api/v1/recordings/{LONG}/ticket", params={"format": "csv"}).json()
    assert (t["format"], t["filename"], t["expires_in_s"]) == ("csv", f"{LONG}.csv", 60.0)
    assert station.token not in t["url"] and t["url"].startswith("/api/v1/downloads/")
    r = httpx.get(station.url + t["url"])
    assert r.status_code == 200
    assert r.headers["content-disposition"] == f'attachment; filename="{LONG}.csv"'
    assert r.content == c.get(f"/api/v1/recordings/{LONG}/csv").content
    assert r.text.count("\n") == 301  # the header and the 300 ticks
    again = httpx.get(station.url + t["url"])
    assert again.status_code == 404 and "ask for a new one" in again.json()["detail"]
    t = c.get(f"/api/v1/recordings/{LONG}/ticket", params={"format": "mcap"}).json()
    assert httpx.get(station.url + t["url"]).content == (folder / f"{LONG}.mcap").read_bytes()
    (d,) = c.get(f"/api/v1/recordings/{LONG}/ticket", params={"format": "zip"}).json()["detail"]
    assert (d["field"], d["value"], d["msg"]) == ("format", "zip", "format = 'zip': choose csv or mcap")
    assert c.get("/api/v1/recordings/dive-nope/ticket").status_code == 404
    assert httpx.get(station.url + "/api/v1/downloads/" + "A" * 43).status_code == 404
    # the open prefix opens nothing else: a path climbing out of it reaches no other route
    with socket.create_connection(("127.0.0.1", station.port)) as s:
        s.sendall(b"GET /api/v1/downloads/../status HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        answer = b""
        while chunk := s.recv(4096):
            answer += chunk
    assert answer.split(b"\r\n", 1)[0].endswith(b"404 Not Found"), answer[:200]


@pytest.mark.station
def test_a_note_outlives_the_server_and_goes_with_its_dive(station, folder):
    text = "kept across a restart"
    assert station.client.put(f"/api/v1/recordings/{SHORT}/note", json={"text": text}).status_code == 200
    station.stop()
    again = StationProcess("--recordings", str(folder), time_scale=10.0)
    try:
        c = again.client
        assert c.get(f"/api/v1/recordings/{SHORT}/note").json()["text"] == text
        rows = c.get("/api/v1/recordings").json()
        assert sorted(r["id"] for r in rows) == [LONG, SHORT]
        assert [r["state"] for r in rows] == ["complete", "complete"], "the salvage at start left both alone"
        assert not (folder / "quarantine").exists() or not any((folder / "quarantine").iterdir())
        assert c.delete(f"/api/v1/recordings/{SHORT}").status_code == 200
        assert not (folder / f"{SHORT}.note.json").exists()
        assert c.get(f"/api/v1/recordings/{SHORT}/note").status_code == 404
        assert (folder / f"{LONG}.note.json").exists()
    finally:
        again.stop()


def test_a_link_named_like_a_note_is_neither_read_nor_written_through(tmp_path):
    from gcs.recording.library import DiveLibrary

    folder = tmp_path / "recordings"
    folder.mkdir()
    rid = synthetic_dive(folder, 10).stem
    outside = tmp_path / "outside.json"
    outside.write_text('{"text": "a secret elsewhere"}')
    (folder / f"{rid}.note.json").symlink_to(outside)
    (folder / f"{rid}.note.json.writing").symlink_to(outside)
    lib = DiveLibrary(folder)
    assert lib.note(rid) is None and lib.list()[0]["note"] is None
    assert lib.set_note(rid, "mine", "test")["text"] == "mine"
    assert outside.read_text() == '{"text": "a secret elsewhere"}'
    assert not (folder / f"{rid}.note.json").is_symlink() and lib.note(rid)["text"] == "mine"
    assert sorted(p.name for p in folder.iterdir()) == [f"{rid}.mcap", f"{rid}.note.json"]
