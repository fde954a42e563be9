"""One MAVLink channel's streams as ArduSub keeps them (gcs.devices.ardusub.channel), values worked out by
hand from the firmware's rules (docs/mavlink.md, section 10)."""

import math

import pytest

from gcs.devices.ardusub.channel import AP_MESSAGE_ORDER, GROUPS, Channel, set_mode_ack
from gcs.link.mavlink import conventions as ardusub
from gcs.link.mavlink.conventions import mav

ATT, VFR, HB = mav.MAVLINK_MSG_ID_ATTITUDE, mav.MAVLINK_MSG_ID_VFR_HUD, mav.MAVLINK_MSG_ID_HEARTBEAT
GPI, SP2 = mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mav.MAVLINK_MSG_ID_SCALED_PRESSURE2
ACCEPTED, DENIED = mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED


def run(ch: Channel, until: float):
    """Drive the channel as the vehicle would, up to vehicle time ``until``: (t, msg_id) of every
    message and (t, index) of every PARAM_VALUE."""
    msgs, params = [], []
    for _ in range(100_000):
        t = ch.next_due()
        if t > until + 1e-9:
            return msgs, params
        params += [(t, i) for i, _ in ch.param_batch(t)]
        msgs += [(t, m) for m in ch.due(t)]
    raise AssertionError("the channel does not advance")


def times(msgs, msg_id, after=-math.inf, before=math.inf):
    return [t for t, m in msgs if m == msg_id and after < t < before]


def gaps(ts):
    return [round(b - a, 6) for a, b in zip(ts, ts[1:], strict=False)]


def test_sub_defaults_stream_attitude_every_100_ms_from_boot():
    ch = Channel("4.7")
    msgs, _ = run(ch, 1.0)
    assert times(msgs, ATT) == pytest.approx([0.1 * k for k in range(1, 11)])  # EXTRA1 10 Hz
    assert times(msgs, VFR) == pytest.approx([0.1 * k for k in range(1, 11)])  # EXTRA2 10 Hz
    assert times(msgs, GPI) == pytest.approx([0.333, 0.666, 0.999])  # POSITION 3 Hz: 1000 // 3 ms
    assert times(msgs, SP2) == pytest.approx([0.5, 1.0])  # RAW_SENS 2 Hz
    assert times(msgs, mav.MAVLINK_MSG_ID_SYS_STATUS) == pytest.approx([0.5, 1.0])  # EXT_STAT 2 Hz
    assert times(msgs, mav.MAVLINK_MSG_ID_RC_CHANNELS) == pytest.approx([0.5, 1.0])  # RC_CHAN 2 Hz
    assert times(msgs, HB) == pytest.approx([1.0])
    assert ch.stream_params(0)["MAV1_EXTRA1"] == 10 and ch.stream_params(0)["MAV1_RAW_CTRL"] == 0


def test_the_older_generation_without_defaults_sends_only_heartbeats():
    msgs, _ = run(Channel("4.0"), 2.0)
    assert {m for _, m in msgs} == {HB}
    assert Channel("4.1").stream_params(1)["SR1_EXTRA1"] == 10


def test_a_due_bucket_goes_out_in_ap_message_order():
    msgs, _ = run(Channel("4.7"), 0.5)
    at = [m for t, m in msgs if t == pytest.approx(0.5)]
    # the 500 ms bucket (RAW_SENS + EXT_STAT + RC_CHAN) was made first, then the 100 ms one
    assert at[0] == mav.MAVLINK_MSG_ID_SYS_STATUS and at[-1] == mav.MAVLINK_MSG_ID_ESC_TELEMETRY_1_TO_4
    assert at.index(mav.MAVLINK_MSG_ID_SCALED_PRESSURE) < at.index(SP2) < at.index(
        mav.MAVLINK_MSG_ID_SCALED_PRESSURE3) < at.index(mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT) < at.index(ATT)
    assert at.index(ATT) < at.index(VFR) < at.index(mav.MAVLINK_MSG_ID_AHRS2)


def test_set_message_interval_then_request_data_stream_all_wipes_it():
    ch = Channel("4.7")
    run(ch, 0.05)
    assert ch.set_message_interval(ATT, 20000, t=0.05) == ACCEPTED
    msgs, _ = run(ch, 0.2)
    assert times(msgs, ATT) == pytest.approx([0.07 + 0.02 * k for k in range(7)])  # 0.07 ... 0.19
    assert times(msgs, VFR) == pytest.approx([0.1, 0.2])  # the rest of EXTRA1/2 stay at 100 ms
    ch.request_data_stream(mav.MAV_DATA_STREAM_ALL, 4, 1, t=0.2)  # e.g. MAVProxy behind the same router
    msgs, _ = run(ch, 1.0)
    assert times(msgs, ATT) == pytest.approx([0.45, 0.7, 0.95])  # 250 ms from the request
    assert times(msgs, GPI) == pytest.approx([0.45, 0.7, 0.95])
    assert ch.rates["EXTRA3"] == 4 and ch.rates["RAW_CTRL"] == 4
    assert ch.rates["PARAMS"] == 0 and ch.interval_ms(mav.MAVLINK_MSG_ID_PARAM_VALUE) == 100  # not PARAMS
    assert ch.interval_ms(HB) == 1000


def test_interval_zero_restores_the_groups_current_rate():
    ch = Channel("4.7")
    assert ch.set_message_interval(ATT, 20000) == ACCEPTED and ch.interval_ms(ATT) == 20
    assert ch.set_message_interval(ATT, 0) == ACCEPTED and ch.interval_ms(ATT) == 100  # EXTRA1 10 Hz
    ch.request_data_stream(mav.MAV_DATA_STREAM_EXTRA1, 5, 1)
    ch.set_message_interval(ATT, 20000)
    assert ch.set_message_interval(ATT, 0) == ACCEPTED and ch.interval_ms(ATT) == 200  # the RAM rate, 5 Hz
    assert ch.set_message_interval(mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0) == ACCEPTED  # in no group: off
    assert ch.message_interval_us(mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == -1


def test_minus_one_stops_and_other_negatives_are_denied():
    ch = Channel("4.7")
    assert ch.set_message_interval(ATT, -5) == DENIED and ch.interval_ms(ATT) == 100
    assert ch.set_message_interval(ATT, -1) == ACCEPTED
    msgs, _ = run(ch, 1.0)
    assert times(msgs, ATT) == [] and len(times(msgs, VFR)) == 10
    assert ch.message_interval_us(ATT) == -1 and ch.message_interval_us(VFR) == 100_000
    assert ch.message_interval_us(mav.MAVLINK_MSG_ID_MANUAL_CONTROL) == 0  # not a message it sends


def test_faster_than_the_loop_is_denied_with_a_text_even_below_one_ms():
    ch = Channel("4.7")  # 400 Hz loop: the fastest is 2500 // 800 = 3 ms
    for us in (500, 1000, 2500, 2999):  # 500 µs -> 1 ms, then 1 ms and 2 ms are too fast
        assert ch.set_message_interval(ATT, us) == DENIED
    assert ch.interval_ms(ATT) == 100
    texts = ch.pop_texts()
    assert len(texts) == 4 and texts[0][1].startswith("Requested rate for message ID 30 too fast")
    assert ch.set_message_interval(ATT, 3000) == ACCEPTED and ch.interval_ms(ATT) == 3
    assert ch.set_message_interval(ATT, 120e6) == ACCEPTED and ch.interval_ms(ATT) == 60_000  # capped at 60 s
    assert ch.pop_texts() == []
    assert Channel("4.7", loop_rate_hz=200).set_message_interval(ATT, 5000) == DENIED  # Navigator: 6 ms


def test_unknown_ids_and_response_target_by_generation():
    assert Channel("4.7").set_message_interval(mav.MAVLINK_MSG_ID_MANUAL_CONTROL, 20000) == DENIED
    assert Channel("4.7").set_message_interval(ATT, 20000, response_target=1) == DENIED
    assert Channel("4.1").set_message_interval(ATT, 20000, response_target=1) == ACCEPTED


def test_request_data_stream_start_stop_zero_stops_the_group():
    ch = Channel("4.7")
    ch.request_data_stream(mav.MAV_DATA_STREAM_EXTRA1, 10, 0)
    ch.request_data_stream(mav.MAV_DATA_STREAM_EXTRA2, 1, 2)  # start_stop 2: ignored
    ch.request_data_stream(5, 1, 1)  # no such stream: ignored
    msgs, _ = run(ch, 1.0)
    assert times(msgs, ATT) == [] and times(msgs, mav.MAVLINK_MSG_ID_AHRS2) == []
    assert len(times(msgs, VFR)) == 10 and ch.rates["EXTRA1"] == 0 and ch.rates["EXTRA2"] == 10
    ignoring = Channel("4.7", ignore_streamrate=True)
    ignoring.request_data_stream(mav.MAV_DATA_STREAM_ALL, 1, 0)
    assert ignoring.interval_ms(ATT) == 100


def test_a_parameter_download_paces_at_50_per_s_and_slows_the_streams_4x():
    ch = Channel("4.7")
    run(ch, 1.0)
    assert ch.set_message_interval(ATT, 20000, t=1.0) == ACCEPTED  # 50 Hz
    run(ch, 1.05)  # ATTITUDE at 1.02, 1.04
    banner = ch.start_param_list(400, ["ArduSub V4.7.0-dev", "Frame: VECTORED"], t=1.05)
    assert banner == [(mav.MAV_SEVERITY_INFO, "ArduSub V4.7.0-dev"), (mav.MAV_SEVERITY_INFO, "Frame: VECTORED")]
    msgs, params = run(ch, 10.0)
    assert [i for _, i in params] == list(range(400))
    # 5 per NEXT_PARAM slot, every 100 ms on its grid: 1.1, 1.2, ... 9.0 (80 batches)
    assert sorted({t for t, _ in params}) == pytest.approx([1.1 + 0.1 * k for k in range(80)])
    assert params[-1][0] - 1.05 == pytest.approx(7.95)  # ≈ 8 s for 400 parameters
    assert not ch.param_list_running
    during = times(msgs, ATT, 1.05, 8.99)
    assert during[0] == pytest.approx(1.12) and during[-1] == pytest.approx(8.96) and len(during) == 99
    assert set(gaps(during)) == {0.08}  # 20 ms x 4
    assert set(gaps(times(msgs, VFR, 1.05, 8.99))) == {0.4}  # 100 ms x 4
    assert times(msgs, HB) == pytest.approx([2.0 + k for k in range(9)])  # never slowed
    after = times(msgs, ATT, 8.99)
    assert after[0] == pytest.approx(9.0) and set(gaps(after)) == {0.02}  # back to 20 ms


def test_a_second_list_request_starts_over():
    ch = Channel("4.7")
    ch.start_param_list(20, t=0.0)
    _, params = run(ch, 0.2)
    assert [i for _, i in params] == list(range(10))
    ch.start_param_list(20, t=0.2)  # another client behind the same router
    _, params = run(ch, 1.0)
    assert [i for _, i in params] == list(range(20))


def test_reads_wait_in_the_firmwares_queues_five_replies_a_slot_and_the_26th_is_dropped():
    ch = Channel("4.7")
    asked = [ch.param_read(i, 900, by_name=True, t=0.0) for i in range(30)]
    assert asked == [True] * 25 + [False] * 5 and ch.reads_dropped == 5  # 20 requests + 5 replies
    assert ch.param_read(None, 900, by_name=True) is False and ch.param_read(900, 900) is False  # unknown
    out = []
    for _ in range(100):
        t = ch.next_due()
        if t > 0.6:
            break
        out += [(round(t, 6), i, by_name) for i, by_name in ch.param_batch(t)]
        ch.due(t)
    # five replies at each NEXT_PARAM slot (100 ms), oldest first
    assert [(t, i) for t, i, _ in out] == [(round(0.1 * (1 + k // 5), 6), k) for k in range(25)]
    assert all(by_name for _, _, by_name in out)
    # during a list download the replies go first and the list fills what is left of the five
    ch = Channel("4.7")
    ch.start_param_list(20, t=0.0)
    for i in (700, 701, 702):
        ch.param_read(i, 900, t=0.0)
    assert ch.param_batch(0.1) == [(700, False), (701, False), (702, False), (0, False), (1, False)]
    assert ch.param_batch(0.2) == [(i, False) for i in range(2, 7)]


def test_radio_status_adds_a_delay_to_every_bucket():
    ch = Channel("4.7")
    ch.radio_status(10)  # txbuf < 20 %: +60 ms
    assert ch.stream_slowdown_ms == 60
    msgs, _ = run(ch, 0.5)
    assert times(msgs, ATT) == pytest.approx([0.16, 0.32, 0.48])  # re-armed by the slowed interval
    assert times(msgs, HB, before=0.5) == []


def test_set_mode_ack_by_generation():
    assert set_mode_ack("4.1") == mav.MAVLINK_MSG_ID_SET_MODE == 11
    assert set_mode_ack("4.7") is None and Channel("4.7").set_mode_ack() is None
    assert set_mode_ack("4.7", via_command=True) == set_mode_ack("4.1", via_command=True) == mav.MAV_CMD_DO_SET_MODE


def test_the_station_and_the_vehicle_share_one_group_table():
    assert all(m in AP_MESSAGE_ORDER for ids in ardusub.STREAM_GROUPS.values() for m in ids)
    assert GROUPS["RAW_SENS"] == ardusub.STREAM_GROUPS[mav.MAV_DATA_STREAM_RAW_SENSORS]
    for group in ("RAW_SENS",):
        assert {mav.MAVLINK_MSG_ID_SCALED_PRESSURE, SP2, mav.MAVLINK_MSG_ID_SCALED_PRESSURE3} <= set(GROUPS[group])
    assert mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT in GROUPS["EXT_STAT"] and GROUPS["RAW_CTRL"] == ()
    groups = ardusub.data_streams(50.0)
    for msg_id in ardusub.streams(50.0):  # each stream the station asks for has a fallback group
        assert any(msg_id in ardusub.STREAM_GROUPS[s] for s in groups), msg_id
