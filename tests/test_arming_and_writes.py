"""Arming never surprises, every command reads back what it wrote, and the dive being recorded
heads the dive list: over the REST API and the websocket of a real `gcs run`."""

import json
import math
import threading

import pytest
from websockets.sync.client import connect

from gcs.offline.bench.launch import StationProcess
from tests.recording_files import fly_a_dive
from tests.stations import reset

pytestmark = pytest.mark.station


@pytest.fixture(scope="module")
def station(tmp_path_factory):
    s = StationProcess("--initial-depth", "0.6", "--recordings", str(tmp_path_factory.mktemp("rec")),
                       time_scale=5.0)
    yield s
    s.stop()


@pytest.fixture()
def api(station):
    yield station.client
    reset(station.client)


class Samples:
    """Every telemetry sample of an observer websocket, in a thread."""

    def __init__(self, station):
        self.ws = connect(station.ws_url("observer"))
        self.samples: list[dict] = []
        self.cond = threading.Condition()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        try:
            for raw in self.ws:
                m = json.loads(raw)
                if m["type"] == "telemetry":
                    with self.cond:
                        self.samples.append(m["data"])
                        self.cond.notify_all()
        except Exception:
            pass

    def wait(self, pred, timeout=20.0):
        with self.cond:
            ok = self.cond.wait_for(lambda: any(pred(s) for s in self.samples), timeout)
        assert ok, "no such sample"
        return next(s for s in self.samples if pred(s))

    def close(self):
        self.ws.close()
        self.thread.join(5)


def test_rearming_holds_the_present_state_and_never_resumes_targets(api, station):
    api.post("/api/v1/arm")
    api.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True})
    api.put("/api/v1/setpoint", json={"depth_m": 0.9, "yaw_deg": 60.0})
    api.post("/api/v1/trajectory", json={"depth_m": [[0, 0.9], [200, 0.2]], "yaw_deg": [[200, -90]]})
    assert api.get("/api/v1/trajectory").json()["active"] is True
    api.post("/api/v1/disarm")
    t_off = api.get("/api/v1/telemetry").json()["t"]
    station.wait_for(lambda s: s["t"] > t_off + 1.0)  # it drifts, disarmed, for a second
    feed = Samples(station)
    try:
        before = feed.wait(lambda s: not s["armed"])
        st = api.post("/api/v1/arm").json()
        assert st["armed"] is True and st["modes"] == {"auto_depth": True, "auto_heading": True}
        first = feed.wait(lambda s: s["armed"] and s["seq"] > before["seq"])
        prev = next(s for s in feed.samples if s["seq"] == first["seq"] - 1)
    finally:
        feed.close()
    assert not prev["armed"]
    # the references are the depth and heading measured at the tick before the arm applied
    assert first["depth_ref_m"] == pytest.approx(max(prev["depth_m"], 0.0), abs=1e-12)
    assert first["yaw_ref_deg"] == pytest.approx(prev["yaw_deg"], abs=1e-9)
    assert first["depth_rate_ref_mps"] == 0.0 and first["yaw_rate_ref_dps"] == 0.0
    assert abs(first["depth_ref_m"] - 0.9) > 0.05 and abs(first["yaw_ref_deg"] - 60.0) > 5.0
    tr = api.get("/api/v1/trajectory").json()
    assert tr["active"] is False and tr["depth_m"] is None and tr["yaw_deg"] is None
    sp = api.get("/api/v1/setpoint").json()
    assert sp["depth_m"] == pytest.approx(first["depth_ref_m"], abs=1e-12)
    # arming again while armed changes nothing
    api.put("/api/v1/setpoint", json={"depth_m": 0.5})
    api.post("/api/v1/arm")
    assert api.get("/api/v1/setpoint").json()["depth_m"] == 0.5


def test_every_command_reads_back_what_it_wrote(api):
    """Each response is the state after the command; a GET straight after agrees, every time."""
    def same(write, read, n=8):
        for i in range(n):
            got = write(i)
            assert got == read(), f"round {i}"

    same(lambda i: api.post("/api/v1/arm" if i % 2 == 0 else "/api/v1/disarm").json()["armed"],
         lambda: api.get("/api/v1/status").json()["armed"])
    api.post("/api/v1/arm")
    same(lambda i: api.put("/api/v1/modes", json={"auto_depth": i % 2 == 0, "auto_heading": i % 3 == 0}).json(),
         lambda: api.get("/api/v1/modes").json())
    same(lambda i: api.put("/api/v1/gains/depth", json={"b_p": 20 + i, "d_p": 0.05, "mu_p": 0.1, "b_d": 10,
                                                         "d_d": 0.1, "mu_d": 0.2}).json(),
         lambda: api.get("/api/v1/gains").json())
    same(lambda i: api.post("/api/v1/gains/preset",
                            json={"name": ("paper-case1", "paper-case2")[i % 2]}).json(),
         lambda: api.get("/api/v1/gains").json())
    api.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True})
    same(lambda i: api.put("/api/v1/setpoint", json={"depth_m": 0.3 + 0.05 * i, "yaw_deg": 10.0 * i - 170}).json(),
         lambda: api.get("/api/v1/setpoint").json())
    got = api.put("/api/v1/setpoint", json={"yaw_deg": 200.0}).json()
    assert got["yaw_deg"] == pytest.approx(-160.0) and got["depth_m"] == pytest.approx(0.65)

    def traj(i):
        r = api.post("/api/v1/trajectory", json={"depth_m": [[0, 0.4], [100 + i, 0.6]]}).json()
        return r["depth_m"], r["duration_s"]

    same(traj, lambda: (lambda r: (r["depth_m"], r["duration_s"]))(api.get("/api/v1/trajectory").json()))
    cancelled = api.delete("/api/v1/trajectory").json()
    assert cancelled["active"] is False and api.get("/api/v1/trajectory").json()["active"] is False
    same(lambda i: api.post("/api/v1/sim/disturbance", json={"buoyancy_n": float(i)}).json(),
         lambda: api.get("/api/v1/sim/disturbance").json())


def test_the_dive_being_recorded_is_listed_first_with_its_facts(api, station):
    api.post("/api/v1/arm")
    t = api.get("/api/v1/telemetry").json()["t"]
    station.wait_for(lambda s: s["t"] > t + 0.5)
    api.post("/api/v1/disarm")
    api.post("/api/v1/arm")
    t = api.get("/api/v1/telemetry").json()["t"]
    station.wait_for(lambda s: s["t"] > t + 0.5)
    rows = api.get("/api/v1/recordings").json()
    assert len(rows) >= 2
    head = rows[0]
    assert head["active"] is True and head["complete"] is False
    assert head["vehicle"] == "l2rov" and head["start"].endswith("Z")
    assert math.isfinite(head["duration_s"]) and head["duration_s"] > 0
    assert head["start"] >= rows[1]["start"], "newest first"
    assert not any(r["active"] for r in rows[1:])


def test_control_and_replay_commands_read_back_what_they_wrote(api, station):
    who = api.post("/api/v1/control/take", json={"name": "script"}).json()
    assert who == api.get("/api/v1/control").json() and who["you_hold"] is True
    assert api.post("/api/v1/control/release").json() == api.get("/api/v1/control").json()
    dive = fly_a_dive(station, vehicle_seconds=1.0)
    opened = api.post("/api/v1/replay", json={"recording": dive}).json()
    try:
        got = api.get("/api/v1/replay").json()
        assert opened == {"mode": got["mode"], "replay": got["replay"]} and got["mode"] == "replay"
        for body in ({"action": "speed", "speed": 4}, {"action": "seek", "time_s": 0.2},
                     {"action": "step", "n": 2}, {"action": "step", "n": -1}):
            r = api.post("/api/v1/replay/control", json=body).json()["replay"]
            assert r == api.get("/api/v1/replay").json()["replay"], body
    finally:
        closed = api.delete("/api/v1/replay").json()
    assert closed["mode"] == "live" == api.get("/api/v1/replay").json()["mode"]
