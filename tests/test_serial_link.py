"""The serial link over real pseudo-terminals, against a real `gcs device --pty` process.

Rates are counted in vehicle time and sequence numbers, not timed on the wall clock. Loss and
reconnection are timed with the station's own events: their ``station_time`` is the station
process's monotonic clock, which is the same system clock as this process's.
"""

import os
import random
import re
import select
import subprocess
import sys
import threading
import time
import tty

import numpy as np
import pytest

from gcs.bench.launch import StationProcess
from gcs.link import protocol as proto
from gcs.link.serial_link import LinkSpec, SerialLink, SerialLinkError, check_budget, parse_link_spec
from sim.errors import RangeError
from tests.device_process import ROOT, DeviceProcess

RHO_G = 1000.0 * 9.81


def wait(pred, timeout=5.0, poll=0.005, what="condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(poll)
    raise AssertionError(f"{what} not met in {timeout} s")


def open_link(path) -> SerialLink:
    link = SerialLink(path, rho_g=RHO_G)
    link.open()
    return link


# --- parsing and refusals ------------------------------------------------------------------


def test_link_specs_parse_and_refusals_name_field_value_and_allowed():
    assert parse_link_spec("sim") == LinkSpec("sim")
    assert parse_link_spec("serial:/dev/ttyUSB0") == LinkSpec("serial", "/dev/ttyUSB0", 115_200)
    assert parse_link_spec("serial:/tmp/v?baud=921600") == LinkSpec("serial", "/tmp/v", 921_600)
    with pytest.raises(RangeError, match=r"link = 'bogus:x' is not a known link; allowed: sim, serial:PATH"):
        parse_link_spec("bogus:x")
    with pytest.raises(RangeError, match=r"baud = 1234 is not allowed; allowed: 9600, 19200"):
        parse_link_spec("serial:/dev/ttyUSB0?baud=1234")
    with pytest.raises(RangeError, match=r"baud = fast is not allowed"):
        parse_link_spec("serial:/dev/ttyUSB0?baud=fast")
    with pytest.raises(RangeError, match=r"link option 'parity' is not known; allowed: baud=N"):
        parse_link_spec("serial:/dev/ttyUSB0?parity=E")
    with pytest.raises(RangeError, match="names no port"):
        parse_link_spec("serial:")
    with pytest.raises(RangeError, match=r"baud = 9600 cannot carry 20 Hz telemetry \(152% of the line\); "
                                         r"allowed: 19200"):
        check_budget(9600, 20.0)


def test_opening_a_missing_port_fails_at_once_with_the_reason():
    with pytest.raises(SerialLinkError, match="cannot open serial port /nonexistent/tty: .*No such file"):
        open_link("/nonexistent/tty")


def run_gcs(*args, timeout=30):
    return subprocess.run([sys.executable, "-m", "gcs.cli", "run", "--no-view", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("link, message", [
    ("serial:/nonexistent", "gcs run: cannot open serial port /nonexistent: .*No such file or directory"),
    ("bogus:x", r"gcs run: link = 'bogus:x' is not a known link; allowed: sim, serial:PATH\[\?baud=N\]"),
])
def test_gcs_run_refuses_a_bad_link_clearly(link, message):
    r = run_gcs("--link", link)
    assert r.returncode == 2
    assert re.search(message, r.stderr), r.stderr


# --- the link against the device -----------------------------------------------------------


@pytest.fixture(scope="module")
def device():
    d = DeviceProcess()
    yield d
    d.stop()


def snapshot(link):
    """(frames received, vehicle time of the newest), read consistently."""
    while True:
        a = link.read()
        n = link.sensor_frames
        b = link.read()
        if a is b and a is not None:
            return n, a.t


def test_telemetry_flows_at_the_sensor_rate_and_commands_reach_the_vehicle(device):
    link = open_link(device.path)
    try:
        wait(lambda: link.ok and link.read() is not None, what="handshake")
        assert link.vehicle["name"] == "l2rov" and "THRUSTERS" in link.vehicle["capabilities"]
        n0, t0 = snapshot(link)
        w0 = time.monotonic()
        while time.monotonic() - w0 < 1.0:
            link.send(np.full(6, 0.05))  # the loop's part: a command per period
            time.sleep(0.05)
        n1, t1 = snapshot(link)
        w1 = time.monotonic()
        periods = (t1 - t0) / 0.05
        assert periods == pytest.approx(round(periods), abs=1e-6), "samples on the 20 Hz grid"
        assert n1 - n0 == round(periods), "one frame per 50 ms of vehicle time, none missing"
        assert link.sensor_frames_lost == 0 and link.decoder.frames_bad == 0
        assert 0.5 < (t1 - t0) / (w1 - w0) < 2.0, "the device runs in real time"
        h = link.health()
        assert h["handshake"] == "ok" and h["commands_sent"] >= 15
        assert "WATCHDOG_TRIPPED" not in h["vehicle_state"], "the commands are being applied"
        assert h["bytes_discarded"] == 0
        assert link.read().depth_m == pytest.approx(0.0, abs=0.02)
    finally:
        link.close()


class Relay:
    """Sits between the device's pty and a second pty that the station opens, splicing garbage
    into the vehicle-to-station stream: a byte flipped inside some SensorSample frames, and runs
    of random bytes between frames. It forwards whole frames only, and counts what it broke."""

    def __init__(self, device_path: str, flip_every: int = 3, garbage_every: int = 5):
        self.dev = os.open(device_path, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(self.dev)
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)  # held open, so the master never reads EIO
        self.path = os.ttyname(self._slave)
        self.flip_every, self.garbage_every = flip_every, garbage_every
        self.rng = random.Random(5)
        self.corrupt = True
        self.flipped_samples = self.garbage_runs = self.frames = 0
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        buf = b""
        samples = 0
        while not self._stop:
            r, _, _ = select.select([self.dev, self.master], [], [], 0.02)
            if self.master in r:
                os.write(self.dev, os.read(self.master, 4096))
            if self.dev not in r:
                continue
            buf += os.read(self.dev, 4096)
            *frames, buf = buf.split(b"\x00")
            out = bytearray()
            for f in frames:
                if not f:
                    continue
                self.frames += 1
                msg = proto.decode_frame(f)
                if self.corrupt and self.frames % self.garbage_every == 0:
                    out += bytes(self.rng.randrange(1, 256) for _ in range(self.rng.randrange(1, 40))) + b"\x00"
                    self.garbage_runs += 1
                if isinstance(msg, proto.SensorSample):
                    samples += 1
                    if self.corrupt and samples % self.flip_every == 0:
                        f = bytearray(f)
                        i = len(f) // 2
                        f[i] = f[i] ^ 0x55 or 0xAA
                        self.flipped_samples += 1
                out += bytes(f) + b"\x00"
            os.write(self.master, bytes(out))

    def close(self):
        self._stop = True
        self._thread.join()
        for fd in (self.dev, self.master, self._slave):
            os.close(fd)


def test_garbage_in_the_stream_costs_only_the_frames_it_hits(device):
    relay = Relay(device.path)
    link = open_link(relay.path)
    try:
        wait(lambda: link.ok, what="handshake")
        wait(lambda: relay.flipped_samples >= 8, timeout=10, what="eight damaged samples")
        relay.corrupt = False  # a clean stretch, so the last damaged sample shows as a seq gap
        n = link.sensor_frames
        wait(lambda: link.sensor_frames >= n + 3, what="clean frames")
        flipped, garbage = relay.flipped_samples, relay.garbage_runs
        h = link.health()
        assert h["frames_bad"] == flipped + garbage
        assert h["sensor_frames_lost"] == flipped
        assert h["frames_unknown_type"] == 0 and h["frames_rejected"] == 0
        assert h["frames_ok"] == relay.frames - flipped
        assert link.ok
    finally:
        link.close()
        relay.close()


def test_a_vehicle_of_another_protocol_version_is_not_flown():
    dev = DeviceProcess("--protocol-version", "2")
    link = open_link(dev.path)
    try:
        wait(lambda: link.handshake == "mismatch", what="version mismatch")
        for _ in range(5):
            link.send(np.full(6, 0.5))
            time.sleep(0.02)
        assert not link.ok and link.read() is None
        assert link.commands_sent == 0
        assert "speaks protocol version 2, this station speaks version 1" in link.problem
        assert link.health()["frames_rejected"] > 0
    finally:
        link.close()
        dev.stop()


# --- the station over serial, end to end ---------------------------------------------------


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    """A `gcs run --link serial:` station on a symlink that each test points at a new device."""
    path = str(tmp_path_factory.mktemp("serial") / "vehicle")
    dev = DeviceProcess("--initial-depth", "0.5", symlink=path)
    station = StationProcess("--link", f"serial:{path}", time_scale=1.0)
    rig = {"path": path, "device": dev, "station": station}
    yield rig
    station.stop()
    rig["device"].stop()


def status(rig):
    return rig["station"].client.get("/api/v1/status").json()


def events(rig, code):
    return [e for e in rig["station"].client.get("/api/v1/events").json() if e["code"] == code]


def new_device(rig, *args):
    rig["device"].stop()
    rig["device"] = DeviceProcess(*args, symlink=rig["path"])
    return rig["device"]


def test_station_flies_over_the_serial_link(rig):
    api = rig["station"].client
    wait(lambda: status(rig)["link"]["ok"], what="link up")
    s = status(rig)
    assert s["link"]["kind"] == "serial" and s["simulated"] is False and s["link"]["handshake"] == "ok"
    assert api.get("/api/v1/sim/disturbance").status_code == 409
    api.post("/api/v1/arm")
    api.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True})
    api.put("/api/v1/setpoint", json={"depth_m": 0.6})
    a = api.get("/api/v1/telemetry").json()
    time.sleep(0.5)
    b = api.get("/api/v1/telemetry").json()
    steps = (b["t"] - a["t"]) / 0.05
    assert steps >= 4 and steps == pytest.approx(round(steps), abs=1e-6)
    assert b["depth_ref_m"] == 0.6 and b["tau_heave_n"] != 0.0
    s = status(rig)
    assert s["link"]["frames_ok"] > 0 and s["link"]["sensor_frames_lost"] == 0
    assert "WATCHDOG_TRIPPED" not in s["link"]["vehicle_state"]
    assert [e["code"] for e in rig["station"].client.get("/api/v1/events").json()][:3] == [
        "serial_connected", "vehicle_hello", "link_up"]


def test_killing_the_device_is_reported_within_half_a_second(rig):
    wait(lambda: status(rig)["link"]["ok"], what="link up")
    n = len(events(rig, "link_lost"))
    killed = rig["device"].kill()
    wait(lambda: not status(rig)["link"]["ok"], timeout=0.5, what="link.ok false")
    lost = wait(lambda: events(rig, "link_lost")[n:], timeout=0.5, what="link_lost event")[0]
    s = status(rig)
    assert lost["station_time"] - killed < 0.5
    assert any(a["code"] == "link_lost" and a["severity"] == "critical" for a in s["alarms"])
    assert s["failsafe"]["suspended"] == {"auto_depth": True, "auto_heading": True}
    assert s["modes"] == {"auto_depth": True, "auto_heading": True}, "suspended, not forgotten"


def test_a_returning_port_reconnects_and_resumes_holding_the_present_depth(rig):
    dev = new_device(rig, "--initial-depth", "0.3")
    wait(lambda: status(rig)["link"]["ok"], timeout=5.0, what="reconnection")
    restored = events(rig, "link_restored")[-1]
    assert restored["station_time"] - dev.ready_at < 2.0  # backoff is capped at 1 s
    tel = rig["station"].client.get("/api/v1/telemetry").json()
    assert tel["auto_depth"] and tel["depth_ref_m"] == pytest.approx(0.3, abs=0.05)
    assert status(rig)["link"]["connects"] >= 2


def test_a_silent_vehicle_is_lost_after_three_periods(rig):
    new_device(rig, "--silent-after", "1.5")
    wait(lambda: status(rig)["link"]["ok"], timeout=5.0, what="reconnection")
    n = len(events(rig, "link_lost"))
    wait(lambda: len(events(rig, "link_lost")) > n, timeout=5.0, what="link lost")
    msg = events(rig, "link_lost")[-1]["message"]
    ms = int(re.search(r"no sensor frame for (\d+) ms", msg).group(1))
    assert 125 <= ms < 175, msg  # three 50 ms periods, on the tick that completes them
    assert status(rig)["link"]["connected"] is True, "the port is still open: only frames stopped"


def test_a_leak_on_the_vehicle_surfaces_it(rig):
    api = rig["station"].client
    new_device(rig, "--initial-depth", "0.8", "--leak-after", "1.0")
    wait(lambda: status(rig)["link"]["ok"], timeout=5.0, what="reconnection")
    api.post("/api/v1/arm")
    wait(lambda: events(rig, "surfacing"), timeout=5.0, what="surfacing")
    s = status(rig)
    assert any(a["code"] == "leak" and a["severity"] == "critical" for a in s["alarms"])
    assert s["failsafe"]["surfacing"] and "LEAK" in s["link"]["vehicle_state"]
    tel = api.get("/api/v1/telemetry").json()
    assert tel["tau_heave_n"] < 0.0 and not tel["auto_depth"]
    api.post("/api/v1/disarm")
