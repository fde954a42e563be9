"""The serial link over real pseudo-terminals, against a real `gcs device --pty` process.

Rates are counted in vehicle time and sequence numbers, not timed on the wall clock. Loss and
reconnection are checked by what the station reports and in which order: their ``station_time``
is the station process's monotonic clock, which is the same system clock as this process's, so
an event can be placed after the moment a device was killed or started. How long detection and
reconnection take is a benchmark figure, not asserted here; the reconnection backoff schedule is
checked step by step with a recording wait in place of the reader's sleep.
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
import serial

from gcs.flight.process import FIFO_PRIORITY
from gcs.link import protocol as proto
from gcs.link.reconnect import IO_PRIORITY
from gcs.link.serial_link import LinkSpec, SerialLink, SerialLinkError, check_budget, parse_link_spec
from gcs.offline.bench.launch import StationProcess
from sim.errors import RangeError
from tests.device_process import ROOT, DeviceProcess

pytestmark = pytest.mark.station

RHO_G = 1000.0 * 9.81


def wait(pred, timeout=10.0, poll=0.005, what="condition"):
    """Poll until pred() is truthy and return it; not being met in ``timeout`` is a failure
    (the timeout is generous: it bounds a broken test, it does not measure anything)."""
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


class DeadPort:
    """A port that accepts writes and fails on the first read, as a pty whose device died."""

    in_waiting = 0

    def read(self, n):
        raise serial.SerialException("device reports readiness to read but returned no data")

    def write(self, data):
        return len(data)

    def close(self):
        pass


class RecordingWake(threading.Event):
    """Stands in for the reader's reconnection wait: records each delay asked for and returns
    at once, so the backoff schedule is read off step by step instead of being timed."""

    def __init__(self):
        super().__init__()
        self.waits: list[float] = []

    def wait(self, timeout=None):
        self.waits.append(timeout)
        return self.is_set()


def test_reconnection_backs_off_doubling_up_to_one_second_and_starts_over_after_a_success():
    link = SerialLink("fake-port", rho_g=RHO_G)
    wake = link._wake = RecordingWake()
    attempts = []
    stuck, done = threading.Event(), threading.Event()

    def open_port():
        attempts.append(len(wake.waits))
        n = len(attempts)
        if n in (1, 10):  # the first open, and the one that finally succeeds
            return DeadPort()
        if n == 11:  # the next reconnection, after the second loss: hold the reader here
            stuck.set()
            done.wait(30.0)
        raise serial.SerialException("could not open port: No such file or directory")

    link._open_port = open_port
    link.open()
    try:
        assert stuck.wait(30.0), f"the reader made {len(attempts)} attempts, not 11"
        waits = list(wake.waits)
    finally:
        done.set()
        link.close()
    # lost at once (DeadPort), then 8 failed attempts: doubling from 50 ms, capped at 1 s ...
    assert waits[:9] == pytest.approx([0.05, 0.1, 0.2, 0.4, 0.8, 1.0, 1.0, 1.0, 1.0])
    # ... the 10th attempt connects, the port dies again, and the backoff starts over
    assert waits[9:] == pytest.approx([0.05])
    assert attempts == list(range(11)), "one open attempt after each wait"
    assert link.connects == 2 and link.port_losses == 2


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
        n = n0
        for k in range(1, 21):  # the loop's part: a command per sensor period, for 20 periods
            n = wait(lambda n=n: link.sensor_frames > n and link.sensor_frames, what=f"sensor frame {k}")
            link.send(np.full(6, 0.05))
            wait(lambda k=k: link.commands_sent == k, what=f"command {k} written")
        n1, t1 = snapshot(link)
        periods = (t1 - t0) / 0.05
        assert periods == pytest.approx(round(periods), abs=1e-6), "samples on the 20 Hz grid"
        assert round(periods) >= 20
        assert n1 - n0 == round(periods), "one frame per 50 ms of vehicle time, none missing"
        assert link.sensor_frames_lost == 0 and link.decoder.frames_bad == 0
        h = link.health()
        assert h["handshake"] == "ok" and h["commands_sent"] == 20, "each command written once"
        assert "WATCHDOG_TRIPPED" not in h["vehicle_state"], "the commands are being applied"
        assert h["bytes_discarded"] == 0
        assert link.read().depth_m == pytest.approx(0.0, abs=0.02)
    finally:
        link.close()


class Relay:
    """Sits between the device's pty and a second pty that the station opens, splicing garbage
    into the vehicle-to-station stream: a byte flipped inside some SensorSample frames, and runs
    of random bytes between frames. It forwards whole frames only, and counts what it broke.

    Vehicle-to-station bytes are forwarded only once the station has spoken (its Hello), since
    opening the port flushes what was waiting in it; :meth:`hold` stops that direction, so that
    the counts stand still while they are compared."""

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
        self._station_spoke = False
        self._hold = threading.Event()
        self._held = threading.Event()
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        buf = b""
        samples = 0
        while not self._stop:
            holding = self._hold.is_set()
            if holding:
                self._held.set()  # the previous pass's bytes are all written
            r, _, _ = select.select([self.master] if holding else [self.dev, self.master], [], [], 0.02)
            if self.master in r:
                os.write(self.dev, os.read(self.master, 4096))
                self._station_spoke = True
            if self.dev not in r:
                continue
            buf += os.read(self.dev, 4096)
            *frames, buf = buf.split(b"\x00")
            if not self._station_spoke:
                continue  # the station's port is not open yet: these would be flushed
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

    def hold(self):
        """Stop forwarding vehicle-to-station bytes; returns once the last batch is written."""
        self._hold.set()
        assert self._held.wait(10.0), "the relay did not stop"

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
        relay.hold()
        flipped, garbage, frames = relay.flipped_samples, relay.garbage_runs, relay.frames

        def decoded():
            h = link.health()
            return h["frames_ok"] + h["frames_bad"] + h["frames_unknown_type"] + h["frames_rejected"]

        # every frame and garbage run the relay sent has reached the decoder (a count reached,
        # then compared: the link's counters are not read while frames are still in flight).
        # The last damaged sample was followed by clean ones above, so its seq gap is counted.
        wait(lambda: decoded() >= frames + garbage, what=f"{frames + garbage} frames decoded")
        h = link.health()
        assert decoded() == frames + garbage
        assert h["frames_bad"] == flipped + garbage
        assert h["sensor_frames_lost"] == flipped
        assert h["frames_unknown_type"] == 0 and h["frames_rejected"] == 0
        assert h["frames_ok"] == frames - flipped
        assert link.ok
    finally:
        link.close()
        relay.close()


def test_a_vehicle_of_another_protocol_version_is_not_flown():
    dev = DeviceProcess("--protocol-version", "2")
    link = open_link(dev.path)
    try:
        wait(lambda: link.handshake == "mismatch", what="version mismatch")
        for k in range(5):
            link.send(np.full(6, 0.5))
            # the writer has taken this command off (and dropped it) before the next is queued
            wait(lambda: link._cmd is None, what=f"command {k + 1} taken by the writer")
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
    b = rig["station"].wait_for(lambda tel: tel["t"] >= a["t"] + 4 * 0.05 - 1e-6)  # four more periods
    steps = (b["t"] - a["t"]) / 0.05
    assert steps == pytest.approx(round(steps), abs=1e-6), "vehicle time on the 20 Hz grid"
    assert b["depth_ref_m"] == 0.6 and b["tau_heave_n"] != 0.0
    s = status(rig)
    assert s["link"]["frames_ok"] > 0 and s["link"]["sensor_frames_lost"] == 0
    assert "WATCHDOG_TRIPPED" not in s["link"]["vehicle_state"]
    assert [e["code"] for e in rig["station"].client.get("/api/v1/events").json()][:3] == [
        "serial_connected", "vehicle_hello", "link_up"]


def test_the_ports_reader_and_writer_run_in_the_real_time_class_as_the_loop(rig):
    """The control process's threads over serial are the loop, the watchdog, the port's reader
    and its writer, all in SCHED_FIFO where the OS grants it (as root): the reader and writer at
    one above the loop. Started in the ordinary class, the reader waited behind the load while
    the loop judged the vehicle silent, and a dead device was reported as a frame timeout."""
    wait(lambda: status(rig)["link"]["ok"], what="link up")
    cp = status(rig)["control_process"]
    tids = sorted(int(t) for t in os.listdir(f"/proc/{cp['pid']}/task"))
    assert len(tids) == 4, tids
    if cp["scheduler"] != "SCHED_FIFO":
        pytest.skip(f"the OS granted no real-time class here: {cp.get('why')}")
    policies = {t: os.sched_getscheduler(t) for t in tids}
    assert set(policies.values()) == {os.SCHED_FIFO}, policies
    priorities = sorted(os.sched_getparam(t).sched_priority for t in tids)
    assert priorities == [FIFO_PRIORITY, FIFO_PRIORITY, IO_PRIORITY, IO_PRIORITY] and IO_PRIORITY == FIFO_PRIORITY + 1


def test_killing_the_device_is_reported_as_the_port_going_away(rig):
    """The port failing is what reports a dead device, at once, before any frame timeout could
    (how soon after the kill is a benchmark figure, not asserted here)."""
    wait(lambda: status(rig)["link"]["ok"], what="link up")
    n = len(events(rig, "link_lost"))
    killed = rig["device"].kill()
    wait(lambda: not status(rig)["link"]["ok"], what="link.ok false")
    lost = wait(lambda: events(rig, "link_lost")[n:], what="link_lost event")[0]
    assert lost["station_time"] >= killed
    assert re.search(r"vehicle link lost: serial port \S+ lost: the device went away", lost["message"]), lost
    wait(lambda: [e for e in events(rig, "serial_lost") if e["station_time"] >= killed], what="serial_lost event")
    s = status(rig)
    assert any(a["code"] == "link_lost" and a["severity"] == "critical" for a in s["alarms"])
    assert s["failsafe"]["suspended"] == {"auto_depth": True, "auto_heading": True}
    assert s["modes"] == {"auto_depth": True, "auto_heading": True}, "suspended, not forgotten"


def test_a_returning_port_with_a_rebooted_board_does_not_resume_the_auto_modes(rig):
    """A new device is a freshly booted board (its clock starts again): the station says so and
    switches the auto modes off rather than hand it the old set-points; the pilot engages them
    again, holding the present depth."""
    n = len(events(rig, "link_restored"))
    connects = status(rig)["link"]["connects"]
    dev = new_device(rig, "--initial-depth", "0.3")
    wait(lambda: status(rig)["link"]["ok"], what="reconnection")
    (restored,) = events(rig, "link_restored")[n:]
    assert restored["station_time"] >= dev.ready_at, "restored by this device, not an earlier one"
    (restarted,) = [e for e in events(rig, "vehicle_restarted") if e["station_time"] >= dev.ready_at]
    assert "its clock restarted" in restarted["message"] and restarted["severity"] == "critical"
    assert "resumed" not in restored["message"]
    s = status(rig)
    assert s["modes"] == {"auto_depth": False, "auto_heading": False} and s["failsafe"]["suspended"] == {}
    assert status(rig)["link"]["connects"] == connects + 1, "one reconnection"
    api = rig["station"].client
    api.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True})
    tel = api.get("/api/v1/telemetry").json()
    tel = rig["station"].wait_for(lambda x: x["t"] > tel["t"])
    # held where the vehicle is (it rose on its buoyancy while nothing held it)
    assert tel["auto_depth"] and tel["depth_ref_m"] == pytest.approx(tel["depth_m"], abs=0.05)


def test_a_silent_vehicle_is_lost_after_three_periods(rig):
    new_device(rig, "--silent-after", "1.5")
    wait(lambda: status(rig)["link"]["ok"], what="reconnection")
    n = len(events(rig, "link_lost"))
    wait(lambda: len(events(rig, "link_lost")) > n, what="link lost")
    msg = events(rig, "link_lost")[-1]["message"]
    # lost by the frame timeout (the port did not fail), and not before three 50 ms periods,
    # less the half-period allowed for tick jitter; that it is the very tick completing them
    # is checked on a stepped clock in test_failsafe.py
    ms = int(re.search(r"no sensor frame for (\d+) ms", msg).group(1))
    assert ms >= 125, msg
    assert status(rig)["link"]["connected"] is True, "the port is still open: only frames stopped"


def test_a_leak_on_the_vehicle_surfaces_it(rig):
    api = rig["station"].client
    new_device(rig, "--initial-depth", "0.8", "--leak-after", "1.0")
    wait(lambda: status(rig)["link"]["ok"], what="reconnection")
    api.post("/api/v1/arm")
    wait(lambda: events(rig, "surfacing"), what="surfacing")
    s = status(rig)
    assert any(a["code"] == "leak" and a["severity"] == "critical" for a in s["alarms"])
    assert s["failsafe"]["surfacing"] and "LEAK" in s["link"]["vehicle_state"]
    tel = api.get("/api/v1/telemetry").json()
    assert tel["tau_heave_n"] < 0.0 and not tel["auto_depth"]
    api.post("/api/v1/disarm")
