"""A frozen sensor is a failure: a depth or heading reading that repeats bit for bit while the
thrusters push raises the critical alarm ``sensor_frozen`` and disengages that axis's auto mode.

On a stepped clock through the real station (core, loop, failsafes) over the simulator with the
same fault injector as `gcs device`, then end to end: `gcs device --depth-freezes-after` on a
pseudo-terminal flown by `gcs run`.
"""

import math

import pytest

from gcs.devices.board import Faults
from gcs.offline.bench.launch import StationProcess
from tests.device_process import DeviceProcess
from tests.test_failsafe import DT, alarm, codes, make, tick
from tests.waiting import wait_until as wait

pytestmark = pytest.mark.station


def test_the_fault_repeats_the_first_reading_after_its_start(l2rov):
    st, clock, link = make(l2rov, Faults(depth_freezes_after_s=0.5, heading_freezes_after_s=0.5),
                           initial_depth_m=0.3)
    seen = []
    for _ in range(20):
        tick(st, clock)
        seen.append(link._last)
    frozen = [s for s in seen if s.t >= 0.5 - 1e-9]
    before = [s for s in seen if s.t < 0.5 - 1e-9]
    assert len({(s.depth_m, s.pressure_pa, s.yaw) for s in frozen}) == 1
    assert frozen[0].t == pytest.approx(0.5) and len(frozen) >= 9
    assert before and all(math.isfinite(s.depth_m) for s in before)


def test_a_frozen_depth_under_a_push_disengages_auto_depth_after_exactly_one_second(l2rov):
    st, clock, link = make(l2rov, Faults(depth_freezes_after_s=1.0), initial_depth_m=0.5)
    tick(st, clock)
    st.core.arm()
    st.core.set_modes(auto_depth=True, auto_heading=True)
    st.core.set_setpoint(depth_m=0.9)  # the loop pushes down from here on
    first = None
    while True:
        tick(st, clock)
        if link._last.t >= 1.0 - 1e-9:
            if first is None:
                first = link._last.depth_m
            else:  # the second identical reading while pushed: the clock starts at this tick
                start = clock.now()
                break
    assert link._last.depth_m == first
    while st.core.auto_depth:
        tick(st, clock)
        assert "sensor_frozen" not in st.alarms or not st.core.auto_depth
    assert clock.now() == pytest.approx(start + 1.0, abs=1e-9)
    a = alarm(st, "sensor_frozen")
    assert a.severity == "critical" and a.message.startswith("depth sensor frozen")
    assert "sensor_frozen" in codes(st)
    assert st.core.auto_heading, "the heading loop does not fly on the depth sensor"
    st.core.set_modes(auto_depth=True)  # re-engaging does not stick while it stays frozen
    tick(st, clock)
    assert not st.core.auto_depth


def test_a_steady_vehicle_on_target_is_not_called_frozen(l2rov):
    """Noise-free, the simulated vehicle settles until its depth repeats exactly; holding it
    takes only the net buoyancy, so nothing pushes and nothing is frozen."""
    st, clock, _ = make(l2rov, initial_depth_m=0.5)
    tick(st, clock)
    st.core.arm()
    st.core.set_modes(auto_depth=True, auto_heading=True)
    tick(st, clock, 400)
    assert st.core.auto_depth and st.core.auto_heading
    assert "sensor_frozen" not in st.alarms and "sensor_frozen" not in codes(st)


def test_a_frozen_heading_under_a_push_disengages_auto_heading(l2rov):
    st, clock, _ = make(l2rov, Faults(heading_freezes_after_s=1.0), initial_depth_m=0.5)
    tick(st, clock)
    st.core.arm()
    st.core.set_modes(auto_depth=True, auto_heading=True)
    st.core.set_setpoint(yaw_deg=90.0)
    tick(st, clock, int(2.5 / DT))
    assert not st.core.auto_heading and st.core.auto_depth
    assert alarm(st, "sensor_frozen").message.startswith("heading sensor frozen")



def test_gcs_device_freezes_the_depth_and_the_station_disengages_auto_depth(tmp_path):
    path = str(tmp_path / "vehicle")
    dev = DeviceProcess("--initial-depth", "0.5", "--depth-freezes-after", "3.0", symlink=path)
    station = StationProcess("--link", f"serial:{path}", time_scale=1.0)
    try:
        api = station.client
        wait(lambda: api.get("/api/v1/status").json()["link"]["ok"], "link up")
        api.post("/api/v1/arm")
        api.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True})
        api.put("/api/v1/setpoint", json={"depth_m": 1.0})
        st = wait(lambda: (s := api.get("/api/v1/status").json())["failsafe"]["frozen"]["depth"] and s,
                  "the depth reading called frozen")
        a = next(a for a in st["alarms"] if a["code"] == "sensor_frozen")
        assert a["severity"] == "critical" and "depth" in a["message"]
        assert st["modes"] == {"auto_depth": False, "auto_heading": True}
        ev = [e for e in api.get("/api/v1/events").json() if e["code"] == "sensor_frozen"]
        assert len(ev) == 1 and "auto-depth disengaged" in ev[0]["message"]
        api.post("/api/v1/disarm")
    finally:
        station.stop()
        dev.stop()
