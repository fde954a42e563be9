"""Tests for the station <-> vehicle wire protocol (gcs.link.protocol).

Wire-level expectations are computed here independently of the module (a bitwise CRC, byte
strings written out by hand) so that a mistake shared by encoder and decoder still fails.
"""

from __future__ import annotations

import math
import random
import struct
from dataclasses import fields

import pytest
from cobs import cobs
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gcs.link import protocol as p
from gcs.link.protocol import (
    Ack,
    AckResult,
    Capability,
    ErrorCode,
    Heartbeat,
    Hello,
    MessageType,
    Role,
    SensorSample,
    StateFlag,
    Status,
    StreamDecoder,
    ThrusterCommand,
    decode_frame,
    encode_frame,
)

# ----------------------------------------------------------------------------------------------
# Independent reference helpers


def ref_crc(data: bytes) -> int:
    """Bitwise CRC-16/CCITT-FALSE, written from the definition."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def key(msg):
    """Comparable form of a message: NaN (meaning 'not measured') compares equal to NaN."""
    values = []
    for f in fields(msg):
        v = getattr(msg, f.name)
        values.append("NaN" if isinstance(v, float) and math.isnan(v) else v)
    return (type(msg).__name__, tuple(values))


def crc_valid_segment(segment: bytes) -> bool:
    """Would this delimited segment pass COBS and CRC? Judged with the reference CRC."""
    try:
        raw = cobs.decode(segment)
    except cobs.DecodeError:
        return False
    return len(raw) >= 4 and ref_crc(raw[:-2]) == int.from_bytes(raw[-2:], "little")


def raw_frame(type_id: int, version: int, body: bytes) -> bytes:
    """A correctly checksummed and framed payload of arbitrary content, built by hand."""
    payload = bytes([type_id, version]) + body
    payload += ref_crc(payload).to_bytes(2, "little")
    return cobs.encode(payload) + b"\x00"


def feed_chunks(decoder: StreamDecoder, data: bytes, cuts: list[int]) -> list:
    out = []
    bounds = [0, *sorted(c % (len(data) + 1) for c in cuts), len(data)]
    for a, b in zip(bounds, bounds[1:], strict=False):
        out += decoder.feed(data[a:b])
    return out


# ----------------------------------------------------------------------------------------------
# Strategies

u32 = st.integers(0, 2**32 - 1)
finite32 = st.floats(width=32, allow_nan=False, allow_infinity=False)
maybe32 = st.one_of(finite32, st.just(math.nan))
finite64 = st.floats(allow_nan=False, allow_infinity=False)
names = st.text(max_size=16).filter(lambda s: "\0" not in s and len(s.encode()) <= 16)

SENSOR_FLOATS = (
    "pressure_pa",
    "depth_m",
    "water_temp_c",
    "roll_rad",
    "pitch_rad",
    "yaw_rad",
    "p_radps",
    "q_radps",
    "r_radps",
    "battery_v",
    "internal_pressure_pa",
    "internal_temp_c",
)

messages = st.one_of(
    st.builds(
        Hello,
        protocol_version=st.integers(0, 255),
        role=st.one_of(st.sampled_from(Role), st.integers(0, 255)),
        capabilities=u32,
        name=names,
    ),
    st.builds(
        SensorSample,
        seq=u32,
        time_s=finite64,
        leak=st.booleans(),
        **{n: maybe32 for n in SENSOR_FLOATS},
    ),
    st.builds(
        ThrusterCommand,
        seq=u32,
        commands=st.tuples(*[st.floats(-1, 1, width=32)] * 6),
    ),
    st.builds(Heartbeat, seq=u32, time_s=finite64),
    st.builds(Status, seq=u32, state=st.integers(0, 0xFFFF), error_code=st.integers(0, 0xFFFF)),
    st.builds(Ack, acked_type=st.integers(0, 255), acked_seq=u32, result=st.integers(0, 255)),
)

cuts = st.lists(st.integers(0, 10**6), max_size=30)


# ----------------------------------------------------------------------------------------------
# CRC and bytes on the wire


def test_reference_crc_check_value():
    assert ref_crc(b"123456789") == 0x29B1
    assert p.crc16(b"123456789") == 0x29B1


def test_heartbeat_frame_built_by_hand():
    payload = bytes(
        [0x02, 0x01]  # type Heartbeat, version 1
        + [0x01, 0x00, 0x00, 0x00]  # seq = 1, u32 little-endian
        + [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xE0, 0x3F]  # 0.5 as f64 little-endian
    )
    crc = ref_crc(payload)
    assert crc == 0xCEB0
    payload += bytes([crc & 0xFF, crc >> 8])
    # COBS by hand: block [02 01 01] then a zero, eight more zeros, then [E0 3F B0 CE].
    expected = bytes([0x04, 0x02, 0x01, 0x01] + [0x01] * 8 + [0x05, 0xE0, 0x3F, 0xB0, 0xCE, 0x00])
    assert cobs.encode(payload) + b"\x00" == expected

    wire = encode_frame(Heartbeat(seq=1, time_s=0.5))
    assert wire == expected
    assert 0 not in wire[:-1]
    assert wire.endswith(b"\x00") and not wire.endswith(b"\x00\x00")
    assert decode_frame(wire[:-1]) == Heartbeat(seq=1, time_s=0.5)


def test_thruster_command_vector_from_docs():
    msg = ThrusterCommand(seq=7, commands=(0.5, -0.5, 0.0, 0.0, 1.0, -1.0))
    expected = bytes.fromhex(
        "04 20 01 07 01 01 01 01 01 02 3f 01 01 02 bf 01 01 01 01 01 01 01 01 01 03 80 3f"
        "01 05 80 bf 20 84 00"
    )
    assert encode_frame(msg) == expected
    raw = cobs.decode(expected[:-1])
    assert ref_crc(raw[:-2]) == 0x8420 == int.from_bytes(raw[-2:], "little")


def test_sensor_sample_body_offsets_match_docs():
    values = {n: float(i + 1) for i, n in enumerate(SENSOR_FLOATS)}
    msg = SensorSample(seq=0xA1B2C3D4, time_s=12.25, leak=True, **values)
    raw = cobs.decode(encode_frame(msg)[:-1])
    assert raw[0] == 0x10 and raw[1] == 1
    body = raw[2:-2]
    assert len(body) == 61
    assert body[0:4] == bytes([0xD4, 0xC3, 0xB2, 0xA1])
    assert struct.unpack_from("<d", body, 4)[0] == 12.25
    for i, n in enumerate(SENSOR_FLOATS):
        assert struct.unpack_from("<f", body, 12 + 4 * i)[0] == values[n], n
    assert body[60] == 0x01


# ----------------------------------------------------------------------------------------------
# Round trips with exact values


EXAMPLES = [
    Hello(protocol_version=1, role=Role.VEHICLE, capabilities=0x1FF, name="bluefin-2"),
    Hello(role=Role.STATION, name="åäö-stn-12345"),  # exactly 16 UTF-8 bytes
    SensorSample(
        seq=42,
        time_s=1234.000001,
        pressure_pa=101325.0 + 0.1,
        depth_m=math.nan,
        water_temp_c=12.3,
        roll_rad=0.1,
        pitch_rad=-0.2,
        yaw_rad=3.1,
        p_radps=0.01,
        q_radps=-0.02,
        r_radps=0.5,
        battery_v=15.9,
        internal_pressure_pa=98000.7,
        internal_temp_c=31.4,
        leak=True,
    ),
    ThrusterCommand(seq=2**32 - 1, commands=(0.1, -0.3, 1.0, -1.0, 0.0, 0.7)),
    Heartbeat(seq=9, time_s=0.1),
    Status(seq=3, state=StateFlag.ARMED | StateFlag.HANDSHAKE_OK, error_code=ErrorCode.LEAK),
    Ack(acked_type=MessageType.THRUSTER_COMMAND, acked_seq=77, result=AckResult.NOT_ARMED),
]


def rounded(msg):
    """What the receiver should see: float32 fields rounded to float32, nothing else changed."""
    if isinstance(msg, SensorSample):
        kw = {f.name: getattr(msg, f.name) for f in fields(msg)}
        kw.update({n: f32(kw[n]) for n in SENSOR_FLOATS})
        return SensorSample(**kw)
    if isinstance(msg, ThrusterCommand):
        return ThrusterCommand(seq=msg.seq, commands=tuple(f32(c) for c in msg.commands))
    return msg


@pytest.mark.parametrize("msg", EXAMPLES, ids=lambda m: type(m).__name__)
def test_round_trip_every_type(msg):
    got = decode_frame(encode_frame(msg)[:-1])
    assert type(got) is type(msg)
    assert key(got) == key(rounded(msg))


def test_round_trip_covers_every_message_type():
    assert {type(m).TYPE for m in EXAMPLES} == set(MessageType)


def test_round_trip_keeps_float64_time_exactly():
    got = decode_frame(encode_frame(SensorSample(seq=0, time_s=1234.000001))[:-1])
    assert got.time_s == 1234.000001
    assert math.isnan(got.pressure_pa) and got.leak is False


def test_decoded_enums_are_readable_and_unknown_values_carried():
    got = decode_frame(encode_frame(Status(seq=1, state=0x8001, error_code=999))[:-1])
    assert got.state & StateFlag.ARMED and got.state == 0x8001
    assert got.error_code == 999
    got = decode_frame(encode_frame(Ack(acked_type=0x01, acked_seq=0, result=0))[:-1])
    assert got.acked_type is MessageType.HELLO and got.result is AckResult.OK
    got = decode_frame(encode_frame(Hello(role=2, capabilities=Capability.THRUSTERS))[:-1])
    assert got.role is Role.VEHICLE and Capability.THRUSTERS in got.capabilities


def test_hello_name_limits():
    name16 = "åäö-stn-12345"
    assert len(name16.encode()) == 16
    assert decode_frame(encode_frame(Hello(role=1, name=name16))[:-1]).name == name16
    with pytest.raises(ValueError, match="name"):
        Hello(role=1, name="x" * 17).encode()
    with pytest.raises(ValueError, match="name"):
        Hello(role=1, name="a\0b").encode()


@given(messages)
def test_round_trip_property(msg):
    assert key(decode_frame(encode_frame(msg)[:-1])) == key(msg)


# ----------------------------------------------------------------------------------------------
# Refusing values that may not be sent


@pytest.mark.parametrize("value", [1.5, math.nan, -1.5, math.inf, 1.0000001])
@pytest.mark.parametrize("index", [0, 5])
def test_thruster_command_refuses_bad_values(value, index):
    commands = [0.0] * 6
    commands[index] = value
    with pytest.raises(ValueError) as err:
        encode_frame(ThrusterCommand(seq=1, commands=tuple(commands)))
    text = str(err.value)
    assert f"commands[{index}]" in text
    assert repr(value) in text
    assert "[-1, 1]" in text


def test_thruster_command_accepts_limits_and_checks_count():
    encode_frame(ThrusterCommand(seq=0, commands=(1.0, -1.0, 0.0, -0.0, 1.0, -1.0)))
    with pytest.raises(ValueError, match="6"):
        ThrusterCommand(seq=0, commands=(0.0,) * 5).encode()


def test_thruster_command_with_bad_value_on_the_wire_is_rejected():
    body = struct.pack("<I6f", 1, 0.0, 0.0, 1.5, 0.0, 0.0, 0.0)
    frame = raw_frame(0x20, 1, body)
    with pytest.raises(p.FieldValueError, match=r"commands\[2\]"):
        decode_frame(frame[:-1])
    dec = StreamDecoder()
    assert dec.feed(frame) == []
    assert dec.frames_rejected == 1 and dec.frames_ok == 0


@pytest.mark.parametrize(
    "msg, name",
    [
        (Heartbeat(seq=-1, time_s=0.0), "seq"),
        (Heartbeat(seq=2**32, time_s=0.0), "seq"),
        (Heartbeat(seq=0, time_s=math.nan), "time_s"),
        (SensorSample(seq=0, time_s=0.0, depth_m=math.inf), "depth_m"),
        (SensorSample(seq=0, time_s=0.0, battery_v=1e39), "battery_v"),
        (Status(seq=0, state=0x10000), "state"),
        (Ack(acked_type=256, acked_seq=0), "acked_type"),
    ],
)
def test_out_of_range_fields_are_refused_by_name(msg, name):
    with pytest.raises(ValueError, match=name):
        encode_frame(msg)


# ----------------------------------------------------------------------------------------------
# Frame-level errors


def test_errors_are_value_errors():
    assert issubclass(p.ProtocolError, ValueError)
    for exc in (p.FrameError, p.CrcError, p.UnknownMessageTypeError, p.VersionMismatchError):
        assert issubclass(exc, p.ProtocolError)


def test_crc_error():
    raw = bytearray(cobs.decode(encode_frame(Heartbeat(seq=1, time_s=2.0))[:-1]))
    raw[-1] ^= 0x01
    with pytest.raises(p.CrcError):
        decode_frame(cobs.encode(bytes(raw)))


def test_cobs_and_short_frame_errors():
    with pytest.raises(p.FrameError, match="COBS"):
        decode_frame(b"\x05\x01")
    with pytest.raises(p.FrameError, match="shorter"):
        decode_frame(cobs.encode(b"\x02\x01\x00"))


def test_wrong_length_with_valid_crc_is_a_frame_error():
    frame = raw_frame(0x02, 1, struct.pack("<Id", 1, 0.5) + b"\x00")
    with pytest.raises(p.FrameError, match="Heartbeat"):
        decode_frame(frame[:-1])
    dec = StreamDecoder()
    dec.feed(frame)
    assert dec.frames_bad == 1


def test_unknown_type_is_counted_not_raised():
    good = encode_frame(Heartbeat(seq=5, time_s=1.0))
    unknown = raw_frame(0x7E, 1, b"\x01\x02\x03")
    with pytest.raises(p.UnknownMessageTypeError) as err:
        decode_frame(unknown[:-1])
    assert "0x7E" in str(err.value) and err.value.type_id == 0x7E
    dec = StreamDecoder()
    out = dec.feed(unknown + good)
    assert out == [Heartbeat(seq=5, time_s=1.0)]
    assert dec.frames_unknown_type == 1 and dec.frames_bad == 0 and dec.frames_ok == 1
    assert isinstance(dec.last_error, p.UnknownMessageTypeError)


def test_foreign_version_rejected_but_hello_still_readable():
    hb_v2 = raw_frame(0x02, 2, struct.pack("<Id", 1, 0.5))
    with pytest.raises(p.VersionMismatchError, match="version 2"):
        decode_frame(hb_v2[:-1])
    hello_v2 = raw_frame(0x01, 2, struct.pack("<BBI16s", 2, 2, 0, b"future"))
    got = decode_frame(hello_v2[:-1])
    assert got == Hello(protocol_version=2, role=Role.VEHICLE, capabilities=0, name="future")
    dec = StreamDecoder()
    assert dec.feed(hb_v2 + hello_v2) == [got]
    assert dec.frames_rejected == 1 and dec.frames_ok == 1


def test_encode_frame_stamps_another_version_as_built_by_hand():
    # The virtual board plays a board of another version through this one framing function.
    assert encode_frame(Heartbeat(seq=1, time_s=0.5), version=2) == raw_frame(0x02, 2, struct.pack("<Id", 1, 0.5))
    hello = Hello(protocol_version=2, role=Role.VEHICLE, name="future")
    assert encode_frame(hello, version=2) == raw_frame(0x01, 2, struct.pack("<BBI16s", 2, 2, 0, b"future"))


# ----------------------------------------------------------------------------------------------
# StreamDecoder


def test_one_byte_at_a_time():
    msgs = EXAMPLES
    data = b"".join(encode_frame(m) for m in msgs)
    dec = StreamDecoder()
    out = []
    for b in data:
        out += dec.feed(bytes([b]))
    assert [key(m) for m in out] == [key(rounded(m)) for m in msgs]
    assert dec.frames_ok == len(msgs) and dec.frames_bad == 0 and dec.bytes_discarded == 0


def test_joining_mid_frame_costs_only_the_torn_frame():
    a = encode_frame(Heartbeat(seq=1, time_s=1.0))
    b = encode_frame(Heartbeat(seq=2, time_s=2.0))
    dec = StreamDecoder()
    assert dec.feed(a[5:] + b) == [Heartbeat(seq=2, time_s=2.0)]
    assert dec.frames_bad == 1 and dec.bytes_discarded == len(a) - 5 - 1


def test_empty_frames_are_ignored():
    dec = StreamDecoder()
    out = dec.feed(b"\x00\x00" + encode_frame(Heartbeat(seq=1, time_s=1.0)) + b"\x00")
    assert len(out) == 1 and dec.frames_bad == 0 and dec.bytes_discarded == 0


@pytest.mark.parametrize("chunk", [1, 7, 1000, 100_000])
def test_buffer_is_bounded_and_overflow_counted(chunk):
    junk = bytes(random.Random(1).randrange(1, 256) for _ in range(100_000))
    dec = StreamDecoder()
    for i in range(0, len(junk), chunk):
        assert dec.feed(junk[i : i + chunk]) == []
        assert dec.buffered <= p.MAX_ENCODED_SIZE
    assert dec.bytes_discarded >= len(junk) - p.MAX_ENCODED_SIZE
    out = dec.feed(b"\x00" + encode_frame(Heartbeat(seq=3, time_s=3.0)))
    assert out == [Heartbeat(seq=3, time_s=3.0)]
    assert dec.frames_bad == 1 and dec.bytes_discarded == len(junk)
    assert dec.buffered == 0


def test_reset_drops_partial_frame():
    frame = encode_frame(Heartbeat(seq=1, time_s=1.0))
    dec = StreamDecoder()
    dec.feed(frame[:6])
    dec.reset()
    assert dec.buffered == 0 and dec.bytes_discarded == 6
    assert dec.feed(frame) == [Heartbeat(seq=1, time_s=1.0)]


@given(st.lists(messages, max_size=25), cuts)
@settings(deadline=None)
def test_any_chunking_returns_exactly_the_messages(msgs, cut_points):
    data = b"".join(encode_frame(m) for m in msgs)
    dec = StreamDecoder()
    out = feed_chunks(dec, data, cut_points)
    assert [key(m) for m in out] == [key(m) for m in msgs]
    assert dec.frames_ok == len(msgs)
    assert dec.frames_bad == dec.frames_unknown_type == dec.frames_rejected == 0
    assert dec.bytes_discarded == 0 and dec.buffered == 0
    assert dec.bytes_received == len(data)


def _cobs_code_positions(enc: bytes) -> set[int]:
    pos, codes = 0, set()
    while pos < len(enc):
        codes.add(pos)
        pos += enc[pos]
    return codes


garbage = st.binary(max_size=60).filter(
    lambda g: not any(crc_valid_segment(s) for s in g.split(b"\x00") if s)
)


@st.composite
def damaged_streams(draw):
    """A stream of frames, some damaged, with garbage between them.

    Returns (bytes, intact messages in order, number of damaged frames). Damage is chosen so
    that detection does not rest on luck: a substituted data byte is a single-byte error,
    which a CRC-16 always catches; truncation, insertion and a lost delimiter all change the
    payload length while leaving type and version intact. Garbage is filtered so that none of
    its pieces happens to carry a valid CRC.
    """
    msgs = draw(st.lists(messages, min_size=1, max_size=12))
    stream = bytearray()
    intact = []
    bad = 0
    i = 0
    while i < len(msgs):
        if draw(st.booleans()):
            g = draw(garbage)
            stream += g + b"\x00"
            bad += sum(1 for s in g.split(b"\x00") if s)
        frame = encode_frame(msgs[i])
        enc = frame[:-1]
        action = draw(st.sampled_from(["keep", "keep", "flip", "truncate", "insert", "merge"]))
        if action == "merge" and i + 1 == len(msgs):
            action = "keep"
        if action == "keep":
            stream += frame
            intact.append(msgs[i])
        elif action == "flip":
            codes = _cobs_code_positions(enc)
            pos = draw(st.sampled_from([j for j in range(len(enc)) if j not in codes]))
            new = draw(st.integers(1, 255).filter(lambda v, old=enc[pos]: v != old))
            stream += enc[:pos] + bytes([new]) + enc[pos + 1 :] + b"\x00"
            bad += 1
        elif action == "truncate":
            k = draw(st.integers(1, len(enc) - 1))
            stream += enc[:k] + b"\x00"
            bad += 1
        elif action == "insert":
            pos = draw(st.integers(3, len(enc)))
            stream += enc[:pos] + bytes([draw(st.integers(1, 0xFE))]) + enc[pos:] + b"\x00"
            bad += 1
        else:  # merge: the delimiter between this frame and the next is lost
            stream += enc + encode_frame(msgs[i + 1])
            bad += 1
            i += 1
        i += 1
    return bytes(stream), intact, bad


@given(damaged_streams(), cuts)
@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
def test_damage_costs_only_the_damaged_frames(case, cut_points):
    data, intact, bad = case
    dec = StreamDecoder()
    out = feed_chunks(dec, data, cut_points)  # must not raise
    assert [key(m) for m in out] == [key(m) for m in intact]
    assert dec.frames_ok == len(intact)
    assert dec.frames_bad == bad
    assert dec.frames_unknown_type == dec.frames_rejected == 0
    delivered = sum(len(encode_frame(m)) - 1 for m in out)
    assert dec.bytes_received == delivered + dec.bytes_discarded + data.count(0) + dec.buffered


def _check_garbage_accounting(data: bytes, dec: StreamDecoder, out: list) -> None:
    segments = data.split(b"\x00")
    complete = [s for s in segments[:-1] if s]
    assert len(out) == dec.frames_ok
    total = dec.frames_ok + dec.frames_bad + dec.frames_unknown_type + dec.frames_rejected
    assert total == len(complete)
    # A message can only come out of a segment whose CRC checks (by the reference CRC).
    assert dec.frames_ok <= sum(crc_valid_segment(s) for s in complete)
    if dec.frames_ok == 0:
        assert dec.bytes_discarded + dec.buffered + data.count(0) == len(data)


@given(st.binary(max_size=3000), cuts)
@settings(deadline=None)
def test_garbage_never_raises_and_is_accounted(data, cut_points):
    dec = StreamDecoder()
    out = feed_chunks(dec, data, cut_points)
    _check_garbage_accounting(data, dec, out)


def test_lots_of_random_bytes():
    # Random bytes with zeros about as common as in real frames. A segment passes COBS with
    # moderate probability but the CRC with only about 1 in 65536, so essentially nothing may
    # come out, and whatever does must have a valid CRC.
    rng = random.Random(1234)
    data = bytes(0 if rng.random() < 0.05 else rng.randrange(1, 256) for _ in range(300_000))
    dec = StreamDecoder()
    out = []
    i = 0
    while i < len(data):
        n = rng.randrange(1, 600)
        out += dec.feed(data[i : i + n])
        i += n
    _check_garbage_accounting(data, dec, out)
    assert dec.frames_bad > 10_000


# ----------------------------------------------------------------------------------------------
# Sizes and link budget


@pytest.mark.parametrize("msg", EXAMPLES, ids=lambda m: type(m).__name__)
def test_encoded_size_is_exact(msg):
    assert p.encoded_size(type(msg)) == len(encode_frame(msg))
    assert p.encoded_size(type(msg).TYPE) == len(encode_frame(msg))


def test_sizes_and_budget_stated_in_docs():
    sizes = {cls.__name__: p.encoded_size(cls) for cls in p.MESSAGE_CLASSES.values()}
    assert sizes == {
        "Hello": 28,
        "Heartbeat": 18,
        "Status": 14,
        "Ack": 12,
        "SensorSample": 67,
        "ThrusterCommand": 34,
    }
    assert p.DEFAULT_BAUD == 115200 and p.PROTOCOL_VERSION == 1
    assert p.transmit_time_s(SensorSample) == pytest.approx(67 * 10 / 115200)
    assert p.link_load({SensorSample: 20}) == pytest.approx(1340 / 11520)
    assert p.link_load({SensorSample: 20, Status: 2, Heartbeat: 5}) < 0.15


def test_seq_delta_wraps():
    assert p.seq_delta(5, 6) == 1
    assert p.seq_delta(2**32 - 1, 0) == 1
    assert p.seq_delta(2**32 - 2, 3) == 5
    assert p.seq_delta(7, 7) == 0
    assert p.seq_delta(7, 6) > 2**31
