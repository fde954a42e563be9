"""REST API v1 for what the charts draw at once: the live history and a replayed dive's stretch.

    GET /api/v1/telemetry/history?seconds=30        the last 30 s of live telemetry (1 to 300 s)
    GET /api/v1/replay/overview?points=1500         the dive on show, whole, in at most ~1500 rows
                              &from_s=12&to_s=42    or only that stretch of it (dive time, s)

Both answer ``{time_base, rate_hz | step_s, units, columns: {t, depth_m, ..., thrust_n}}`` with
the rows oldest first (:mod:`gcs.server.history`). The live history's ``t`` is vehicle time
(``time_base: "vehicle"``), the time the live charts are drawn in; a dive's is dive time
(``time_base: "dive"``), the replay's position. The history is live even during a replay, as
``GET /api/v1/telemetry`` is. Same access as the telemetry: any token may read them.

A parameter that is not a number in its range is refused with 422 naming it, the value and the
range. The dive is read with a reader of its own in a worker thread (the replay's reader belongs
to its thread), from the file's own check of the moment: a dive just finished is replaced by its
compacted copy seconds later (gcs.recording.writer), so the chunk table the replay opened with
may describe bytes that are no longer there. The checks and the whole-dive overviews (asked
for on every entry into a replay) are cached by file, size and modification time.
"""

from __future__ import annotations

import asyncio
import json
import math
from collections import OrderedDict

from fastapi import FastAPI, HTTPException, Response

from gcs.recording.reader import DiveReader
from gcs.recording.scan import inspect
from gcs.server.history import HISTORY_S, columns, dive_rows, units
from sim.errors import RangeError

#: Rows of a dive's answer: 2 (its ends) to 12,000 (the longest window at 40 Hz).
POINTS_RANGE = (2, 12_000)
#: Dive files whose check and whole-dive overview are kept.
OVERVIEW_CACHE = 4


def number_in(field: str, raw: str, lo: float, hi: float, unit: str = "", *, integer: bool = False) -> float:
    """``raw`` (a query parameter) as a number in [lo, hi], or RangeError naming all three."""
    allowed = f"[{lo:g}, {hi:g}]{' ' + unit if unit else ''}" + (" (an integer)" if integer else "")
    try:
        v = float(raw)
    except ValueError:
        v = math.nan
    if not math.isfinite(v) or not lo <= v <= hi or (integer and v != int(v)):
        raise RangeError(field, raw, allowed, f"{field} = {raw!r} is not a number in the allowed range {allowed}")
    return v


class _Cache(OrderedDict):
    """The last few values by key."""

    def __init__(self, size: int):
        super().__init__()
        self.size = size

    def put(self, key, value):
        self[key] = value
        while len(self) > self.size:
            self.popitem(last=False)
        return value


def install(app: FastAPI, station) -> None:
    overviews = _Cache(OVERVIEW_CACHE)
    checks = _Cache(OVERVIEW_CACHE)

    @app.get("/api/v1/telemetry/history")
    async def telemetry_history(seconds: str = "60"):
        """The last ``seconds`` of live telemetry, decimated to the charts' rate (1 to 300 s)."""
        s = number_in("seconds", seconds, 1, HISTORY_S, "s")
        h = station.history
        rows = h.rows(s)  # a copy, taken on the event loop where the bus appends
        return await _answer({"time_base": "vehicle", "seconds": s, "rate_hz": h.rate_hz}, rows)

    @app.get("/api/v1/replay/overview", responses={409: {"description": "the station is live"}})
    async def replay_overview(points: str = "1500", from_s: str | None = None, to_s: str | None = None):
        """The dive on show between ``from_s`` and ``to_s`` (default: all of it) in about
        ``points`` rows: the first sample of each (to_s - from_s) / points seconds, and the last
        sample at or before ``to_s``."""
        session = station.replay
        if session is None:
            raise HTTPException(409, "the station is live: no dive on show (POST /api/v1/replay first)")
        dur = session.reader.duration_s
        n = int(number_in("points", points, *POINTS_RANGE, integer=True))
        a = 0.0 if from_s is None else number_in("from_s", from_s, 0.0, dur, "s")
        b = dur if to_s is None else number_in("to_s", to_s, 0.0, dur, "s")
        if b < a or (b == a and dur > 0):
            field, raw = ("to_s", to_s) if to_s is not None else ("from_s", from_s)
            allowed = f"from_s < to_s, both in [0, {dur:g}] s"
            raise RangeError(field, raw, allowed, f"{field} = {raw!r} is outside the allowed range {allowed}: "
                                                  f"the stretch asked for is from_s = {a:g} s to to_s = {b:g} s")
        step = (b - a) / n or 1.0  # a dive of one sample lasts 0 s
        whole = from_s is None and to_s is None
        path = session.reader.path
        st = path.stat()
        file_key = (str(path), st.st_size, st.st_mtime_ns)
        rows = overviews.get((file_key, n)) if whole else None
        if rows is None:
            check = checks.get(file_key) or checks.put(file_key, await asyncio.to_thread(inspect, path))
            rows = await asyncio.to_thread(_read, path, check, a, b, step)
            if whole:
                overviews.put((file_key, n), rows)
        return await _answer({"time_base": "dive", "recording": session.recording, "duration_s": dur,
                              "from_s": a, "to_s": b, "step_s": step}, rows)


async def _answer(head: dict, rows: list) -> Response:
    """The answer, its JSON written in a worker thread: 6,000 rows through FastAPI's encoder
    would hold the event loop for 0.1 s (JSON straight from the columns: 25 ms, elsewhere)."""
    def text() -> str:
        return json.dumps({**head, "units": units(), "columns": columns(rows)}, allow_nan=False)

    return Response(await asyncio.to_thread(text), media_type="application/json")


def _read(path, check, a: float, b: float, step: float) -> list:
    reader = DiveReader(path, check)
    try:
        return dive_rows(reader, a, b, step)
    finally:
        reader.close()
