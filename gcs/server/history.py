"""What the dashboard's charts draw, kept by the server: the last minutes of live telemetry, and
any stretch of a recorded dive, as columns at the charts' rate.

A dashboard that opens (a reload, a second observer) has only the samples that reach it from
then on; without a history kept here its charts would start empty and take a whole window to
fill. :class:`LiveHistory` keeps what the charts need of every live sample the server process
receives, fed from the bus (the server's copy of the telemetry, never the control loop), and
bounded whatever the loop rate: the longest chart window (:data:`HISTORY_S`) at the chart rate
(:data:`CHART_RATE_HZ`), 6,000 rows of seventeen values. A replayed dive needs no copy: its file is
read (:func:`dive_rows`), with the same decimation and the same columns.

Decimation keeps the first sample of each time bucket (``floor(t / step)``), so a loop at 50 Hz
gives exactly 20 rows a second on average, and the buckets do not drift with the loop's period.
Times: live rows carry the vehicle time ``t`` (seconds since the control process started);
rows of a dive carry dive time (seconds since the dive's first sample), the replay's position.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections import deque
from collections.abc import Callable, Iterable
from typing import Any

from gcs.recording.reader import DiveReader
from gcs.shared.telemetry import FIELDS, TelemetrySample

#: The telemetry fields the charts plot (web/js/telemetry.js COLUMNS, thrust as one list), and
#: the states that say whether a reference and its error act (web/js/acting.js).
CHART_FIELDS = ("depth_m", "depth_ref_m", "depth_err_m", "yaw_deg", "yaw_ref_deg", "yaw_err_deg",
                "tau_heave_n", "tau_yaw_nm", "thrust_n", "armed", "auto_depth", "auto_heading")
#: The longest chart window (web/js/charts.js WINDOWS_S) and the rate the history is kept at:
#: the charts redraw at most 20 times a second, and 20 Hz is the default loop rate.
HISTORY_S = 300.0
CHART_RATE_HZ = 20.0

Row = tuple[Any, ...]  # (time, *CHART_FIELDS values)


class Buckets:
    """Keeps the first time of each bucket ``[k * step, (k + 1) * step)``."""

    def __init__(self, step: float):
        self.step = step
        self._last: int | None = None

    def keep(self, t: float) -> bool:
        b = math.floor(t / self.step + 1e-6)  # a tick at 0.1 s may read 0.09999999999999999
        if self._last is not None and b <= self._last:
            return False
        self._last = b
        return True


def _clean(v: Any) -> Any:
    """JSON carries no NaN: an unknown value is null, as in the telemetry."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    return v


def row(t: float, get: Callable[[str], Any]) -> Row:
    """One chart row at time ``t`` from a sample's field getter (attributes or dict keys)."""
    return (t, *(_clean(get(name)) for name in CHART_FIELDS))


def columns(rows: Iterable[Row]) -> dict[str, list]:
    """Rows as the answer's columns: ``t`` then each field (``thrust_n`` a list per row)."""
    names = ("t", *CHART_FIELDS)
    cols: dict[str, list] = {n: [] for n in names}
    for r in rows:
        for n, v in zip(names, r, strict=True):
            cols[n].append(v)
    return cols


def units() -> dict[str, str]:
    """Each column's unit, from the one definition of the telemetry (gcs.shared.telemetry)."""
    return {"t": "s", **{n: FIELDS[n][0] for n in CHART_FIELDS}}


class LiveHistory:
    """The last ``seconds`` of live telemetry at ``rate_hz`` at most, on the server's event loop."""

    def __init__(self, seconds: float = HISTORY_S, rate_hz: float = CHART_RATE_HZ):
        self.seconds = seconds
        self.rate_hz = rate_hz
        self._rows: deque[Row] = deque(maxlen=int(round(seconds * rate_hz)) + 1)
        self._buckets = Buckets(1.0 / rate_hz)

    def on_telemetry(self, tel: TelemetrySample) -> None:
        """A bus subscriber (topic telemetry): costs one division on most ticks."""
        if self._rows and tel.t < self._rows[-1][0]:  # a new control process: its time starts again
            self._rows.clear()
            self._buckets = Buckets(1.0 / self.rate_hz)
        if self._buckets.keep(tel.t):
            self._rows.append(row(tel.t, lambda name: getattr(tel, name)))

    def rows(self, seconds: float) -> list[Row]:
        """The rows of the last ``seconds`` of vehicle time before the newest, oldest first (a
        copy: the caller may build its answer in another thread)."""
        rows = list(self._rows)
        if not rows:
            return []
        i = bisect.bisect_left(rows, rows[-1][0] - seconds - 1e-9, key=lambda r: r[0])
        return rows[i:]


def dive_rows(reader: DiveReader, from_s: float, to_s: float, step: float) -> list[Row]:
    """The dive between ``from_s`` and ``to_s`` (dive time), the first sample of each ``step``,
    and the last sample at or before ``to_s`` always (the replay's position). Only the kept
    samples are decoded."""
    buckets = Buckets(step)
    out: list[Row] = []
    start = reader.at(from_s)
    last = None
    for s in itertools.chain([start], reader.after(start)):
        ts = reader.time_s(s)
        if ts > to_s + 1e-9:
            break
        if ts < from_s - 1e-9:
            continue
        if buckets.keep(ts):
            out.append(row(ts, s.data().get))
            last = None
        else:
            last = s
    if last is not None:
        out.append(row(reader.time_s(last), last.data().get))
    return out
