"""Replay: a recorded dive shown in the dashboard and the 3D view in place of live telemetry.

The live loop is not touched: it keeps ticking, controlling and recording. What changes is what
the station *shows*: while a replay session is on show (``ReplayController.session``), the
station stops handing live samples to the websocket hub and the 3D view, and a
:class:`ReplaySession` hands them recorded ones instead, each marked ``"mode": "replay"`` in the
websocket envelope and with a ``replay`` object (dive id, position, duration, playing, speed)
inside ``data``. Commands are refused meanwhile (the veto is in gcs.server.station.Station.gate),
except disarm, which must always work.

A session paces itself on a ``dive-replay`` thread: the position advances with the wall clock
times the speed, and every recorded sample up to it is shown, so at 16x every sample still
reaches the charts. Decoding happens on that thread; the event loop only receives finished text
through ``call_soon_threadsafe``. Opening a file (about 0.15 s for a one-hour dive) runs in a
worker thread, never on the event loop that also runs the control loop.

Positions are dive time: seconds since the dive's first sample, in vehicle time. ``seek(x)``
shows the last sample at or before ``x``; ``step(n)`` moves exactly ``n`` samples and pauses.

Damage. The reader only reads chunks that check out (gcs.recording.reader), so playing or
seeking across a damaged region skips it; each crossing is reported once to ``on_event``
(``replay_gap``, and the state's ``notice``). Anything that still goes wrong on the replay
thread ends the replay: it pauses, ``error`` in the state says why (the dashboard's banner shows
it), and ``on_event`` gets a ``replay_failed`` event; the session stays open at its last sample.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import threading
import time
from collections.abc import Callable
from pathlib import Path

from gcs.recording.reader import DiveReader, Sample
from gcs.recording.scan import describe
from gcs.shared import bus
from sim.errors import RangeError

SPEED_RANGE = (0.25, 16.0)
STEP_RANGE = (-1000, 1000)
#: Most samples shown in one go when the thread falls behind (keeps controls responsive).
BURST = 400


def check_speed(v) -> float:
    lo, hi = SPEED_RANGE
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
        raise RangeError("speed", v, f"[{lo}, {hi}]")
    return float(v)


class NotReplaying(RuntimeError):
    pass


class ReplayFailed(RuntimeError):
    """A control could not be carried out because the dive file let the replay down."""


class ReplaySession:
    """Plays one dive file. ``show(session, sample, data, rewound)`` receives each sample to
    display, on the caller's or the session's thread with the session lock held; it must be
    quick and must not call back into the session. ``rewound`` says the position moved back.
    ``clock`` is the wall clock the dive is played against (a stepped one in the tests)."""

    def __init__(self, reader: DiveReader, recording: str, show: Callable[..., None], *,
                 replay_only: bool = False, on_event: Callable[[str, str, str], None] | None = None,
                 clock: Callable[[], float] = time.monotonic):
        self.reader = reader
        self.clock = clock
        self.on_event = on_event or (lambda code, severity, message: None)
        #: why the replay thread stopped (None while it works)
        self.error: str | None = None
        #: the last damaged region skipped, for the banner
        self.notice: str | None = None
        self._told: set[int] = set()  # gaps already reported
        reader.on_damage = lambda gap: self._tell_gap(gap)
        self.recording = recording
        self.replay_only = replay_only
        self._show = show
        self._cv = threading.Condition()
        self.playing = False
        self.speed = 1.0
        self._cur = reader.first
        self._it = None
        self._next: Sample | None = None
        self._base_time = 0.0  # dive time at _base_wall while playing
        self._base_wall = 0.0
        self._closed = False
        self._cur_data = self._cur.data()
        self._rewind_forward()
        self._thread = threading.Thread(target=self._run, name="dive-replay", daemon=True)
        self._thread.start()

    # --- state ---------------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return self.reader.time_s(self._cur)

    def state(self) -> dict:
        """Read without the lock: the status is built on the event loop, which must never wait
        for the replay thread (a field may be one sample newer than another, nothing worse)."""
        return self._state()

    def _state(self) -> dict:
        d = self._cur_data
        return {
            "recording": self.recording,
            "file": self.reader.path.name,
            "playing": self.playing,
            "speed": self.speed,
            "time_s": self.time_s,
            "duration_s": self.reader.duration_s,
            "t": d.get("t"),
            "seq": d.get("seq"),
            "samples": self.reader.count,
            "ended": self._next is None,
            "replay_only": self.replay_only,
            "speed_range": list(SPEED_RANGE),
            "error": self.error,
            "notice": self.notice,
            "damaged": self.reader.damaged,
            "gaps": [g.to_json() for g in self.reader.gaps],
        }

    # --- controls (any thread) -----------------------------------------------------------------
    def play(self) -> dict:
        with self._cv:
            if self.error is not None:
                raise ReplayFailed(f"this replay stopped ({self.error}); open the dive again")
            if self._next is None:  # at the end: play from the start again
                self._cur = self.reader.first
                self._rewind_forward()
                self._emit(rewound=True)
            self.playing = True
            self._rebase(self.time_s)
            self._cv.notify_all()
            return self._state()

    def pause(self) -> dict:
        with self._cv:
            self.playing = False
            self._cv.notify_all()
            return self._state()

    def set_speed(self, speed) -> dict:
        speed = check_speed(speed)
        with self._cv:
            if self.playing:
                self._rebase(self._target(self.clock()))
            self.speed = speed
            self._cv.notify_all()
            return self._state()

    def seek(self, time_s) -> dict:
        if isinstance(time_s, bool) or not isinstance(time_s, (int, float)) or not math.isfinite(time_s):
            raise RangeError("time_s", time_s, f"[0, {self.reader.duration_s:g}] s")
        if not 0.0 <= time_s <= self.reader.duration_s + 1e-9:
            raise RangeError("time_s", time_s, f"[0, {self.reader.duration_s:g}] s")
        with self._cv:
            back = time_s < self.time_s
            for gap in self._gaps_within(time_s):
                self._tell_gap(gap, f"t = {time_s:g} s is in a damaged region; showing t = {gap.start_s:.1f} s, "
                                    "the last sample before it")
            self._cur = self.reader.at(time_s)
            self._rewind_forward()
            self._emit(rewound=back)
            self._rebase(self.time_s)
            self._cv.notify_all()
            return self._state()

    def step(self, n=1) -> dict:
        lo, hi = STEP_RANGE
        if isinstance(n, bool) or not isinstance(n, int) or not lo <= n <= hi or n == 0:
            raise RangeError("n", n, f"[{lo}, {hi}], not 0")
        with self._cv:
            self.playing = False
            if n > 0:
                for _ in range(n):
                    if self._next is None:
                        break
                    self._advance()
            else:
                self._cur = self.reader.back(self._cur, -n)
                self._rewind_forward()
                self._emit(rewound=True)
            return self._state()

    def current(self) -> dict:
        """The recorded sample on show (as recorded, without the replay marker)."""
        return dict(self._cur_data)

    def refresh(self) -> dict:
        """Show the current sample again (a new viewer, or the switch into replay)."""
        with self._cv:
            self._emit(rewound=True)
            return self._state()

    def close(self) -> None:
        with self._cv:
            self._closed = True
            self.playing = False
            self._cv.notify_all()
        self._thread.join(2.0)
        self.reader.close()

    # --- internals (lock held) -----------------------------------------------------------------
    def _rewind_forward(self) -> None:
        self._it = self.reader.after(self._cur)
        self._next = next(self._it, None)

    def _advance(self) -> None:
        before = self.time_s
        self._cur = self._next
        self._next = next(self._it, None)
        after = self.time_s
        for gap in self.reader.gaps:
            if gap.end_s is not None and before < gap.end_s <= after:
                self._tell_gap(gap)
        self._emit()

    def _gaps_within(self, time_s: float):
        return [g for g in self.reader.gaps if g.start_s is not None and g.end_s is not None
                and g.start_s < time_s < g.end_s]

    def _tell_gap(self, gap, text: str | None = None) -> None:
        """A damaged region skipped (by play, step or seek): once per region, as an event."""
        self.notice = f"skipped damage: {gap.text()}"
        if id(gap) in self._told and text is None:
            return
        self._told.add(id(gap))
        self.on_event("replay_gap", "warning", f"replay of {self.recording}: {text or 'skipped ' + gap.text()}")

    def _emit(self, rewound: bool = False) -> None:
        data = self._cur.data()
        self._cur_data = data
        self._show(self, self._cur, data, rewound)

    def _rebase(self, time_s: float) -> None:
        self._base_time = time_s
        self._base_wall = self.clock()

    def _target(self, now: float) -> float:
        return self._base_time + (now - self._base_wall) * self.speed

    def _run(self) -> None:
        try:
            self._play_loop()
        except Exception as exc:  # the replay ends with a reason the dashboard shows
            self.fail(exc)

    def fail(self, exc: BaseException) -> str:
        """End the replay on a failure (the thread's, or a control's): paused, ``error`` set,
        an event; the dashboards get the last sample again with the error in it."""
        with self._cv:
            self.playing = False
            self.error = f"the replay stopped at t = {self.time_s:.2f} s: {describe(exc)}"
            self._cv.notify_all()
        self.on_event("replay_failed", "warning", f"replay of {self.recording}: {self.error}")
        with self._cv, contextlib.suppress(Exception):
            self._show(self, self._cur, self._cur_data, False)
        return self.error

    def _play_loop(self) -> None:
        with self._cv:
            while not self._closed:
                if not self.playing:
                    self._cv.wait(0.5)
                    continue
                target = self._target(self.clock())
                shown = 0
                while self._next is not None and self.reader.time_s(self._next) <= target and shown < BURST:
                    self._advance()
                    shown += 1
                if self._next is None:
                    self.playing = False
                    continue
                wait = (self.reader.time_s(self._next) - self._target(self.clock())) / self.speed
                if shown < BURST:
                    self._cv.wait(min(max(wait, 0.0), 0.25))
                else:
                    self._cv.wait(0)  # let controls in between bursts


class ReplayController:
    """Switches a station between live and replay. Async methods run on the station's event
    loop; file work is pushed to worker threads."""

    def __init__(self, station, library=None):
        self.station = station
        self.library = library
        #: ``gcs replay FILE``: the file shown from the start, with no live mode to go back to.
        self.replay_only_file: Path | None = None
        #: the dive on show (None: live); only this controller sets it
        self.session: ReplaySession | None = None
        self._aio: asyncio.AbstractEventLoop | None = None

    async def started(self) -> None:
        """Called once the station's event loop runs (Station.start)."""
        self._aio = asyncio.get_running_loop()
        if self.replay_only_file is not None:
            await self.start(path=self.replay_only_file, replay_only=True)

    async def start(self, recording: str | None = None, path: Path | None = None, *,
                    replay_only: bool = False) -> dict:
        """Open a dive (by library id, or any file by path) and show it, paused at its start."""
        check = None
        if path is None:
            p = self.library.path(recording)
            # DiveBusy for the active dive or one with nothing readable; the check is reused
            check = (await asyncio.to_thread(self.library.complete_facts, p))["check"]
        else:
            p = Path(path)
            recording = p.stem
        self._aio = asyncio.get_running_loop()
        reader = await asyncio.to_thread(DiveReader, p, check)
        old = self.session
        self.session = None
        if old is not None:
            await asyncio.to_thread(old.close)
        session = await asyncio.to_thread(ReplaySession, reader, recording, self._show, replay_only=replay_only,
                                          on_event=self._event)
        self.session = session
        return await asyncio.to_thread(session.refresh)

    async def stop(self) -> None:
        """Back to live."""
        s = self.session
        self.session = None
        if s is not None:
            await asyncio.to_thread(s.close)
            self._reset_decimation()

    async def control(self, action: str, **kw) -> dict:
        s = self.session
        if s is None:
            raise NotReplaying("the station is live, not replaying")
        fn = {"play": lambda: s.play(), "pause": lambda: s.pause(),
              "seek": lambda: s.seek(kw.get("time_s")), "step": lambda: s.step(kw.get("n", 1)),
              "speed": lambda: s.set_speed(kw.get("speed"))}.get(action)
        if fn is None:
            raise RangeError("action", action, "play, pause, seek, step, speed",
                             f"action = {action!r}: allowed: play, pause, seek, step, speed")
        try:
            return await asyncio.to_thread(fn)
        except (RangeError, ReplayFailed):
            raise
        except Exception as exc:  # the file let the replay down: it ends, with the reason
            raise ReplayFailed(s.fail(exc)) from None

    def _event(self, code: str, severity: str, message: str) -> None:
        """From the replay thread: an event in the station's log (and so the dashboards')."""
        aio = self._aio
        if aio is not None and not aio.is_closed():
            aio.call_soon_threadsafe(self.station.record_event, code, message, severity)

    # --- display -------------------------------------------------------------------------------
    def _show(self, session: ReplaySession, sample: Sample, data: dict, rewound: bool) -> None:
        """Build the message once, hand it to the event loop and the 3D view."""
        shown = dict(data)
        shown["replay"] = {"recording": session.recording, "time_s": session.reader.time_s(sample),
                           "duration_s": session.reader.duration_s, "playing": session.playing,
                           "speed": session.speed, "error": session.error, "notice": session.notice}
        text = json.dumps({"type": "telemetry", "mode": "replay", "data": shown})
        t = data.get("t")
        t = float(t) if isinstance(t, (int, float)) else 0.0
        aio = self._aio
        if aio is not None and not aio.is_closed():
            aio.call_soon_threadsafe(self._publish, session, bus.Shown(t, text, data, rewound))

    def _publish(self, session: ReplaySession, shown: bus.Shown) -> None:
        """On the event loop: on the bus, unless the session was replaced or live is back."""
        if self.session is session:
            self.station.bus.publish(bus.SHOWN, shown)

    def _reset_decimation(self) -> None:
        self.station.hub.reset_decimation()
