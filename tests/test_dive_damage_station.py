"""Damaged dive files against the real server: it starts, deletes and overwrites nothing, answers
no 5xx, and says of each file what it holds; `gcs replay` refuses bad files in one line."""

from __future__ import annotations

import shutil
import subprocess
import sys
import time

import pytest

from gcs.offline.bench.launch import ROOT, StationProcess, free_port
from gcs.recording.scan import inspect
from tests.recording_files import synthetic_dive

pytestmark = pytest.mark.station


def whole_dive(folder):
    return synthetic_dive(folder, 300)


def variants(data: bytes, chunks) -> dict[str, bytes]:
    n = len(data)
    garbage = bytearray(data)
    garbage[n // 4:n // 4 + 2048] = bytes(range(256)) * 8
    zeroed = bytearray(data)
    zeroed[chunks[30].offset:chunks[30].offset + 64] = bytes(64)
    summary = bytearray(data)
    summary[-300:-200] = bytes(range(100))
    return {"dive-cut": bytes(garbage[: 3 * n // 4]), "dive-garbage": bytes(garbage), "dive-zeroed": bytes(zeroed),
            "dive-summary": bytes(summary), "dive-empty": b"", "dive-foreign": b"GIF89a" + bytes(300)}


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    src = tmp_path_factory.mktemp("src")
    path = whole_dive(src)
    data = path.read_bytes()
    folder = tmp_path_factory.mktemp("recordings")
    shutil.copy(path, folder / "dive-whole.mcap")
    files = variants(data, inspect(path).chunks)
    for name, content in files.items():
        (folder / f"{name}.mcap").write_bytes(content)
    return folder, files, data


@pytest.mark.slow
def test_a_station_starts_on_damaged_files_and_tells_the_truth(folder):
    folder, files, whole = folder
    s = StationProcess("--recordings", str(folder), time_scale=10.0, timeout=120)
    try:
        c = s.client
        rows = c.get("/api/v1/recordings").json()
        states = {r["id"]: r["state"] for r in rows}
        assert len(rows) == len(states) == 7  # each listed once
        assert states == {"dive-whole": "complete", "dive-cut": "recovered", "dive-garbage": "recovered",
                          "dive-zeroed": "recovered", "dive-summary": "recovered", "dive-empty": "damaged",
                          "dive-foreign": "damaged"}
        for name, content in files.items():  # nothing deleted or overwritten
            assert (folder / "quarantine" / f"{name}.mcap").read_bytes() == content
        assert (folder / "dive-whole.mcap").read_bytes() == whole
        for r in rows:
            rid = r["id"]
            for method, path in (("GET", ""), ("GET", "/csv"), ("GET", "/mcap"), ("HEAD", "/mcap"),
                                 ("HEAD", "/csv"), ("GET", "/profile")):
                resp = c.request(method, f"/api/v1/recordings/{rid}{path}")
                assert resp.status_code < 500, (rid, path, resp.text)
            resp = c.post("/api/v1/replay", json={"recording": rid})
            assert resp.status_code in (200, 409), (rid, resp.text)
        c.delete("/api/v1/replay")
        empty = c.get("/api/v1/recordings/dive-empty").json()
        assert empty["damage"] == [
            "the file is empty: nothing in it can be salvaged (kept as quarantine/dive-empty.mcap)"]
        r = c.get("/api/v1/recordings/dive-foreign/csv")
        assert r.status_code == 409 and "damaged beyond salvage: not an MCAP file" in r.json()["detail"]
        assert "recovered on the next start" not in r.text
        # HEAD answers like GET
        get, head = c.get("/api/v1/recordings/dive-whole/mcap"), c.head("/api/v1/recordings/dive-whole/mcap")
        assert head.status_code == 200 and head.content == b""
        assert head.headers["content-length"] == get.headers["content-length"] == str(len(whole))
        # a salvaged dive's CSV says so first, then every row the new file holds
        d = c.get("/api/v1/recordings/dive-garbage").json()
        lines = c.get("/api/v1/recordings/dive-garbage/csv").text.splitlines()
        assert lines[0].startswith("# recovered from a damaged or cut-short file: ")
        assert d["recovery"]["report"] in lines[0] and " unreadable (" in d["recovery"]["report"]
        assert lines[1].startswith("t [s],") and len(lines) - 2 == d["channels"]["/telemetry"]
        s.stop()
        first = s.output()
        assert first.count("holds no dive") == 2
        # the next start tries nothing again and logs nothing again
        s = StationProcess("--recordings", str(folder), time_scale=10.0, timeout=120)
        rows2 = s.client.get("/api/v1/recordings").json()
        assert {r["id"]: r["state"] for r in rows2} == states
        assert "holds no dive" not in s.output() and "recovered" not in s.output()
        assert sorted(p.name for p in (folder / "quarantine").iterdir()) == sorted(
            [f"{n}.mcap" for n in files] + ["dive-empty.json", "dive-foreign.json"])
    finally:
        s.stop()


@pytest.mark.slow
def test_damage_found_while_running_is_reported_exported_and_replayed_around(tmp_path):
    path = whole_dive(tmp_path)
    rid = path.stem
    s = StationProcess("--recordings", str(tmp_path), time_scale=10.0, timeout=120)
    try:
        c = s.client
        assert c.get(f"/api/v1/recordings/{rid}").json()["state"] == "complete"
        whole_csv = c.get(f"/api/v1/recordings/{rid}/csv").text.splitlines()
        ref = inspect(path).chunks[25]
        data = bytearray(path.read_bytes())
        data[ref.offset + 40:ref.offset + 100] = b"\xee" * 60  # damaged on disk while the station runs
        path.write_bytes(bytes(data))
        row = c.get(f"/api/v1/recordings/{rid}").json()
        assert row["state"] == "damaged" and row["complete"] is False
        assert "unreadable" in row["damage"][0]
        csv = c.get(f"/api/v1/recordings/{rid}/csv")
        assert csv.status_code == 200
        lines = csv.text.splitlines()
        assert lines[0] == "# damaged: rows are missing where the file does not read: " + row["damage"][0]
        lost = len(whole_csv) - (len(lines) - 1)
        assert 0 < lost < 20 and lines[1:] == [x for x in whole_csv if x in set(lines[1:])]
        # replay: a seek into the damage and playing across it are answered, and said
        r = c.post("/api/v1/replay", json={"recording": rid})
        assert r.status_code == 200
        gap = r.json()["replay"]["gaps"][0]
        r = c.post("/api/v1/replay/control", json={"action": "seek", "time_s": (gap["start_s"] + gap["end_s"]) / 2})
        assert r.status_code == 200 and abs(r.json()["replay"]["time_s"] - gap["start_s"]) < 1e-6
        c.post("/api/v1/replay/control", json={"action": "speed", "speed": 16})
        c.post("/api/v1/replay/control", json={"action": "play"})
        deadline = time.monotonic() + 20
        while not c.get("/api/v1/replay").json()["replay"]["ended"]:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        st = c.get("/api/v1/replay").json()["replay"]
        assert st["error"] is None and st["notice"].startswith("skipped damage: t = ")
        codes = [e["code"] for e in c.get("/api/v1/events").json()]
        assert codes.count("replay_gap") == 1  # once per damaged region, however often crossed
        c.delete("/api/v1/replay")
        # the next start salvages it: the damaged original kept, the rest whole
        s.stop()
        s = StationProcess("--recordings", str(tmp_path), time_scale=10.0, timeout=120)
        assert s.client.get(f"/api/v1/recordings/{rid}").json()["state"] == "recovered"
        assert (tmp_path / "quarantine" / path.name).read_bytes() == bytes(data)
    finally:
        s.stop()


@pytest.mark.parametrize("name,words", [
    ("dive-empty", "holds no dive: the file is empty"), ("dive-foreign", "holds no dive: not an MCAP file"),
    ("dive-cut", "was cut short"), ("dive-garbage", "is damaged"), ("dive-summary", "is damaged"),
])
def test_gcs_replay_refuses_a_bad_file_in_one_line(folder, tmp_path, name, words):
    _, files, _ = folder
    path = tmp_path / f"{name}.mcap"
    path.write_bytes(files[name])
    r = subprocess.run([sys.executable, "-m", "gcs.cli", "replay", str(path), "--no-view", "--no-foxglove", "--port",
                        str(free_port())], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith(f"gcs replay: {path} {words}"), r.stderr
    assert "Traceback" not in r.stderr + r.stdout and path.read_bytes() == files[name]
    if name != "dive-empty" and name != "dive-foreign":
        assert "salvages" in r.stderr and "quarantine" in r.stderr
