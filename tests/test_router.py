"""The MAVLink router (a stand-in for BlueOS's mavlink-router) alone, then on the rigs.

What an endpoint did *not* get is checked behind a marker: after the message under test, the
same sender sends a broadcast STATUSTEXT; the router handles one socket's datagrams in order and
sends to each endpoint in order, so once the marker has arrived anything routed before it has.
"""

import json
import socket
import subprocess
import sys

import pytest

from gcs.devices.ardusub.router import Router
from gcs.link.mavlink.conventions import mav
from gcs.offline.bench.launch import ROOT
from tests.test_serial_link import wait


class Peer:
    """A MAVLink system on a plain UDP socket, sending to one router endpoint."""

    def __init__(self, port: int, system: int, component: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(5.0)
        self.to = ("127.0.0.1", port)
        self.mav = mav.MAVLink(None, srcSystem=system, srcComponent=component)
        self.parser = mav.MAVLink(None)
        self.parser.robust_parsing = True
        self.markers = 0

    def send(self, msg) -> bytes:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self.sock.sendto(buf, self.to)
        return buf

    def heartbeat(self, kind=mav.MAV_TYPE_GCS):
        return self.send(mav.MAVLink_heartbeat_message(kind, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))

    def marker(self) -> str:
        self.markers += 1
        text = f"marker {self.mav.srcSystem}/{self.mav.srcComponent} {self.markers}"
        self.send(mav.MAVLink_statustext_message(mav.MAV_SEVERITY_INFO, text.encode()))
        return text

    def until(self, *texts: str) -> list:
        """The messages received up to the STATUSTEXT markers ``texts`` (all of them), markers
        left out; every message sent before those markers has been received by then."""
        got, waiting = [], set(texts)
        while waiting:
            data = self.sock.recv(65536)
            for m in self.parser.parse_buffer(data) or ():
                if m.get_type() == "STATUSTEXT" and m.text.startswith("marker "):
                    waiting.discard(m.text)
                else:
                    got.append(m)
        return got

    def close(self):
        self.sock.close()


@pytest.fixture
def three():
    """A router with three udpin endpoints: A the vehicle (1/1), B a station (255/190), C a
    second ground station on its own system (200/240), so that a target tells B and C apart."""
    r = Router(["udpin:127.0.0.1:0"] * 3).start()
    a, b, c = Peer(r.ports[0], 1, 1), Peer(r.ports[1], 255, 190), Peer(r.ports[2], 200, 240)
    try:
        yield r, a, b, c
    finally:
        for p in (a, b, c):
            p.close()
        r.stop()


def introduce(r, a, b, c):
    """Each peer sends a HEARTBEAT (the router learns where each is), then a marker; each has
    drained what it was sent before the test goes on."""
    for p in (a, b, c):
        p.heartbeat(mav.MAV_TYPE_SUBMARINE if p is a else mav.MAV_TYPE_GCS)
    wait(lambda: all(e["systems"] for e in r.counts()), what="the router has seen all three")
    marks = {p: p.marker() for p in (a, b, c)}
    for p in (a, b, c):
        p.until(*(mk for q, mk in marks.items() if q is not p))


def test_a_heartbeat_reaches_the_other_endpoints_and_never_its_sender(three):
    r, a, b, c = three
    c.heartbeat()  # nobody else has sent yet: the router has nowhere to answer them
    c.marker()
    # the router reads each socket in order but the sockets in any order: B must not be read
    # before it knows where C is
    wait(lambda: r.counts()[2]["received"] == 2, what="the router has read C's two messages")
    b.heartbeat()
    assert [(m.get_type(), m.get_srcSystem()) for m in c.until(b.marker())] == [("HEARTBEAT", 255)]
    hb = a.heartbeat(mav.MAV_TYPE_SUBMARINE)
    ma = a.marker()
    for p in (b, c):
        (got,) = p.until(ma)
        assert got.get_type() == "HEARTBEAT" and got.get_srcSystem() == 1 and got.type == mav.MAV_TYPE_SUBMARINE
        assert bytes(got.get_msgbuf()) == hb, "the sender's own bytes, not re-encoded"
    # A's own HEARTBEAT did not come back to it; it gets B's next marker and nothing before it
    mb = b.marker()
    assert a.until(mb) == [] and c.until(mb) == []
    ea, eb, ec = r.counts()
    assert (ea["received"], eb["received"], ec["received"]) == (2, 3, 2)
    assert ea["received_by_type"] == {"HEARTBEAT": 1, "STATUSTEXT": 1}
    # A: B's second marker; B: A's HEARTBEAT and marker; C: B's HEARTBEAT and two markers, A's two
    assert (ea["sent"], eb["sent"], ec["sent"]) == (1, 2, 5)
    assert ea["systems"] == ["1/1"] and eb["systems"] == ["255/190"] and ec["systems"] == ["200/240"]
    assert r.unroutable == 0


def test_a_command_targeted_at_system_1_goes_only_where_system_1_was_seen(three):
    r, a, b, c = three
    introduce(r, a, b, c)
    cmd = mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    buf = c.send(cmd)
    mk = c.marker()
    (got,) = a.until(mk)
    assert got.get_type() == "COMMAND_LONG" and bytes(got.get_msgbuf()) == buf
    assert b.until(mk) == [], "the other ground station does not get a command for the vehicle"
    # and the vehicle's answer, targeted at C's system, goes to C alone
    a.send(mav.MAVLink_command_ack_message(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, target_system=200,
                                           target_component=240))
    mk = a.marker()
    assert [m.get_type() for m in c.until(mk)] == ["COMMAND_ACK"]
    assert b.until(mk) == []
    # targeted at a component the system was not seen from: nowhere
    c.send(mav.MAVLink_command_long_message(1, 42, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    # targeted at a system nobody is: nowhere, counted
    c.send(mav.MAVLink_command_long_message(7, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    mk = c.marker()
    assert a.until(mk) == [] and b.until(mk) == []
    assert r.unroutable == 2
    ea, eb, ec = r.counts()
    assert ea["sent_by_type"].get("COMMAND_LONG") == 1 and "COMMAND_LONG" not in eb["sent_by_type"]
    assert ec["received_by_type"]["COMMAND_LONG"] == 3


def test_manual_control_is_routed_by_its_target_field(three):
    r, a, b, c = three
    introduce(r, a, b, c)
    for _ in range(5):
        b.send(mav.MAVLink_manual_control_message(1, 0, 0, 500, 0, 0))
    c.send(mav.MAVLink_manual_control_message(1, 0, 0, 500, 0, 0))
    mb, mc = b.marker(), c.marker()
    got_a = a.until(mb, mc)
    assert sorted((m.get_type(), m.get_srcSystem(), m.target) for m in got_a) == \
        [("MANUAL_CONTROL", 200, 1)] + [("MANUAL_CONTROL", 255, 1)] * 5
    assert c.until(mb) == [], "C does not see B's MANUAL_CONTROL to the vehicle"
    assert b.until(mc) == []
    b.send(mav.MAVLink_manual_control_message(9, 0, 0, 500, 0, 0))  # no system 9 anywhere
    b.send(mav.MAVLink_manual_control_message(0, 0, 0, 500, 0, 0))  # target 0: broadcast
    mb = b.marker()
    assert [m.target for m in a.until(mb)] == [0] and [m.target for m in c.until(mb)] == [0]
    assert r.unroutable == 1
    ea, eb, ec = r.counts()
    assert ea["sent_by_type"]["MANUAL_CONTROL"] == 7 and ec["sent_by_type"]["MANUAL_CONTROL"] == 1
    assert eb["received_by_type"]["MANUAL_CONTROL"] == 7 and ec["received_by_type"]["MANUAL_CONTROL"] == 1
    assert "MANUAL_CONTROL" not in eb["sent_by_type"]
    # in = out: every message in went to the endpoints the rule allowed, none twice
    assert sum(e["sent"] for e in (ea, eb, ec)) <= 2 * sum(e["received"] for e in (ea, eb, ec))


def test_udpout_endpoint_and_the_command_line():
    """The CLI prints its bound addresses and forwards to a udpout peer; SIGTERM ends it."""
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(("127.0.0.1", 0))
    listener.settimeout(5.0)
    port = listener.getsockname()[1]
    p = subprocess.Popen([sys.executable, "-m", "gcs.devices.ardusub.router", "udpin:127.0.0.1:0",
                          f"udpout:127.0.0.1:{port}"], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        first, second = p.stdout.readline().strip(), p.stdout.readline().strip()
        assert first.startswith("udpin:127.0.0.1:") and second.startswith("udpout:127.0.0.1:")
        v = Peer(int(first.rsplit(":", 1)[1]), 1, 1)
        hb = v.heartbeat(mav.MAV_TYPE_SUBMARINE)
        data, addr = listener.recvfrom(65536)
        assert data == hb and addr[1] == int(second.rsplit(":", 1)[1])
        # the udpout peer answers to the router's port; a command for system 1 reaches the vehicle
        gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        listener.sendto(mav.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(gcs), addr)
        (m,) = v.parser.parse_buffer(v.sock.recv(65536))
        assert m.get_type() == "COMMAND_LONG" and m.get_srcSystem() == 255
        v.close()
    finally:
        p.terminate()
        out, _ = p.communicate(timeout=10)
        listener.close()
    assert p.returncode == 0
    summary = json.loads(out.splitlines()[-1])
    assert [(e["received"], e["sent"]) for e in summary["endpoints"]] == [(1, 1), (1, 1)]


# --- end to end: the rigs of tests/mavlink_rigs.py --------------------------------------------

def test_through_the_router_the_vehicle_gets_manual_control_from_the_station_and_cockpit():
    from tests.mavlink_rigs import RouterRig

    r = RouterRig(cockpit=True)
    try:
        lk = r.up()
        assert lk["system_id"] == 1 and lk["ok"]
        wait(lambda: r.cockpit.counts()["acks"].get(mav.MAV_CMD_SET_MESSAGE_INTERVAL) is not None,
             what="the Cockpit's SET_MESSAGE_INTERVAL answered")
        wait(lambda: r.cockpit.counts()["sent"].get("MANUAL_CONTROL", 0) >= 20,
             what="20 of the Cockpit's MANUAL_CONTROL")
        r.after(1.0)
    finally:
        summary = r.stop()
    assert r.stop_errors == []
    cockpit = r.cockpit.counts()
    routed = r.routed()
    to_vehicle = routed["vehicle"]["sent_by_source"]
    station_mc = to_vehicle["255/190"]["MANUAL_CONTROL"]
    cockpit_mc = to_vehicle["255/240"]["MANUAL_CONTROL"]
    assert station_mc >= 50 and cockpit_mc >= 20, (station_mc, cockpit_mc)
    assert cockpit_mc == cockpit["sent"]["MANUAL_CONTROL"] == routed["cockpit"]["received_by_type"]["MANUAL_CONTROL"]
    assert station_mc == routed["station"]["received_by_type"]["MANUAL_CONTROL"]
    assert to_vehicle["255/240"]["COMMAND_LONG"] == 2 and cockpit["acks"][mav.MAV_CMD_SET_MESSAGE_INTERVAL] == 0
    # targeted at system 1: neither ground station sees the other's MANUAL_CONTROL
    assert "MANUAL_CONTROL" not in routed["station"]["sent_by_type"]
    assert "MANUAL_CONTROL" not in routed["cockpit"]["sent_by_type"]
    assert routed["vehicle"]["systems"] == ["1/1"] and routed["station"]["systems"] == ["255/190"]
    assert routed["cockpit"]["systems"] == ["255/240"] and r.router.unroutable == 0
    # the vehicle's summary counts MANUAL_CONTROL by type, not by sender (its format is being
    # reworked): what it received is what the router delivered from the two senders, exactly
    assert summary["received"]["MANUAL_CONTROL"] == station_mc + cockpit_mc


def test_through_mavproxy_with_its_defaults_the_station_connects():
    from tests.mavlink_rigs import MavproxyRig

    def mavproxy_files():  # what MAVProxy writes in its working directory by default
        return {p.name for p in ROOT.iterdir() if p.name.startswith("mav.") or p.suffix in (".tlog", ".parm")}

    before = mavproxy_files()
    r = MavproxyRig()
    try:
        lk = r.up()
        out = r.wait_mavproxy("Detected vehicle 1:1")
        assert lk["ok"] and lk["system_id"] == 1 and lk["params"]["state"] == "done"
        assert set(lk["streams"]["acks"].values()) == {"MAV_RESULT_ACCEPTED"}
        assert "--streamrate" not in " ".join(r.mavproxy.args), "MAVProxy's default stream rate (4)"
        assert (r.tmp / "mav.tlog").exists(), "its telemetry log is in its own directory"
        assert "Waiting for heartbeat" in out
        r.after(1.0)
        assert r.link()["ok"]
    finally:
        summary = r.stop()
    assert r.stop_errors == [] and r.mavproxy.returncode is not None
    # the station's MANUAL_CONTROL and its parameter reads by name went through
    assert summary["received"]["MANUAL_CONTROL"] > 0 and summary["received"]["PARAM_REQUEST_READ"] >= 1
    assert mavproxy_files() == before, "MAVProxy wrote nothing in the repository"
    assert not r.tmp.exists()
