"""The station flying the virtual ArduSub over real MAVLink on loopback, TCP and UDP.

`gcs run --link mavlink:...` and `gcs device --mavlink ...` run as the processes a user starts;
the tests talk to the station over its REST API and read what the vehicle received from its
summary when it stops. Every wait is for a condition (vehicle time advancing, an event), never
a wall-clock window; the depth and heading held through MANUAL_CONTROL are compared with what
the same vehicle file, noise and gains give on the simulator link.
"""

import re
import subprocess
import sys
import time

import numpy as np
import pytest

from gcs.control.gains import PAPER_CASE2
from gcs.devices.ardusub.process import ArduSubProcess
from gcs.flight.core import StationCore
from gcs.link.mavlink.conventions import mav
from gcs.offline.bench.launch import ROOT, StationProcess, free_port
from sim.simulator import Simulator
from sim.vehicle import load_vehicle
from tests.mavlink_rigs import StationView
from tests.test_serial_link import wait

pytestmark = pytest.mark.station

RATE = 50.0
PERIOD = 1.0 / RATE
TRANSPORTS = ["tcp", "udp"]


class Rig(StationView):
    """A virtual ArduSub and a station flying it over ``transport``."""

    def __init__(self, transport, *device_args):
        if transport == "tcp":
            self.device = ArduSubProcess("tcp:127.0.0.1:0", *device_args)
            url = f"mavlink:tcp:127.0.0.1:{self.device.port}"
        elif transport == "serial":  # a pseudo-terminal, as a USB serial autopilot
            self.device = ArduSubProcess("pty", *device_args)
            url = f"mavlink:serial:{self.device.path}?baud=115200"
        else:  # the vehicle sends to the station, as BlueOS does
            port = free_port()
            self.device = ArduSubProcess(f"udpout:127.0.0.1:{port}", *device_args)
            url = f"mavlink:udpin:127.0.0.1:{port}"
        self.url = url
        # a generous start-up bound: it only bounds a broken test (two processes start per rig)
        self.station = StationProcess("--vehicle", "bluerov2", "--link", url, "--rate", f"{RATE:g}",
                                      "--battery-min", "14", timeout=120.0)

    def stop(self):
        self.station.stop()
        return self.device.stop()


@pytest.fixture(scope="module", params=TRANSPORTS)
def rig(request):
    r = Rig(request.param)
    r.transport = request.param
    yield r
    r.stop()


def test_connects_reads_the_vehicle_and_sets_its_streams(rig):
    rig.up()
    lk = rig.link()
    assert lk["kind"] == "mavlink" and lk["system_id"] == 1
    assert lk["autopilot"] == "MAV_AUTOPILOT_ARDUPILOTMEGA"
    assert (lk["firmware"], lk["frame"], lk["mode"]) == ("4.1.2-official", "Vectored", "MANUAL")
    # the watched parameters, read by name, of the vehicle's whole table
    assert lk["params"]["count"] == 880 and lk["params"]["FS_PILOT_INPUT"] == 2.0
    assert lk["params"]["JS_GAIN_DEFAULT"] == 0.5 and lk["authority"]["pilot_gain"] == 0.5
    assert lk["streams"] == {"method": "SET_MESSAGE_INTERVAL", "acks": dict.fromkeys(
        ["ATTITUDE", "SCALED_PRESSURE2", "SYS_STATUS", "VFR_HUD", "GLOBAL_POSITION_INT"], "MAV_RESULT_ACCEPTED")}
    assert lk["depth_source"] == "SCALED_PRESSURE2"
    assert lk["surface_pressure_pa"] == pytest.approx(101_325.0, abs=50.0)
    codes = [e["code"] for e in rig.events()]
    assert codes.index("vehicle_heartbeat") < codes.index("link_up")
    assert {"vehicle_params", "vehicle_text"} <= set(codes)
    assert "vehicle: ArduSub V4.1.2 (virtual)" in [e["message"] for e in rig.events("vehicle_text")]
    assert lk["parser"]["errors"] == 0 and lk["other_systems"] == {}


def test_attitude_arrives_at_the_control_rate_set_by_message_interval(rig):
    rig.up()
    a = rig.tel()
    b = rig.after(10 * PERIOD)
    steps = (b["t"] - a["t"]) / PERIOD
    assert steps == pytest.approx(round(steps), abs=1e-6), "vehicle time on the 50 Hz grid"
    lk0 = rig.link()
    rig.after(1.0)
    lk1 = rig.link()
    # exactly one ATTITUDE per period of vehicle time: none lost, none extra
    assert lk1["attitude_msgs"] - lk0["attitude_msgs"] == round((lk1["attitude_t"] - lk0["attitude_t"]) / PERIOD)
    assert lk1["attitude_t"] - lk0["attitude_t"] >= 1.0 - 1e-6


SEEDS = range(5)


def sim_errors(seed, seconds=(15.0, 25.0)):
    """|depth error| (m) and |yaw error| (deg) of every tick of the same flight on the simulator
    link, with the simulator's sensor noise drawn from ``seed``."""
    v = load_vehicle("bluerov2")
    sim = Simulator(v, seed=seed)
    core = StationCore(v, PAPER_CASE2)
    core.tick(sim.sense(), now=0.0)
    core.arm()
    core.set_modes(auto_depth=True, auto_heading=True)
    core.set_setpoint(depth_m=0.5, yaw_deg=30.0)
    ez, ey = [], []
    for i in range(int(seconds[1] * RATE)):
        s = sim.sense()
        cmd, tel = core.tick(s, now=s.t)
        sim.step(cmd, PERIOD)
        if i * PERIOD >= seconds[0]:
            ez.append(abs(tel.depth_err_m))
            ey.append(abs(tel.yaw_err_deg))
    return np.array(ez), np.array(ey)


def rms(x) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


@pytest.mark.slow
def test_arm_is_what_the_vehicle_answers_and_nlpd_plus_holds_depth_and_heading(rig):
    rig.full_authority()
    r = rig.api.post("/api/v1/arm")
    assert r.status_code == 200, r.text
    assert rig.status()["armed"] is True
    wait(lambda: rig.link()["vehicle_armed"], what="the vehicle's HEARTBEAT says armed")
    assert rig.api.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True}).status_code == 200
    assert rig.api.put("/api/v1/setpoint", json={"depth_m": 0.5, "yaw_deg": 30.0}).status_code == 200
    rig.after(15.0)
    ez, ey = [], []
    t_end = rig.tel()["t"] + 5.0
    while (s := rig.tel())["t"] < t_end:
        ez.append(abs(s["depth_err_m"]))
        ey.append(abs(s["yaw_err_deg"]))
        time.sleep(0.05)
    flights = [sim_errors(seed) for seed in SEEDS]
    zr, yr = max(rms(z) for z, _ in flights), max(rms(y) for _, y in flights)
    zm, ym = max(z.max() for z, _ in flights), max(y.max() for _, y in flights)
    # against the worst of five simulator flights over the same part of the same flight (the
    # peak of a noisy hold is a draw of its noise: 0.061 to 0.081 deg of yaw over five seeds).
    # Depth differs by MANUAL_CONTROL's integer scale (60 N / 500) and SCALED_PRESSURE2's float
    # hPa, which cost at most half as much again. Yaw also passes the firmware's stick-to-PWM
    # conversion (``transform_manual_control_to_rc_override``: (int16)(r * 0.4 * gain + 1500),
    # a truncation of a positive number): steps of 1 us, 400 each way, about 0.057 N m each at
    # full gain, and half a step less on average than asked. The factors below are measured,
    # not derived: on five MAVLink flights yaw peaked at 0.087 to 0.114 deg, with an RMS of 0.043
    # to 0.052 (the simulator's 0.021 to 0.022)
    assert rms(ez) <= 1.5 * zr and max(ez) <= 1.5 * zm, (rms(ez), zr, max(ez), zm)
    assert rms(ey) <= 3.0 * yr and max(ey) <= 2.0 * ym, (rms(ey), yr, max(ey), ym)
    lk = rig.link()
    # a failure says where the time went: the vehicle's own late wake-ups, and the longest wait
    # between two ATTITUDEs at the station's reader
    assert not [e for e in rig.events("link_lost")], ("held without a link loss", rig.events("link_lost"),
                                                      rig.device.late_wakeups(), lk["attitude_gap_max_ms"],
                                                      lk["attitude_gap_at_t"])


def test_the_vehicles_own_depth_hold_is_a_separate_choice(rig):
    rig.full_authority()
    r = rig.api.put("/api/v1/vehicle/mode", json={"mode": "ALT_HOLD"})
    assert r.status_code == 200, r.text
    assert r.json()["modes"]["auto_depth"] is False, "the station's auto-depth is handed over, not doubled"
    wait(lambda: rig.link()["mode"] == "ALT_HOLD", what="the vehicle reports ALT_HOLD")
    r = rig.api.put("/api/v1/modes", json={"auto_depth": True})
    assert r.status_code == 409 and "the vehicle is in ALT_HOLD" in r.json()["detail"]
    assert rig.api.put("/api/v1/vehicle/mode", json={"mode": "AUTO"}).status_code == 422
    assert rig.api.put("/api/v1/vehicle/mode", json={"mode": "MANUAL"}).status_code == 200
    wait(lambda: rig.link()["mode"] == "MANUAL", what="back in MANUAL")
    assert rig.api.put("/api/v1/modes", json={"auto_depth": True}).status_code == 200
    codes = [e["message"] for e in rig.events("vehicle_mode")]
    assert codes[-2:] == ["vehicle mode MANUAL -> ALT_HOLD", "vehicle mode ALT_HOLD -> MANUAL"]


def test_stopping_the_station_sends_neutral_and_disarm(rig):
    rig.up()
    if not rig.status()["armed"]:
        assert rig.api.post("/api/v1/arm").status_code == 200
    rig.api.put("/api/v1/modes", json={"auto_depth": False, "auto_heading": False})
    rig.station.stop()  # SIGTERM, as the init system sends it
    summary = rig.device.stop()
    t, arm, result = summary["arm_commands"][-1]
    assert (arm, result) == (False, mav.MAV_RESULT_ACCEPTED) and summary["armed"] is False
    assert summary["last_manual"] == [0, 0, 500, 0]
    assert summary["manual_after_last_disarm"] == [[0, 0, 500, 0]]


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_a_refused_arm_garbage_and_old_firmware(transport):
    r = Rig(transport, "--prearm-failure", "Leak detected", "--garbage-every", "0.5", "--no-message-interval")
    try:
        r.up()
        lk = r.link()
        assert lk["streams"]["method"] == "REQUEST_DATA_STREAM"
        assert lk["streams"]["acks"] == {"ATTITUDE": "MAV_RESULT_UNSUPPORTED"}
        a = r.tel()
        b = r.after(10 * PERIOD)
        steps = (b["t"] - a["t"]) / PERIOD
        assert steps == pytest.approx(round(steps), abs=1e-6), "50 Hz through REQUEST_DATA_STREAM too"
        resp = r.api.post("/api/v1/arm")
        assert resp.status_code == 409
        # the firmware's FAILED, and its PreArm text, which comes after the ACK
        assert resp.json()["detail"] == "the vehicle refused to arm: MAV_RESULT_FAILED: PreArm: Leak detected"
        assert r.status()["armed"] is False
        errors0 = r.link()["parser"]["errors"]
        lost0 = len(r.events("link_lost"))
        r.after(2.0)  # four garbage bursts
        lk = r.link()
        assert lk["parser"]["errors"] >= errors0 + 4
        assert lk["ok"] and len(r.events("link_lost")) == lost0, "garbage costs only itself"
        assert lk["system_id"] == 1 and lk["other_systems"] == {}
    finally:
        summary = r.stop()
    assert summary["garbage_sent"] > 0


@pytest.mark.slow
@pytest.mark.parametrize("transport", TRANSPORTS)
def test_a_silent_vehicle_is_lost_within_three_periods_then_by_its_heartbeat(transport):
    r = Rig(transport, "--silent-after", "6")
    try:
        r.up()
        wait(lambda: r.events("link_lost"), timeout=30, what="link lost")
        (lost,) = r.events("link_lost")
        ms = int(re.search(r"no sensor frame for (\d+) ms", lost["message"]).group(1))
        # the tick that completes three 20 ms periods, less the half period allowed for jitter
        assert ms >= 50, lost
        wait(lambda: any(a["code"] == "link_lost" and a["severity"] == "critical" for a in r.status()["alarms"]),
             what="the link_lost alarm, as on the serial link")
        problem = wait(lambda: re.fullmatch(r"no HEARTBEAT from system 1 for (\d+\.\d) s", r.link()["problem"] or ""),
                       timeout=30, what="heartbeat timeout")
        assert float(problem.group(1)) >= 3.0
        assert r.link()["ok"] is False
    finally:
        r.stop()


def test_another_system_on_the_link_is_ignored_and_reported():
    r = Rig("udp")
    port = int(r.url.rsplit(":", 1)[1])
    other = ArduSubProcess(f"udpout:127.0.0.1:{port}", "--sysid", "2")
    try:
        r.up()
        wait(lambda: r.link()["other_systems"].get("2", 0) > 10, what="system 2 seen")
        lk = r.link()
        assert lk["system_id"] == 1 and lk["ok"]
        (ev,) = r.events("mavlink_other_system")
        assert ev["message"].startswith("system id 2 on the link ignored") and ev["severity"] == "warning"
        a = r.tel()
        b = r.after(10 * PERIOD)
        assert (b["t"] - a["t"]) / PERIOD == pytest.approx(round((b["t"] - a["t"]) / PERIOD), abs=1e-6), \
            "still flying system 1's samples, not a mix of two clocks"
    finally:
        r.stop()
        summary = other.stop()
    assert summary["armed"] is False and summary["arm_commands"] == []


@pytest.mark.parametrize("link, field", [("mavlink:udp:1.2.3.4:14550", "link"),
                                         ("mavlink:tcp:127.0.0.1:99999", "link.port"),
                                         ("mavlink:serial:/dev/ttyACM0?baud=7", "baud")])
def test_gcs_run_refuses_a_bad_mavlink_url_with_exit_code_2(link, field):
    p = subprocess.run([sys.executable, "-m", "gcs.cli", "run", "--no-view", "--link", link], cwd=ROOT,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert re.match(rf"gcs run: {re.escape(field)} = .* allowed: ", p.stderr), p.stderr


def test_gcs_run_says_why_a_tcp_vehicle_cannot_be_reached():
    port = free_port()  # nothing listens there
    p = subprocess.run([sys.executable, "-m", "gcs.cli", "run", "--no-view", "--link",
                        f"mavlink:tcp:127.0.0.1:{port}"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert f"cannot open MAVLink connection tcp:127.0.0.1:{port}: " in p.stderr and "refused" in p.stderr



@pytest.mark.slow
@pytest.mark.browser
def test_the_dashboard_shows_the_ardusub_and_offers_its_depth_hold_as_a_labelled_choice(browser):
    from playwright.sync_api import expect

    r = Rig("udp")
    try:
        r.up()
        ctx = browser.new_context(viewport={"width": 1500, "height": 950})
        pg = ctx.new_page()
        errors = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.goto(r.station.page_url("/"))
        expect(pg.locator("#status-ws")).to_have_attribute("data-state", "open", timeout=15000)
        expect(pg.locator("#status-mavlink")).to_be_visible(timeout=10000)
        expect(pg.locator("#mavlink-facts")).to_have_text(
            "ArduSub 4.1.2-official · Vectored · MANUAL · vehicle disarmed", timeout=10000)
        labels = pg.locator("#mavlink-mode option").all_inner_texts()
        assert labels == ["MANUAL: the station flies (NLPD+ topside)", "ALT_HOLD: the vehicle's own depth hold",
                          "STABILIZE: the vehicle levels itself"]
        expect(pg.locator("#control-holder")).to_have_attribute("data-you-hold", "true", timeout=5000)
        # the firmware's default pilot gain in force, and the pilot's explicit way to full authority
        expect(pg.locator("#mavlink-gain")).to_have_text("50 %", timeout=10000)
        expect(pg.locator("#mavlink-holds")).to_have_text("depth station · heading station")
        pg.locator("#mavlink-authority").click()
        expect(pg.locator("#authority-dialog-text")).to_have_text(
            "Writes JS_GAIN_DEFAULT = 1 (the gain at the next boot), then presses button 11 (gain_inc) 2 times. "
            "The gain is now 50 %.")
        pg.locator("#authority-confirm").click()
        expect(pg.locator("#mavlink-gain")).to_have_text("100 %", timeout=10000)
        expect(pg.locator("#mavlink-authority")).to_be_hidden()
        pg.locator("#mavlink-mode").select_option("ALT_HOLD")
        wait(lambda: r.link()["mode"] == "ALT_HOLD", what="the vehicle in ALT_HOLD")
        expect(pg.locator("#mavlink-facts")).to_contain_text("· ALT_HOLD ·", timeout=10000)
        expect(pg.locator("#mavlink-holds")).to_have_text("depth vehicle · heading vehicle", timeout=10000)
        ctx.close()
        assert errors == []
    finally:
        r.stop()


def test_over_a_serial_port_too():
    """``mavlink:serial:`` through pymavlink's serial connection, on a pseudo-terminal."""
    r = Rig("serial")
    try:
        r.up()
        lk = r.link()
        assert (lk["system_id"], lk["frame"], lk["mode"]) == (1, "Vectored", "MANUAL")
        assert lk["url"].startswith("serial:/dev/pts/") and lk["url"].endswith("?baud=115200")
        a = r.tel()
        b = r.after(10 * PERIOD)
        steps = (b["t"] - a["t"]) / PERIOD
        assert steps == pytest.approx(round(steps), abs=1e-6)
        assert r.api.post("/api/v1/arm").status_code == 200
        wait(lambda: r.link()["vehicle_armed"], what="armed over serial")
    finally:
        summary = r.stop()
    assert summary["arm_commands"][-1][1:] == [False, mav.MAV_RESULT_ACCEPTED], "disarmed on stop"
