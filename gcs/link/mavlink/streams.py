"""The vehicle's streams as they arrive, and the station's rates kept in force.

Behind a router (BlueOS's mavlink-router, MAVProxy) every ground station talks to the same
autopilot channel, and ArduPilot keeps one set of message intervals per channel: whatever rate
another client asks for (Cockpit's ATTITUDE at 16 Hz when it connects, MAVProxy's
``REQUEST_DATA_STREAM`` for every group at 4 Hz on connect and every 15 s after) is the rate every
client gets. So the station never trusts the rate it asked for: :class:`StreamWatch` measures the
interval of each stream it needs from the arrivals, asks for its rate again when a stream runs
slower or faster than asked (after :data:`REASSERT_AFTER_S`, then with a doubling back-off while
the override keeps coming back), and raises an alarm when it has had to do so
:data:`OVERRIDE_ALARM_COUNT` times within :data:`OVERRIDE_WINDOW_S`.

``sample_period_s`` is what the link-lost timeout follows: the longest of the last few ATTITUDE
intervals, never below the control period (the documented floor), so a stream slowed by someone
else stretches the timeout instead of being called a lost link every period.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from gcs.link.mavlink.conventions import mav

#: intervals kept per stream (the observed period is over these)
KEEP = 8
#: a stream whose mean interval is off the asked one by more than this fraction is overridden
TOLERANCE = 0.25
#: how long a stream's measured rate must be off before the station asks again
REASSERT_AFTER_S = 0.3
#: a stream silent this many of its asked periods is asked for again at once
SILENT_PERIODS = 2.5
#: a silence this long (in asked periods) is an override, not packet loss
CONFIRM_SILENT_PERIODS = 4.0
#: a stream the loop flies on, silent this many asked periods, is asked for one message at once
NUDGE_PERIODS = 2.0
BACKOFF_MAX_S = 8.0
OVERRIDE_WINDOW_S = 60.0
OVERRIDE_ALARM_COUNT = 3
#: the observed period that stretches the link timeout is capped: beyond it the link is lost anyway
PERIOD_CAP_S = 1.0
#: the shortest interval ArduSub grants (``cap_message_interval`` at its 400 Hz loop: 3 ms)
MIN_INTERVAL_S = 0.003


@dataclass
class _Stream:
    want_hz: float
    arrivals: deque[float] = field(default_factory=lambda: deque(maxlen=KEEP + 1))
    off_since: float | None = None
    next_try: float = -math.inf
    backoff_s: float = REASSERT_AFTER_S
    reasserts: int = 0
    judged_from: float = -math.inf  # its rate is judged on arrivals after this (a pause, a re-assertion)
    on_since: float | None = None  # on its rate since
    nudged_at: float = -math.inf  # one message last asked for (nudges())
    nudges: int = 0


class StreamWatch:
    """Measured intervals of the streams the station asked for; which to ask for again."""

    def __init__(self, want: dict[int, float], floor_period_s: float) -> None:
        self.floor_period_s = floor_period_s
        self.streams = {msg_id: _Stream(hz) for msg_id, hz in want.items()}
        self.overrides: deque[tuple[float, int]] = deque()  # (when, message id) of each re-assertion
        self.total_overrides = 0
        self.boost = 1.0  # how much faster than wanted the station asks (boosted())

    def arrived(self, msg_id: int, now: float) -> None:
        s = self.streams.get(msg_id)
        if s is not None:
            s.arrivals.append(now)

    def interval_s(self, msg_id: int, *, judged: bool = False) -> float | None:
        """Mean interval of the last KEEP arrivals of a stream (None with fewer than two);
        ``judged``: only those since the stream was last re-asserted or paused."""
        s = self.streams[msg_id]
        a = list(s.arrivals)  # a snapshot: the reader thread appends while the status reads
        if judged:
            a = [t for t in a if t > s.judged_from]
        return (a[-1] - a[0]) / (len(a) - 1) if len(a) >= 2 else None

    def sample_period_s(self) -> float:
        """What the link-lost timeout counts periods of: the longest of the last KEEP ATTITUDE
        intervals (a gap still in progress does not stretch its own timeout), floored at the
        control period and capped at PERIOD_CAP_S."""
        s = self.streams.get(mav.MAVLINK_MSG_ID_ATTITUDE)
        if s is None or len(s.arrivals) < 2:
            return self.floor_period_s
        a = list(s.arrivals)
        longest = max(b - a_ for a_, b in zip(a, a[1:], strict=False))
        return min(PERIOD_CAP_S, max(self.floor_period_s, longest))

    def boosted(self, factor: float, now: float) -> None:
        """The station now asks for every stream ``factor`` times faster than it wants it, to
        make up for the vehicle's own slowdown (another client's parameter download): the rates
        arriving are still judged against the wanted ones, measured afresh from now."""
        self.boost = factor
        for s in self.streams.values():
            s.off_since = None
            s.judged_from = now

    def ask_hz(self, msg_id: int) -> float:
        """The rate to ask the vehicle for: the wanted one, times the boost in force, within the
        firmware's fastest interval."""
        return min(self.streams[msg_id].want_hz * self.boost, 1.0 / MIN_INTERVAL_S)

    def nudges(self, now: float, ids: Iterable[int]) -> list[int]:
        """Of the streams ``ids`` (the ones the loop flies on), those silent for NUDGE_PERIODS of
        their asked period: the link asks the vehicle for one of each at once
        (``MAV_CMD_REQUEST_MESSAGE``, which ArduPilot sends in its next pass without touching the
        stream's interval). A stream slowed by someone else thus keeps a sample arriving within
        the link timeout (3 periods, less half a period) until its rate is asked back; a new
        interval's first message would come only one interval after it is asked for."""
        out = []
        for msg_id in ids:
            s = self.streams.get(msg_id)
            if s is None or not s.arrivals:
                continue
            want = 1.0 / s.want_hz
            since = max(s.arrivals[-1], s.nudged_at)
            if now - since > NUDGE_PERIODS * want:
                s.nudged_at = now
                s.nudges += 1
                out.append(msg_id)
        return out

    def due(self, now: float) -> list[int]:
        """The streams to ask for again now, each at most once per back-off:

        * **silent** for SILENT_PERIODS of its asked period: at once. Another client's slower
          rate shows first as a silence, and a silence costs the link its samples (the pressure
          goes stale after three periods), so it is not waited on; a lost packet or two costs one
          command that asks for the rate the stream already has.
        * **off its rate** (the mean of the kept intervals more than TOLERANCE from the asked
          one) for REASSERT_AFTER_S.

        A re-assertion counts as an override (for the alarm) when the rate was measured off or
        the silence lasted CONFIRM_SILENT_PERIODS, more than packet loss makes."""
        out = []
        for msg_id, s in self.streams.items():
            want = 1.0 / s.want_hz
            mean = self.interval_s(msg_id, judged=True)
            fresh = sum(1 for t in s.arrivals if t > s.judged_from)
            last = s.arrivals[-1] if s.arrivals else None
            quiet = -math.inf if last is None else now - max(last, s.judged_from)
            silent = quiet > SILENT_PERIODS * want
            rate_off = mean is not None and fresh > KEEP // 2 and abs(mean - want) > TOLERANCE * want
            if not (silent or rate_off):
                s.off_since = None
                if s.on_since is None:
                    s.on_since = now
                elif now - s.on_since > BACKOFF_MAX_S:
                    s.backoff_s = REASSERT_AFTER_S  # it held: the next override starts afresh
                continue
            s.on_since = None
            if s.off_since is None:
                s.off_since = now
            if (silent or now - s.off_since >= REASSERT_AFTER_S) and now >= s.next_try:
                s.next_try = now + s.backoff_s
                s.backoff_s = min(BACKOFF_MAX_S, 2.0 * s.backoff_s)
                s.reasserts += 1
                s.judged_from = now  # judge the rate afresh from the answer on
                self.total_overrides += 1
                if rate_off or quiet > CONFIRM_SILENT_PERIODS * want:
                    self.overrides.append((now, msg_id))
                out.append(msg_id)
        while self.overrides and now - self.overrides[0][0] > OVERRIDE_WINDOW_S:
            self.overrides.popleft()
        return out

    def overridden(self) -> str | None:
        """The alarm's message while another client keeps changing the station's rates."""
        if len(self.overrides) < OVERRIDE_ALARM_COUNT:
            return None
        names = sorted({mav.mavlink_map[m].msgname if m in mav.mavlink_map else str(m) for _, m in self.overrides})
        return (f"another client keeps changing the vehicle's stream rates ({', '.join(names)}): asked again "
                f"{len(self.overrides)} times in {OVERRIDE_WINDOW_S:g} s; every ground station behind the "
                "router shares them (set the other station's stream rates to leave them alone)")

    def view(self) -> dict[str, dict[str, Any]]:
        out = {}
        for msg_id, s in self.streams.items():
            name = mav.mavlink_map[msg_id].msgname if msg_id in mav.mavlink_map else str(msg_id)
            iv = self.interval_s(msg_id)
            out[name] = {"asked_hz": s.want_hz, "measured_hz": None if not iv else round(1.0 / iv, 2),
                         "reasserted": s.reasserts, "nudged": s.nudges}
        return out
