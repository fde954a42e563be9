"""The serial link refuses the past and notices a reboot: a scripted board on a real pseudo-terminal.

The test plays the vehicle board byte for byte (protocol frames written to the pty's other end),
so every frame's sequence number and vehicle time is chosen here and what the link keeps can be
compared with what was sent.
"""

import os
import time
import tty

import pytest

from gcs.link import protocol as proto
from gcs.link.serial_link import REPLY_WINDOW_S, SerialLink
from tests.test_serial_link import RHO_G, wait


class Board:
    """The vehicle end of a pty: says Hello, sends the frames it is told to."""

    def __init__(self):
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        tty.setraw(self.master)
        self.path = os.ttyname(self._slave)

    def send(self, *msgs):
        os.write(self.master, b"".join(proto.encode_frame(m) for m in msgs))

    def hello(self):
        self.send(proto.Hello(role=proto.Role.VEHICLE, name="scripted", capabilities=proto.Capability.THRUSTERS))

    @staticmethod
    def sample(seq, t, depth=0.5):
        return proto.SensorSample(seq=seq, time_s=t, depth_m=depth)

    def close(self):
        os.close(self.master)
        os.close(self._slave)


@pytest.fixture()
def rig():
    board = Board()
    link = SerialLink(board.path, rho_g=RHO_G)
    link.open()
    board.hello()
    wait(lambda: link.ok, what="handshake")
    yield board, link
    link.close()
    board.close()


def notes(link, code):
    return [n for n in list(link.notes) if n[0] == code]


def test_replayed_and_reordered_frames_are_dropped_and_counted(rig):
    board, link = rig
    board.send(*(board.sample(k, 17.0 + 0.05 * k, depth=0.01 * k) for k in range(1, 11)))
    wait(lambda: link.sensor_frames == 10, what="ten frames")
    # an old stretch replayed (17.70 -> 2.60 s), a duplicate, then the present again
    board.send(*(board.sample(k, 2.6 + 0.05 * k) for k in range(1, 25)), board.sample(10, 17.5),
               board.sample(11, 17.55, depth=0.11))
    wait(lambda: link.sensor_frames == 11, what="the next real frame")
    h = link.health()
    assert h["sensor_frames_stale"] == 25 and h["sensor_frames_lost"] == 0
    assert link.read().depth_m == pytest.approx(0.11) and link.read().t == pytest.approx(17.55)
    (note,) = notes(link, "sensor_frames_stale")
    assert note[1] == "warning" and "seq 1 at t = 2.65 s is older than the last one (t = 17.50 s)" in note[2]
    # a frame newer in sequence but older in vehicle time is refused too
    board.send(board.sample(12, 3.0), board.sample(13, 17.65))
    wait(lambda: link.sensor_frames == 12, what="frame 13")
    assert link.sensor_frames_stale == 26 and link.sensor_frames_lost == 1  # seq 12 never flown
    assert notes(link, "vehicle_restarted") == []


def test_a_board_that_says_hello_again_has_rebooted(rig):
    board, link = rig
    board.send(*(board.sample(k, 40.0 + 0.05 * k) for k in range(1, 6)))
    wait(lambda: link.sensor_frames == 5, what="five frames")
    wait(lambda: time.monotonic() - link._hello_sent > REPLY_WINDOW_S, what="the reply window to pass")
    board.hello()  # it boots, and says so
    wait(lambda: notes(link, "vehicle_restarted"), what="the restart noticed")
    (note,) = notes(link, "vehicle_restarted")
    assert note[1] == "critical" and "said Hello again" in note[2] and "auto modes off" in note[2]
    assert link.handshake == "pending"  # the station introduced itself again; the board answers
    board.hello()
    wait(lambda: link.ok, what="handshake again")
    # its counters start again from nothing, and are accepted as the new present
    board.send(board.sample(0, 0.05, depth=0.2), board.sample(1, 0.10, depth=0.21))
    wait(lambda: link.sensor_frames == 7, what="the rebooted board's frames")
    assert link.sensor_frames_stale == 0 and link.read().t == pytest.approx(0.10)
    assert link.health()["vehicle_restarts"] == 1


def test_a_reply_to_the_stations_hello_is_not_a_reboot(rig):
    board, link = rig
    board.send(board.sample(1, 5.0))
    wait(lambda: link.sensor_frames == 1, what="a frame")
    link._send_hello()  # the station introduces itself again (as after a lost Hello)
    board.hello()  # ... and the board answers at once
    board.send(board.sample(2, 5.05))
    wait(lambda: link.sensor_frames == 2, what="the next frame")
    assert notes(link, "vehicle_restarted") == [] and link.vehicle_restarts == 0


def test_a_clock_that_restarted_across_a_reconnection_is_a_reboot():
    board = Board()
    link = SerialLink(board.path, rho_g=RHO_G)
    link.open()
    try:
        board.hello()
        wait(lambda: link.ok, what="handshake")
        board.send(*(board.sample(k, 17.0 + 0.05 * k) for k in range(1, 4)))
        wait(lambda: link.sensor_frames == 3, what="frames")
        link._detach("test: the port went away")
        wait(lambda: link.connects == 2, timeout=10, what="reopened")  # the reader reopens the same pty
        board.hello()
        wait(lambda: link.ok, what="handshake again")
        board.send(board.sample(0, 0.05))
        wait(lambda: notes(link, "vehicle_restarted"), what="the restart noticed")
        assert "its clock restarted: t = 0.05 s after 17.15 s" in notes(link, "vehicle_restarted")[0][2]
        assert link.read().t == pytest.approx(0.05)
    finally:
        link.close()
        board.close()
