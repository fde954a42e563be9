"""The Python client against a real station: typed answers, its exceptions, telemetry streams,
the waiting helpers, recordings and replay, and who it is for the control lease."""

from __future__ import annotations

import asyncio
import json
import math

import pytest
from websockets.sync.client import connect

from gcs.client import AsyncStation, ControlConflict, Refused, Station, StationError, WaitTimeout
from gcs.client.endpoints import DEFAULT_URL, settings
from gcs.control.gains import PAPER_CASE1
from gcs.mission.settle import Settle
from gcs.server.api.bodies import GainsIn
from gcs.shared.telemetry import TelemetrySample
from tests.mission_station import client, finish_dive
from tests.stations import running
from tests.waiting import wait_until

pytestmark = pytest.mark.station


@pytest.fixture(scope="module")
def station(folder):
    yield from running("--recordings", str(folder), "--initial-depth", "0.3", time_scale=10.0, timeout=120)


@pytest.fixture
def st(station):
    with client(station) as c:
        c.disarm()
        yield c
        c.set_disturbance()
        c.disarm()


def test_url_and_token_default_to_the_environment(monkeypatch):
    monkeypatch.setenv("GCS_URL", "http://10.0.0.2:9000/")
    monkeypatch.setenv("GCS_TOKEN", "abc")
    assert settings(None, None) == ("http://10.0.0.2:9000", "abc")
    assert settings("http://h:1", "t") == ("http://h:1", "t")
    monkeypatch.delenv("GCS_URL")
    monkeypatch.delenv("GCS_TOKEN")
    assert settings(None, "t") == (DEFAULT_URL, "t")
    with pytest.raises(ValueError, match="GCS_TOKEN"):
        Station()


def test_a_refusal_carries_the_field_value_and_message(st):
    with pytest.raises(Refused) as info:
        st.set_setpoint(depth_m=500.0)
    e = info.value
    assert (e.field, e.value, e.status) == ("depth_m", 500.0, 422)
    # the simulated pool's floor (1.2 m) is the limit here, not the vehicle's 100 m rating
    assert e.message == ("depth_m = 500.0 is outside the allowed range [0.0, 1.1] m: below the floor at 1.2 m "
                         "(targets stay 0.1 m above it)")
    with pytest.raises(Refused) as info:
        st.set_gains("yaw", PAPER_CASE1.yaw.to_json() | {"mu_d": 1.5})
    assert (info.value.field, info.value.value) == ("mu_d", 1.5)
    with pytest.raises(Refused) as info:  # a mission: every problem, each naming its step
        st.start_mission({"name": "m", "steps": [{"type": "goto", "depth_m": -1.0},
                                                 {"type": "preset", "name": "nope"}]})
    assert [p["field"] for p in info.value.problems] == ["steps[0].depth_m", "steps[1].name"]
    assert info.value.field == "steps[0].depth_m" and info.value.value == -1.0
    with pytest.raises(StationError) as info:
        st.mission("m0-nothing")
    assert info.value.status == 404 and not isinstance(info.value, Refused)


def test_a_lease_conflict_names_the_holder(st, station):
    st.release_control()
    with connect(station.ws_url("pilot", name="alice")) as ws:
        assert json.loads(ws.recv(timeout=5))["control"]["you_hold"] is True
        with pytest.raises(ControlConflict) as info:
            st.arm()
        assert info.value.holder_name == "alice" and info.value.holder["via"] == "websocket"
        assert info.value.status == 409 and "held by alice" in str(info.value)
    assert st.status()["armed"] is False


def test_typed_answers(st):
    g = st.gains()
    assert isinstance(g["depth"], GainsIn) and set(g) == {"depth", "yaw"}
    assert st.apply_preset("paper-case1")["depth"].b_p == PAPER_CASE1.depth.b_p
    back = st.set_gains("depth", PAPER_CASE1.depth.to_json() | {"b_p": 55.0})
    assert back["depth"].b_p == 55.0 and math.isinf(PAPER_CASE1.depth.d_p) and back["depth"].d_p is None
    st.arm()
    assert st.set_modes(auto_depth=True, auto_heading=True).auto_depth is True
    assert st.set_setpoint(depth_m=0.4, yaw_deg=10.0).depth_m == 0.4
    s = st.latest()
    assert isinstance(s, TelemetrySample) and len(s.thrust_n) == 6
    assert st.set_disturbance(buoyancy_n=2.0, damping_scale={"yaw": 1.9})["buoyancy_n"] == 2.0
    tr = st.set_trajectory(depth_m=[[2.0, 0.5]])
    assert tr["depth_m"][-1] == [2.0, 0.5]
    assert st.cancel_trajectory()["active"] is False


def test_telemetry_streams_typed_samples_sync_and_async(st, station):
    seqs = []
    for s in st.telemetry():
        assert isinstance(s, TelemetrySample)
        seqs.append(s.seq)
        if len(seqs) == 10:
            break
    assert seqs == list(range(seqs[0], seqs[0] + 10))  # every tick, in order, none dropped

    async def stream():
        async with AsyncStation(station.url, station.token) as a:
            out = []
            async for s in a.telemetry():
                out.append(s)
                if len(out) == 5:
                    break
            assert (await a.latest()).seq >= out[-1].seq
            return out

    got = asyncio.run(stream())
    assert [s.seq - got[0].seq for s in got] == [0, 1, 2, 3, 4]


def test_its_own_websocket_holding_control_does_not_lock_its_rest_calls_out(st):
    st.release_control()
    it = st.telemetry()
    next(it)  # the stream is open; nobody held control, so this pilot websocket took it
    sock = st._sockets[0]
    assert sock.holds is True
    holder = st.control()["holder"]
    assert holder["client_id"] == sock.client_id and holder["via"] == "websocket"
    st.arm()  # sent as that websocket (X-GCS-Client), so no conflict with itself
    assert st.status()["armed"] is True
    it.close()
    assert st._sockets == []
    # the lease ends when the station sees the stream close, which is after close() returns
    wait_until(lambda: st.control()["holder"] is None, "the lease ending with the stream")


def test_wait_until_and_wait_settled(st):
    st.arm()
    st.set_modes(auto_depth=True, auto_heading=True)
    t_start = st.latest().t
    s = st.wait_until(lambda x: x.t >= t_start + 1.0, timeout=30)
    assert s.t >= t_start + 1.0
    with pytest.raises(WaitTimeout) as info:
        st.wait_until(lambda x: x.depth_m > 50.0, timeout=0.5)
    assert isinstance(info.value.last, TelemetrySample) and isinstance(info.value, TimeoutError)
    st.set_setpoint(depth_m=0.5)
    s = st.wait_settled(depth_tol=0.01, yaw_tol=1.0, for_s=1.0, timeout=60)
    assert abs(s.depth_err_m) <= 0.01 and abs(s.depth_m - 0.5) < 0.02

    async def settled():
        async with AsyncStation(st.url, st.token) as a:
            await a.set_setpoint(depth_m=0.3)
            return await a.wait_settled(depth_tol=0.01, yaw_tol=None, for_s=0.5, timeout=60)

    assert abs(asyncio.run(settled()).depth_m - 0.3) < 0.02


def test_settle_needs_the_whole_window_within_tolerance():
    s = Settle(0.01, 1.0, 1.0)
    feed = [(0.0, 0.0, 0.0, False), (0.5, 0.005, 0.5, False), (0.9, 0.02, 0.0, False),  # out: restart
            (1.0, 0.0, 0.0, False), (1.5, -0.01, -1.0, False), (1.95, 0.0, 0.0, False), (2.0, 0.0, 0.0, True)]
    for t, ez, ey, expect in feed:
        assert s.feed(t, ez, ey) is expect, t
    assert s.held_s(2.0) == 1.0
    assert Settle(None, 1.0, 0.0).feed(0.0, 5.0, 0.5) is True  # depth not checked
    assert Settle(0.01, None, 0.0).feed(0.0, math.nan, 0.0) is False  # a NaN is not settled


def test_recordings_csv_download_and_replay(st, folder, tmp_path):
    st.arm()
    t0 = st.latest().t
    st.wait_until(lambda x: x.t > t0 + 1.0, timeout=30)
    dive = finish_dive(st, folder)
    rid = dive["id"]
    p = st.download(rid, tmp_path / "d.mcap")
    assert p.read_bytes() == (folder / f"{rid}.mcap").read_bytes()
    rows = st.recording_rows(rid)
    tel = [m for _, _, m in dive["messages"]["/telemetry"]]
    assert len(rows) == len(tel) and rows[0]["seq"] == tel[0]["seq"] and rows[-1]["depth_m"] == tel[-1]["depth_m"]
    assert st.recording_csv(rid).splitlines()[0].startswith("t [s],wall_time [s],seq,depth_m [m]")
    st.download(rid, tmp_path / "d.csv", kind="csv")
    assert (tmp_path / "d.csv").read_text() == st.recording_csv(rid)
    st.start_replay(rid)
    try:
        assert st.replay()["mode"] == "replay"
        state = st.replay_control("step", n=3)
        assert state["replay"]["seq"] == tel[3]["seq"]
        with pytest.raises(StationError) as info:
            st.arm()
        assert info.value.status == 409
    finally:
        st.stop_replay()
    assert st.replay()["mode"] == "live"
    with pytest.raises(StationError) as info:
        st.download("dive-20000101-000000", tmp_path / "x.mcap")
    assert info.value.status == 404


def test_identification_model_and_guided_tuning_from_a_script(st):
    assert st.model()["origin"] == "vehicle file"
    with pytest.raises(StationError) as info:  # the manoeuvre flies closed loop
        st.start_identification(["yaw"], duration_s=20)
    assert info.value.status == 409 and "arm first" in str(info.value.detail)
    st.arm()
    with pytest.raises(Refused) as info:
        st.start_identification(["heave"], depth_m=0.3, depth_amplitude_m=0.2)  # too close to the surface
    assert info.value.field == "depth_m" and info.value.value == 0.3
    with pytest.raises(Refused) as info:
        st.start_identification(["yaw"], duration_s=5)
    assert info.value.field == "duration_s" and "[20, 7200] s" in info.value.message
    plan = st.start_identification(["yaw"], duration_s=20, seed=4)["plan"]
    assert plan["axes"] == ["yaw"] and plan["duration_s"] == 20.0
    assert st.trajectory()["active"] is True and st.modes().auto_heading is True
    st.cancel_trajectory()
    with pytest.raises(Refused) as info:
        st.start_guided("yaw", observe_s=500)
    assert info.value.field == "observe_s" and info.value.value == 500.0
    s = st.start_guided("yaw", setpoint=0.0, observe_s=5)
    assert s["axis"] == "yaw" and s["config"]["observe_s"] == 5.0 and s["state"] in ("settling", "ready")
    assert st.guided()["proposal"]["field"] == "b_p"
    assert st.guided_action("abort")["state"] == "aborted"
    with pytest.raises(StationError) as info:
        st.guided_action("accept")
    assert info.value.status == 409 and "aborted" in str(info.value.detail)
