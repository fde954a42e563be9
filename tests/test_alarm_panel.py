"""Alarms stay until acknowledged: the alarm log on a stepped clock, then over the API of a real
`gcs run` flying `gcs device`, whose loss is a critical alarm that clears when it comes back."""


import pytest

from gcs.offline.bench.launch import StationProcess
from gcs.server.alarm_log import AlarmLog
from gcs.shared.alarms import Alarm
from tests.device_process import DeviceProcess
from tests.waiting import wait_until as wait

pytestmark = pytest.mark.station


class Clock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


def test_a_critical_alarm_stays_after_it_clears_until_acknowledged():
    clock = Clock()
    vehicle = {"t": 61.5}
    log = AlarmLog(clock, vehicle_time=lambda: vehicle["t"])
    stall = Alarm("loop_stall", "control loop stalled", "critical", 1000.0)
    sat = Alarm("thrusters_saturated", "thrusters at their limit", "warning", 1000.5)
    log.on_alarm(("raised", stall))
    log.on_alarm(("raised", sat))
    assert [r["code"] for r in log.panel()] == ["loop_stall", "thrusters_saturated"]
    clock.t = 1005.0
    vehicle["t"] = 66.5
    log.on_alarm(("cleared", stall))
    log.on_alarm(("cleared", sat))
    (row,) = log.panel()  # the warning left with its condition; the critical one stays
    assert row == {"code": "loop_stall", "severity": "critical", "message": "control loop stalled",
                   "since": 1000.0, "t": 61.5, "active": False, "acknowledged": False,
                   "cleared_at": 1005.0, "cleared_t": 66.5, "acknowledged_by": None, "needs_ack": True}
    assert log.acknowledge(None, "alice") == ["loop_stall"]
    assert log.panel() == []
    assert [(h["what"], h["code"]) for h in log.since(0)] == [
        ("raised", "loop_stall"), ("raised", "thrusters_saturated"), ("cleared", "loop_stall"),
        ("cleared", "thrusters_saturated"), ("acknowledged", "loop_stall")]
    assert [h["id"] for h in log.since(3)] == [4, 5]
    # each entry at the vehicle time the station had then, beside the wall clock
    assert [(h["t"], h["wall_time"]) for h in log.since(0)] == [
        (61.5, 1000.0), (61.5, 1000.0), (66.5, 1005.0), (66.5, 1005.0), (66.5, 1005.0)]


def test_an_acknowledged_active_alarm_stays_until_it_clears_and_a_new_raise_needs_a_new_ack():
    log = AlarmLog(Clock())
    leak = Alarm("leak", "water leak", "critical", 1.0)
    log.on_alarm(("raised", leak))
    log.acknowledge("leak", "bob")
    (row,) = log.panel()
    assert row["active"] and row["acknowledged"] and not row["needs_ack"] and row["acknowledged_by"] == "bob"
    log.on_alarm(("cleared", leak))
    assert log.panel() == []
    log.on_alarm(("raised", Alarm("leak", "water leak", "critical", 9.0)))
    assert log.panel()[0]["needs_ack"] is True and log.panel()[0]["since"] == 9.0


def test_unacknowledged_critical_alarms_come_first():
    log = AlarmLog(Clock())
    log.on_alarm(("raised", Alarm("battery_low", "battery", "warning", 3.0)))
    log.on_alarm(("raised", Alarm("link_lost", "link", "critical", 1.0)))
    log.on_alarm(("raised", Alarm("leak", "leak", "critical", 2.0)))
    log.acknowledge("link_lost", "x")
    assert [r["code"] for r in log.panel()] == ["leak", "link_lost", "battery_low"]



@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("alarms") / "vehicle")
    dev = DeviceProcess("--initial-depth", "0.3", symlink=path)
    station = StationProcess("--link", f"serial:{path}", time_scale=1.0)
    rig = {"path": path, "device": dev, "station": station}
    yield rig
    station.stop()
    rig["device"].stop()


def panel(api):
    return api.get("/api/v1/alarms").json()["panel"]


def test_a_lost_and_restored_link_stays_on_the_panel_until_a_pilot_acknowledges_it(rig):
    api = rig["station"].client
    wait(lambda: api.get("/api/v1/status").json()["link"]["ok"], "link up")
    api.post("/api/v1/alarms/ack", json={})  # the start-up "no link yet" warning is gone anyway
    rig["device"].kill()
    wait(lambda: any(r["code"] == "link_lost" and r["severity"] == "critical" for r in panel(api)), "link_lost")
    rig["device"] = DeviceProcess("--initial-depth", "0.3", symlink=rig["path"])
    wait(lambda: api.get("/api/v1/status").json()["link"]["ok"], "link back")
    st = api.get("/api/v1/status").json()
    assert not any(a["code"] == "link_lost" for a in st["alarms"]), "cleared: no longer active"
    (row,) = [r for r in st["alarm_panel"] if r["code"] == "link_lost"]
    assert row["active"] is False and row["needs_ack"] is True and row["cleared_at"] >= row["since"]
    # observers see it and cannot acknowledge it
    obs = {"Authorization": f"Bearer {rig['station'].observer_token}"}
    assert rig["station"].client.post("/api/v1/alarms/ack", json={"code": "link_lost"}, headers=obs).status_code == 403
    bad = api.post("/api/v1/alarms/ack", json={"code": "no_such_alarm"})
    assert bad.status_code == 422 and bad.json()["detail"][0]["field"] == "code"
    r = api.post("/api/v1/alarms/ack", json={"code": "link_lost"}).json()
    assert r["acknowledged"] == ["link_lost"] and all(p["code"] != "link_lost" for p in r["panel"])
    hist = api.get("/api/v1/alarms").json()["history"]
    assert [h["what"] for h in hist if h["code"] == "link_lost"][-3:] == ["raised", "cleared", "acknowledged"]
    assert any(e["code"] == "alarm_acknowledged" for e in api.get("/api/v1/events").json())
