"""One MAVLink channel's stream state, as ArduSub keeps it: what the virtual vehicle sends when.

ArduPilot keeps its stream rates, its message schedule, the parameter download under way and
the slowdown that download causes per MAVLink *channel* (one serial port, or one UDP/TCP endpoint),
not per ground station: every client behind one router shares one :class:`Channel`, and the last
REQUEST_DATA_STREAM or SET_MESSAGE_INTERVAL from any of them applies to all of them. So the
virtual vehicle holds one instance per endpoint. Nothing here does I/O or reads a clock: the
vehicle passes its own time ``t`` (seconds) and sends what the methods return.

Written in our own words from reading ArduPilot's sources (docs/mavlink.md, section 10); the
firmware functions followed, all in ``libraries/GCS_MAVLink`` unless said otherwise:

* group contents: the ``STREAM_*_msgs[]`` tables (``GCS_MAVLink_Parameters.cpp``), held once in
  :data:`gcs.link.mavlink.conventions.STREAM_GROUPS`; wire order inside a bucket: the ``ap_message``
  enum (``ap_message.h``) as ``GCS_MAVLINK::next_deferred_bucket_message_to_send`` takes it;
* default rates: the ArduSub block of ``AP_MAV_DEFAULT_STREAM_RATE_*`` (``GCS_MAVLink_Parameters.cpp``);
  ``GCS_MAVLINK::get_interval_for_stream`` (rate to interval);
* the schedule: ``GCS_MAVLINK::initialise_message_intervals_from_streamrates``,
  ``initialise_message_intervals_for_stream``, ``set_ap_message_interval`` (10 buckets, the
  deferred HEARTBEAT and NEXT_PARAM slots), ``remove_message_from_bucket``,
  ``cap_message_interval`` (80 % of the main loop), ``get_reschedule_interval_ms`` (the slowdown),
  ``update_send`` (re-arming on a grid), ``handle_radio_status`` (``stream_slowdown_ms``);
* REQUEST_DATA_STREAM: ``GCS_MAVLINK::handle_request_data_stream`` (``GCS_Param.cpp``);
* MAV_CMD_SET_MESSAGE_INTERVAL / GET_MESSAGE_INTERVAL: ``handle_command_set_message_interval``,
  ``set_message_interval``, ``get_default_interval_for_ap_message``,
  ``handle_command_get_message_interval`` (``GCS_Common.cpp``);
* parameters: ``handle_param_request_list`` and ``queued_param_send`` (``GCS_Param.cpp``),
  ``GCS_MAVLINK::send_banner`` then ``GCS_MAVLINK_Sub::send_banner``;
* SET_MODE's COMMAND_ACK: ``GCS_MAVLINK::handle_set_mode`` (older generations ACK with
  command 11; removed by ArduPilot PR #14452) and ``handle_command_do_set_mode`` (always ACKed);
* the NAMED_VALUE_FLOAT burst: ``GCS_MAVLINK_Sub::send_info`` (``ArduSub/GCS_MAVLink_Sub.cpp``).

Deliberately simpler than the firmware: no main-loop quantisation (a message goes out at exactly
its due time), no 16-bit millisecond wrap, no txspace or 5 ms send budget, no explicitly pushed
messages (MAV_CMD_REQUEST_MESSAGE is the vehicle's), no message-interval config files, no ADSB
group; PARAM_REQUEST_READ is answered at once (the firmware answers it from the next NEXT_PARAM
slot, up to 100 ms later, out of that slot's batch of 5).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from gcs.link.mavlink import conventions as ardusub
from gcs.link.mavlink.conventions import mav

LOOP_RATE_HZ = 400  # ArduSub's SCHED_LOOP_RATE default (Navigator builds: 200)
N_BUCKETS = 10  # deferred_message_bucket[]
MAX_INTERVAL_MS = 60_000
HEARTBEAT_INTERVAL_MS = 1000
SLOWDOWN_FACTOR = 4  # per cause: parameter download, mission upload
PARAM_BATCH_MAX = 5  # PARAM_VALUEs per NEXT_PARAM slot on a link without flow control
#: GCS_Param.cpp's queues: param_requests(20) for reads waiting, param_replies(5) for replies
#: ready; the io timer moves a read into the replies (or drops it, unknown) within a
#: millisecond whenever there is room, so 25 reads wait at most and the 26th is dropped
PARAM_REQUESTS_MAX, PARAM_REPLIES_MAX = 20, 5
PARAM_SLOT_DEFAULT_MS = 100  # NEXT_PARAM's interval when SRn_PARAMS is 0 (Sub's default)
HEARTBEAT = mav.MAVLINK_MSG_ID_HEARTBEAT
PARAM_VALUE = mav.MAVLINK_MSG_ID_PARAM_VALUE
SET_MODE = mav.MAVLINK_MSG_ID_SET_MODE  # 11, the command field of the older generations' ACK
TOO_FAST_TEXT = "Requested rate for message ID {} too fast. Increase SCHED_LOOP_RATE"

#: REQUEST_DATA_STREAM's addressable groups, by their rate parameter's name
GROUPS: dict[str, tuple[int, ...]] = {ardusub.STREAM_PARAM_NAMES[s]: ids for s, ids in ardusub.STREAM_GROUPS.items()}
GROUP_OF_STREAM: dict[int, str] = dict(ardusub.STREAM_PARAM_NAMES)
#: the order ArduPilot initialises them in (all_stream_entries), PARAMS last
INIT_ORDER = ("RAW_SENS", "EXT_STAT", "POSITION", "RC_CHAN", "RAW_CTRL", "EXTRA1", "EXTRA2", "EXTRA3", "PARAMS")
GROUP_NAMES = INIT_ORDER

#: MAVLink ids in ArduPilot's ap_message enum order (ap_message.h), those with a MAVLink message:
#: a bucket's messages go out in this order; an id here can be asked for by SET_MESSAGE_INTERVAL.
#: TERRAIN_REQUEST/REPORT stand where MSG_TERRAIN stood; the last two were appended later (their
#: exact place among the newest ids is not checked).
AP_MESSAGE_ORDER: tuple[int, ...] = tuple(getattr(mav, "MAVLINK_MSG_ID_" + n) for n in (
    "HEARTBEAT", "ATTITUDE", "ATTITUDE_QUATERNION", "GLOBAL_POSITION_INT", "SYS_STATUS", "POWER_STATUS",
    "MEMINFO", "NAV_CONTROLLER_OUTPUT", "MISSION_CURRENT", "VFR_HUD", "SERVO_OUTPUT_RAW", "RC_CHANNELS",
    "RC_CHANNELS_RAW", "RAW_IMU", "SCALED_IMU", "SCALED_IMU2", "SCALED_IMU3", "SCALED_PRESSURE",
    "SCALED_PRESSURE2", "SCALED_PRESSURE3", "GPS_RAW_INT", "GPS_RTK", "GPS2_RAW", "GPS2_RTK", "SYSTEM_TIME",
    "PARAM_VALUE", "FENCE_STATUS", "AHRS", "SIMSTATE", "SIM_STATE", "AHRS2", "WIND", "RANGEFINDER",
    "DISTANCE_SENSOR", "TERRAIN_REQUEST", "TERRAIN_REPORT", "OPTICAL_FLOW", "MAG_CAL_PROGRESS",
    "MAG_CAL_REPORT", "EKF_STATUS_REPORT", "LOCAL_POSITION_NED", "PID_TUNING", "VIBRATION", "RPM",
    "POSITION_TARGET_GLOBAL_INT", "POSITION_TARGET_LOCAL_NED", "ADSB_VEHICLE", "BATTERY_STATUS",
    "ESC_TELEMETRY_1_TO_4", "GPS_GLOBAL_ORIGIN", "HOME_POSITION", "NAMED_VALUE_FLOAT", "EXTENDED_SYS_STATE",
    "AUTOPILOT_VERSION", "MCU_STATUS", "GIMBAL_DEVICE_ATTITUDE_STATUS"))
_WIRE_RANK = {m: i for i, m in enumerate(AP_MESSAGE_ORDER)}

#: Sub's NAMED_VALUE_FLOAT burst (one MSG_NAMED_FLOAT), in order: the newest names, and the older
#: builds' (8th named StickMode, no RFTarget; which release changed it is not checked)
NAMED_FLOATS = ("CamTilt", "CamPan", "TetherTrn", "Lights1", "Lights2", "PilotGain", "InputHold", "RollPitch",
                "RFTarget")
NAMED_FLOATS_OLD = ("CamTilt", "CamPan", "TetherTrn", "Lights1", "Lights2", "PilotGain", "InputHold", "StickMode")

_SUB_RATES = {"RAW_SENS": 2, "EXT_STAT": 2, "RC_CHAN": 2, "RAW_CTRL": 0, "POSITION": 3, "EXTRA1": 10, "EXTRA2": 10,
              "EXTRA3": 3, "PARAMS": 0}


@dataclass(frozen=True)
class Generation:
    """What differs between firmware generations here."""
    name: str
    rates: Mapping[str, int]  # SRn_* defaults, Hz
    set_mode_acked: bool  # SET_MODE (the message) answered by COMMAND_ACK(command=11)
    denies_response_target: bool  # SET_MESSAGE_INTERVAL with param3 != 0 -> DENIED
    param_names: str  # "SR" (SRn_RAW_SENS, n from 0) or "MAV" (MAVn_RAW_SENS, n from 1)
    named_floats: tuple[str, ...]


GENERATIONS: dict[str, Generation] = {
    # 4.0-era Sub: every SRn_ default 0 (notes 1.2, verified)
    "4.0": Generation("4.0", dict.fromkeys(_SUB_RATES, 0), True, False, "SR", NAMED_FLOATS_OLD),
    # 4.1: SET_MODE still ACKed (verified in 4.2/4.3-era code); when Sub's 2/2/2/0/3/10/10/3 set first
    # shipped is NOT verified (notes 1.2): taken to be there; pass rates= (e.g. "4.0"'s) to change it
    "4.1": Generation("4.1", dict(_SUB_RATES), True, False, "SR", NAMED_FLOATS_OLD),
    # 4.7-dev (master, 2025)
    "4.7": Generation("4.7", dict(_SUB_RATES), False, True, "MAV", NAMED_FLOATS),
}


def set_mode_ack(generation: str, *, via_command: bool = False) -> int | None:
    """The ``command`` field of the COMMAND_ACK a mode change is answered with, or None when it
    gets none: the SET_MODE message (id 11) is ACKed with command 11 by the older generations and
    not at all by "4.7" (confirmation is HEARTBEAT.custom_mode); MAV_CMD_DO_SET_MODE (176) is always
    ACKed, like every COMMAND_LONG."""
    if via_command:
        return mav.MAV_CMD_DO_SET_MODE
    return SET_MODE if GENERATIONS[generation].set_mode_acked else None


@dataclass
class _Bucket:
    interval_ms: int = 0  # 0: free
    last: float = 0.0  # s, vehicle time
    ids: set[int] = field(default_factory=set)


@dataclass
class _Slot:  # a deferred message: HEARTBEAT, NEXT_PARAM
    interval_ms: int
    last: float


class Channel:
    """One MAVLink channel's streams, parameter download and slowdown (see the module docstring).

    Drive it on vehicle time: at each time ``t`` call :meth:`param_batch` then :meth:`due` (the
    firmware's order inside one ``update_send``), send what they return, and come back at
    :meth:`next_due`. Methods that change the schedule take ``t`` (default: the latest time seen).
    """

    def __init__(self, defaults_generation: str = "4.7", *, t0: float = 0.0, rates: Mapping[str, int] | None = None,
                 loop_rate_hz: int = LOOP_RATE_HZ, max_param_batch: int = PARAM_BATCH_MAX,
                 ignore_streamrate: bool = False):
        self.generation = GENERATIONS[defaults_generation]
        self.loop_period_us = 1_000_000 // loop_rate_hz
        self.max_param_batch = max_param_batch
        self.ignore_streamrate = ignore_streamrate  # MAVn_OPTIONS bit 2: REQUEST_DATA_STREAM ignored
        #: the SRn_* rates in RAM (Hz): REQUEST_DATA_STREAM changes them, not saved (Sub)
        self.rates: dict[str, int] = {**self.generation.rates, **(rates or {})}
        self.t = t0
        self.stream_slowdown_ms = 0  # RADIO_STATUS driven
        self.mission_upload = False  # a mission/fence/rally upload being received: another x4
        self.texts: list[tuple[int, str]] = []  # STATUSTEXTs (severity, text) for this channel
        self._buckets = [_Bucket() for _ in range(N_BUCKETS)]
        self._slots: dict[int, _Slot] = {HEARTBEAT: _Slot(0, t0), PARAM_VALUE: _Slot(0, t0)}
        self._param_next: int | None = None  # index of the next PARAM_VALUE of a list download
        self._param_count = 0
        #: PARAM_REQUEST_READs waiting for their reply: (index, asked by name)
        self._reads: deque[tuple[int, bool]] = deque()
        self.reads_dropped = 0
        self._group_of = {m: g for g, ids in GROUPS.items() for m in ids}
        self._group_of.update({m: "PARAMS" for m in ardusub.PARAMS_GROUP})
        for group in INIT_ORDER:  # initialise_message_intervals_from_streamrates
            self._init_group(group)
        self._set_interval_ms(HEARTBEAT, HEARTBEAT_INTERVAL_MS)

    # --- the schedule ------------------------------------------------------------------------
    def _now(self, t: float | None) -> float:
        if t is not None:
            self.t = max(self.t, t)
        return self.t

    def interval_for_group(self, group: str) -> int:
        """ms between a group's messages at its current rate; 0: off."""
        rate = self.rates[group]
        if rate <= 0:
            return 0
        return min(1000 // int(rate), MAX_INTERVAL_MS)  # > 1000 Hz truncates to 0: off, as ArduPilot

    def _members(self, group: str) -> tuple[int, ...]:
        return ardusub.PARAMS_GROUP if group == "PARAMS" else GROUPS[group]

    def _init_group(self, group: str) -> None:
        ms = self.interval_for_group(group)
        for msg_id in self._members(group):
            self._set_interval_ms(msg_id, ms)

    def _cap(self, ms: int) -> int:
        """At most 80 % of the main loop rate (400 Hz: 3 ms)."""
        if ms != 0 and ms * 800 < self.loop_period_us:
            return self.loop_period_us // 800
        return ms

    def _set_interval_ms(self, msg_id: int, ms: int) -> bool:
        if msg_id == PARAM_VALUE:  # parameters always stream: a vehicle stays recoverable
            ms = PARAM_SLOT_DEFAULT_MS if ms == 0 else min(ms, 1000)
        ms = self._cap(int(ms))
        if msg_id in self._slots:
            self._slots[msg_id] = _Slot(ms, self.t)
            return True
        holder = next((i for i, b in enumerate(self._buckets) if b.interval_ms and msg_id in b.ids), None)
        used = [i for i, b in enumerate(self._buckets) if b.interval_ms]
        closest = min(used, key=lambda i: abs(self._buckets[i].interval_ms - ms), default=None)
        exact = closest is not None and self._buckets[closest].interval_ms == ms
        empty = next((i for i, b in enumerate(self._buckets) if not b.interval_ms), None)
        if holder is None and ms == 0:
            return True
        if holder is not None:
            if ms == 0 or not (exact and holder == closest):
                self._remove(holder, msg_id)
            if ms == 0 or (exact and holder == closest):
                return True
            if empty is None and not self._buckets[holder].ids:
                empty = holder
        if closest is None and empty is None:
            return False
        if not exact and empty is not None:  # a new bucket for this interval, its grid from now
            self._buckets[empty] = _Bucket(ms, self.t, set())
            closest = empty
        self._buckets[closest].ids.add(msg_id)
        return True

    def _remove(self, i: int, msg_id: int) -> None:
        b = self._buckets[i]
        b.ids.discard(msg_id)
        if not b.ids:
            self._buckets[i] = _Bucket()

    def slowdown_factor(self) -> int:
        f = 1
        if self._param_next is not None:
            f *= SLOWDOWN_FACTOR
        if self.mission_upload:
            f *= SLOWDOWN_FACTOR
        return f

    def _reschedule_ms(self, b: _Bucket) -> float:
        return min((b.interval_ms + self.stream_slowdown_ms) * self.slowdown_factor(), MAX_INTERVAL_MS)

    @staticmethod
    def _rearm(last: float, interval_ms: float, t: float) -> float:
        """On a grid of the (slowed) interval, as ArduPilot keeps its streams "on a regular clock";
        a slot missed is not caught up. (ArduPilot resets to now only when more than one interval
        behind, so one exactly one interval late is sent twice; the vehicle's grid, kept here,
        resets at one interval.)"""
        nxt = last + interval_ms / 1000.0
        return t if t - nxt >= interval_ms / 1000.0 - 1e-9 else nxt

    def due(self, t: float) -> list[int]:
        """The messages to send at vehicle time ``t`` (HEARTBEAT first, then each due bucket in
        wire order), advancing their grids and applying the slowdown. PARAM_VALUE is
        :meth:`param_batch`'s."""
        t = self._now(t)
        out: list[int] = []
        hb = self._slots[HEARTBEAT]
        if hb.interval_ms and t + 1e-9 >= hb.last + hb.interval_ms / 1000.0:
            out.append(HEARTBEAT)
            hb.last = self._rearm(hb.last, hb.interval_ms, t)
        ready = [(b.last + self._reschedule_ms(b) / 1000.0, i) for i, b in enumerate(self._buckets)
                 if b.interval_ms and t + 1e-9 >= b.last + self._reschedule_ms(b) / 1000.0]
        for _, i in sorted(ready):
            b = self._buckets[i]
            out.extend(sorted(b.ids, key=lambda m: (_WIRE_RANK.get(m, len(_WIRE_RANK)), m)))
            b.last = self._rearm(b.last, self._reschedule_ms(b), t)
        return out

    def next_due(self) -> float:
        """The vehicle time of the next message (or parameter batch); ``math.inf`` if none."""
        times = [b.last + self._reschedule_ms(b) / 1000.0 for b in self._buckets if b.interval_ms]
        hb = self._slots[HEARTBEAT]
        if hb.interval_ms:
            times.append(hb.last + hb.interval_ms / 1000.0)
        if self._param_next is not None or self._reads:
            times.append(self._param_slot_due())
        return max(self.t, min(times, default=math.inf))

    def interval_ms(self, msg_id: int) -> int:
        """The message's base interval (ms, before any slowdown); 0: not streaming."""
        if msg_id in self._slots:
            return self._slots[msg_id].interval_ms
        return next((b.interval_ms for b in self._buckets if b.interval_ms and msg_id in b.ids), 0)

    # --- REQUEST_DATA_STREAM and MAV_CMD_SET/GET_MESSAGE_INTERVAL -----------------------------
    def request_data_stream(self, stream_id: int, rate_hz: int, start_stop: int, t: float | None = None) -> None:
        """REQUEST_DATA_STREAM: the group's rate set in RAM (not saved), every message of it
        re-timed (wiping earlier SET_MESSAGE_INTERVALs for them). ALL (0) sets every group but
        PARAMS; start_stop 0 stops, 1 starts, anything else (and an unknown stream id) is ignored.
        Nothing is answered."""
        self._now(t)
        if self.ignore_streamrate:
            return
        if start_stop == 0:
            freq = 0
        elif start_stop == 1:
            freq = int(rate_hz)
        else:
            return
        if stream_id == mav.MAV_DATA_STREAM_ALL:
            groups = [g for g in INIT_ORDER if g != "PARAMS"]
        elif stream_id in GROUP_OF_STREAM:
            groups = [GROUP_OF_STREAM[stream_id]]
        else:
            return
        for g in groups:
            self.rates[g] = freq
            self._init_group(g)

    def default_interval_ms(self, msg_id: int) -> int:
        """SET_MESSAGE_INTERVAL's 0: HEARTBEAT 1000 ms, else the *current* rate of the message's group
        (a message in no group: 0, off)."""
        if msg_id == HEARTBEAT:
            return HEARTBEAT_INTERVAL_MS
        group = self._group_of.get(msg_id)
        return self.interval_for_group(group) if group else 0

    def set_message_interval(self, msg_id: int, interval_us: float, response_target: float = 0.0,
                             t: float | None = None) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL (param1 ``msg_id``, param2 ``interval_us``, param3
        ``response_target``): the MAV_RESULT to ACK with. −1 stops, 0 restores the group's current
        rate, other negatives are DENIED, < 1000 µs is 1 ms, > 60 s is 60 s; an interval faster than
        the loop allows (< 3 ms at 400 Hz) is DENIED with a STATUSTEXT (in :attr:`texts`)."""
        self._now(t)
        if self.generation.denies_response_target and response_target != 0:
            return mav.MAV_RESULT_DENIED
        if msg_id not in _WIRE_RANK:
            return mav.MAV_RESULT_DENIED  # no ap_message for it
        if interval_us == 0:
            ms = self.default_interval_ms(msg_id)
        elif interval_us == -1:
            ms = 0
        elif interval_us < 0:
            return mav.MAV_RESULT_DENIED
        elif interval_us < 1000:
            ms = 1
        elif interval_us > MAX_INTERVAL_MS * 1000:
            ms = MAX_INTERVAL_MS
        else:
            ms = int(interval_us // 1000)
        if self._cap(ms) > ms:
            self.texts.append((mav.MAV_SEVERITY_WARNING, TOO_FAST_TEXT.format(msg_id)))  # severity not checked
            return mav.MAV_RESULT_DENIED
        return mav.MAV_RESULT_ACCEPTED if self._set_interval_ms(msg_id, ms) else mav.MAV_RESULT_FAILED

    def message_interval_us(self, msg_id: int) -> int:
        """MESSAGE_INTERVAL.interval_us for MAV_CMD_GET_MESSAGE_INTERVAL: −1 not streaming, 0 unknown."""
        if msg_id not in _WIRE_RANK:
            return 0
        ms = self.interval_ms(msg_id)
        return ms * 1000 if ms else -1

    def radio_status(self, txbuf: int) -> None:
        """RADIO_STATUS.txbuf (% free) adjusting the added per-bucket delay, as ArduPilot does."""
        s = self.stream_slowdown_ms
        if txbuf < 20 and s < 2000:
            s += 60
        elif txbuf < 50 and s < 2000:
            s += 20
        elif txbuf > 95 and s > 200:
            s -= 40
        elif txbuf > 90 and s != 0:
            s = s - 20 if s > 20 else 0
        self.stream_slowdown_ms = s

    # --- parameters ----------------------------------------------------------------------------
    def start_param_list(self, n_params: int, banner: Iterable[str] = (), t: float | None = None
                         ) -> list[tuple[int, str]]:
        """PARAM_REQUEST_LIST: the banner STATUSTEXTs (severity INFO, the vehicle's texts, in its
        order) to send now on this channel only; then the list goes out through :meth:`param_batch`
        from index 0 (a list already under way starts over). Streams slow ×4 until it ends."""
        self._now(t)
        self._param_slot_due()  # the slot keeps its own grid while idle
        self._param_next = 0 if n_params > 0 else None
        self._param_count = n_params
        return [(mav.MAV_SEVERITY_INFO, text) for text in banner]

    @property
    def param_list_running(self) -> bool:
        return self._param_next is not None

    def _param_slot_due(self) -> float:
        slot = self._slots[PARAM_VALUE]
        step = slot.interval_ms / 1000.0
        if self._param_next is None and not self._reads and step > 0 and self.t - slot.last >= step:
            slot.last += math.floor((self.t - slot.last) / step + 1e-9) * step  # idle ticks, on the grid
        return slot.last + step

    def param_batch(self, t: float) -> list[tuple[int, bool]]:
        """The PARAM_VALUEs to send at vehicle time ``t``, as (parameter index, asked by name):
        at each NEXT_PARAM slot (100 ms at Sub's SRn_PARAMS 0) at most ``max_param_batch`` (5),
        the replies to reads first (GCS_MAVLINK::send_parameter_async_replies), then the list
        download's next indices in what is left (GCS_MAVLINK::queued_param_send)."""
        t = self._now(t)
        slot = self._slots[PARAM_VALUE]
        if t + 1e-9 < self._param_slot_due():
            return []
        slot.last = self._rearm(slot.last, slot.interval_ms, t)
        out = [self._reads.popleft() for _ in range(min(self.max_param_batch, len(self._reads)))]
        if self._param_next is None or len(out) >= self.max_param_batch:
            return out
        first = self._param_next
        last = min(first + self.max_param_batch - len(out), self._param_count)
        self._param_next = None if last >= self._param_count else last
        return out + [(i, False) for i in range(first, last)]

    def param_read(self, index: int | None, n_params: int, *, by_name: bool = False, t: float | None = None) -> bool:
        """PARAM_REQUEST_READ: queued for the next slots (:meth:`param_batch`), or dropped when
        the firmware's queues are full (GCS_MAVLINK::handle_param_request_read: "we can't process
        this right now, drop it") or the parameter does not exist (no reply at all).
        Pass the index the name resolves to (None if it does not) when ``by_name``."""
        self._now(t)
        if len(self._reads) >= PARAM_REQUESTS_MAX + PARAM_REPLIES_MAX:
            self.reads_dropped += 1
            return False
        if index is None or not 0 <= index < n_params:
            return False
        self._param_slot_due()  # an idle slot keeps its grid
        self._reads.append((index, by_name))
        return True

    # --- names -------------------------------------------------------------------------------
    def stream_params(self, channel_index: int = 0) -> dict[str, int]:
        """The rate parameters as read back (RAM values): SR0_EXTRA1... (≤4.6) or MAV1_EXTRA1... (4.7)."""
        if self.generation.param_names == "MAV":
            prefix = f"MAV{channel_index + 1}_"
        else:
            prefix = f"SR{channel_index}_"
        return {prefix + g: int(self.rates[g]) for g in INIT_ORDER}

    def set_mode_ack(self, *, via_command: bool = False) -> int | None:
        """:func:`set_mode_ack` for this channel's generation."""
        return set_mode_ack(self.generation.name, via_command=via_command)

    def pop_texts(self) -> list[tuple[int, str]]:
        out, self.texts = self.texts, []
        return out
