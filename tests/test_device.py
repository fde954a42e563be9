"""The virtual vehicle: its protocol logic on vehicle time, and the real `gcs device --pty`.

:class:`VirtualVehicle` does no I/O, so the board's obligations (handshake, sequence checks,
the 0.5 s thruster watchdog, frame rates, faults) are checked exactly on vehicle time; one test
then checks the watchdog through a real pseudo-terminal against the real process.
"""

import math
import re
import time

import numpy as np
import pytest
import serial

from gcs.devices.board import CAPABILITIES, Faults, PacedWriter, VirtualVehicle
from gcs.link import protocol as proto
from gcs.link.samples import from_wire
from tests.device_process import DeviceProcess, read_messages

F = proto.StateFlag


def decode(data: bytes) -> list:
    return proto.StreamDecoder().feed(data)


def of(msgs, cls):
    return [m for m in msgs if isinstance(m, cls)]


def station_hello(version=proto.PROTOCOL_VERSION) -> bytes:
    hello = proto.Hello(protocol_version=version, role=proto.Role.STATION, name="test")
    return b"\x00" + proto.encode_frame(hello, version=version)


def command(seq, value=0.25) -> bytes:
    return proto.encode_frame(proto.ThrusterCommand(seq=seq, commands=(value,) * 6))


@pytest.fixture()
def vv(l2rov):
    return VirtualVehicle(l2rov, name="unit")


def test_boot_announces_the_board_with_thrust_held_at_zero(vv):
    data = vv.boot()
    assert data[0] == 0
    hello, status = decode(data)
    assert hello == proto.Hello(role=proto.Role.VEHICLE, capabilities=CAPABILITIES, name="unit")
    assert status.state == F.ARMED | F.WATCHDOG_TRIPPED | F.FAILSAFE  # no command yet, no handshake


def test_frames_fall_on_a_grid_of_vehicle_time(vv):
    msgs = decode(vv.advance(2.0))
    samples = of(msgs, proto.SensorSample)
    assert [s.seq for s in samples] == list(range(40))
    assert np.allclose([s.time_s for s in samples], 0.05 * np.arange(1, 41), atol=1e-9)
    assert len(of(msgs, proto.Heartbeat)) == 10  # 5 Hz
    assert len(of(msgs, proto.Status)) == 4  # 2 Hz, nothing changed
    # what goes over the wire fits the line with room to spare
    wire = sum(proto.encoded_size(type(m)) for m in msgs) / 2.0
    assert wire / (proto.DEFAULT_BAUD / proto.BITS_PER_BYTE) < 0.15


def test_commands_need_the_handshake_and_newer_sequence_numbers(vv):
    vv.advance(1.0)
    acks = of(decode(vv.receive(command(0))), proto.Ack)
    assert acks[0].result == proto.AckResult.FAILSAFE and vv.commands_accepted == 0
    reply = decode(vv.receive(station_hello()))
    assert isinstance(reply[0], proto.Hello) and reply[-1].state & F.HANDSHAKE_OK
    vv.receive(command(0))
    vv.receive(command(1))
    assert vv.commands_accepted == 2
    vv.advance(2.0)  # refusals are acked at most twice a second
    acks = of(decode(vv.receive(command(1))), proto.Ack)
    assert acks[0].result == proto.AckResult.STALE and vv.commands_accepted == 2
    vv.receive(station_hello())  # a new station session restarts the count from 0
    vv.receive(command(0))
    assert vv.commands_accepted == 3


def test_watchdog_zeroes_thrust_exactly_half_a_second_after_the_last_command(vv):
    vv.receive(station_hello())
    vv.advance(1.0)
    out = decode(vv.receive(command(0, 0.5)))
    assert not out[-1].state & F.WATCHDOG_TRIPPED  # reported at once
    depth0 = vv.sim.eta[2]
    vv.advance(1.49)
    assert np.all(vv.applied == 0.5) and not vv.state() & F.WATCHDOG_TRIPPED
    assert vv.sim.eta[2] > depth0, "the vertical thrusters pushed it down"
    out = decode(vv.advance(1.50))
    assert np.all(vv.applied == 0.0)
    st = of(out, proto.Status)[-1]
    assert st.state & F.WATCHDOG_TRIPPED and st.state & F.FAILSAFE
    assert st.error_code == proto.ErrorCode.WATCHDOG
    vv.advance(2.0)
    vv.receive(command(1, 0.125))
    vv.advance(2.01)
    assert np.all(vv.applied == 0.125) and not vv.watchdog_tripped


def test_heartbeats_do_not_keep_thrust_alive(vv):
    vv.receive(station_hello())
    vv.receive(command(0))
    hb = proto.encode_frame(proto.Heartbeat(seq=0, time_s=1.0))
    for k in range(1, 11):
        vv.receive(hb)
        vv.advance(0.1 * k)
    assert vv.watchdog_tripped and np.all(vv.applied == 0.0)


def test_a_station_of_another_version_gets_hello_and_status_only(vv):
    out = decode(vv.receive(station_hello(version=2)))
    assert isinstance(out[0], proto.Hello) and out[-1].error_code == proto.ErrorCode.VERSION_MISMATCH
    vv.receive(command(0))
    assert vv.commands_accepted == 0
    msgs = decode(vv.advance(1.0))
    assert {type(m) for m in msgs} == {proto.Status}


def test_a_board_of_another_version_is_readable_only_by_its_hello(l2rov):
    vv2 = VirtualVehicle(l2rov, protocol_version=2)
    dec = proto.StreamDecoder()
    msgs = dec.feed(vv2.boot() + vv2.advance(0.5))
    assert [type(m) for m in msgs] == [proto.Hello] and msgs[0].protocol_version == 2
    assert dec.frames_rejected == 10 + 2 + 2  # samples, heartbeats, statuses: wrong version


def test_faults_appear_in_samples_and_status(l2rov):
    vv = VirtualVehicle(l2rov, faults=Faults(leak_after_s=0.5, depth_fails_after_s=1.0, battery_sag_vps=3.0))
    msgs = decode(vv.advance(1.5))
    samples = of(msgs, proto.SensorSample)
    assert [s.leak for s in samples] == [s.time_s >= 0.5 - 1e-9 for s in samples]
    assert all(math.isnan(s.depth_m) and math.isnan(s.pressure_pa) for s in samples if s.time_s >= 1.0 - 1e-9)
    assert samples[-1].battery_v == pytest.approx(48.0 - 4.5, abs=1e-5)
    st = of(msgs, proto.Status)[-1]
    assert st.state & F.LEAK and st.state & F.SENSOR_FAULT and st.error_code == proto.ErrorCode.LEAK


def test_a_pressure_only_board_lets_the_station_derive_depth(l2rov):
    vv = VirtualVehicle(l2rov, initial_depth_m=0.7, pressure_only=True)
    s = of(decode(vv.advance(0.05)), proto.SensorSample)[0]
    assert math.isnan(s.depth_m)
    got = from_wire(s, rho_g=l2rov.water_density_kgm3 * l2rov.gravity_mps2)
    assert got.depth_m == pytest.approx(0.7, abs=0.01)


def test_silent_board_sends_nothing(l2rov):
    vv = VirtualVehicle(l2rov, faults=Faults(silent_after_s=0.5))
    msgs = decode(vv.advance(1.0))
    assert max(s.time_s for s in of(msgs, proto.SensorSample)) == pytest.approx(0.45)


def test_output_is_paced_like_a_115200_baud_line():
    stamps = []

    class Sink:
        def write(self, data):
            stamps.append(time.monotonic())
            return True

    w = PacedWriter(Sink(), 115_200)
    t0 = time.monotonic()
    for _ in range(20):
        w.put(b"x" * 67)  # twenty SensorSample frames at once
    w.close()
    assert len(stamps) == 20
    assert stamps[-1] - t0 >= 20 * 67 * 10 / 115_200 - 1e-3  # 116 ms: never faster than the line


def test_device_watchdog_over_a_real_pty():
    dev = DeviceProcess()
    try:
        port = serial.serial_for_url(dev.path, baudrate=115_200, timeout=0.01)
        port.write(station_hello())
        read_messages(port, lambda m: isinstance(m, proto.Status) and m.state & F.HANDSHAKE_OK)
        read_messages(port, lambda m: isinstance(m, proto.SensorSample))
        port.write(command(0, 0.3))  # one command, then nothing
        msgs = read_messages(port, lambda m: isinstance(m, proto.Status) and m.state & F.WATCHDOG_TRIPPED,
                             timeout=3.0)
        port.close()
        statuses = of(msgs, proto.Status)
        assert not statuses[0].state & F.WATCHDOG_TRIPPED, "the command was applied first"
        # Measured from the vehicle time at which the board took the command (it logs it), so
        # however late the command crossed a loaded machine, the watchdog is timed exactly.
        accepted = re.search(r"t=([\d.]+) thruster commands arriving", dev.log())
        tripped = re.search(r"t=([\d.]+) no thruster command", dev.log())
        assert accepted and tripped, dev.log()
        t_cmd = float(accepted.group(1))
        assert float(tripped.group(1)) - t_cmd == pytest.approx(0.5, abs=0.002)  # log has 3 decimals
        t_before = max(m.time_s for m in of(msgs, proto.SensorSample))
        assert 0.45 - 0.002 <= t_before - t_cmd <= 0.5 + 0.002  # the last sample before the trip
    finally:
        dev.stop()
