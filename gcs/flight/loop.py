"""The control loop: deadline-scheduled, the same for simulator and hardware.

It runs as an asyncio task (single-process station, tests on a stepped clock) or as the whole
of the control process's main thread (:meth:`ControlLoop.run_blocking`); both call the same
:meth:`ControlLoop.tick`.

Deadlines advance by a fixed period from the start time (``next += period``), never from when
the last tick happened to finish, so timing errors do not accumulate into drift. Each tick reads
the newest sensor sample, runs :meth:`gcs.flight.core.StationCore.tick`, sends the commands and hands
the telemetry sample to the subscribers, which must not block (see :mod:`gcs.server.hub`).

With ``time_scale`` S the loop runs S times faster than the wall clock while the vehicle's
period stays 1/rate: the simulated world is S times faster (simulator only).
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs.flight.core import StationCore
from gcs.link import VehicleLink
from gcs.shared.clock import Clock
from gcs.shared.telemetry import TelemetrySample
from sim.sensors import SensorSample

log = logging.getLogger(__name__)

RATE_RANGE_HZ = (10.0, 100.0)
#: with a paced link, ticks sit this long after the vehicle's samples arrive
PACE_MARGIN_S = 0.0015
#: and the grid moves by at most this fraction of a period per tick (no burst, no missed tick)
PACE_SLEW = 0.1


def _tail(d: deque[float], n: int) -> list[float]:
    """The last ``n`` items of ``d``, reached from its end (a few per status, not the window)."""
    return [d[i] for i in range(-n, 0)] if n < 64 else list(d)[len(d) - n:]


class LoopStats:
    """Wake-up lateness (jitter) over a recent window, tick durations, overruns and misses."""

    def __init__(self, window: int = 4000) -> None:
        self.jitter_s: deque[float] = deque(maxlen=window)
        self.tick_s: deque[float] = deque(maxlen=window)
        self.ticks = 0
        self.overruns = 0  # ticks whose own work took longer than a period
        self.missed = 0  # deadlines that passed while the loop was late (their ticks skipped)
        self.last_overrun_wall = -math.inf
        self.jitter_max_s = 0.0  # over the whole run, not just the window
        self._taken = 0  # ticks whose samples take_new() has handed out

    def take_new(self) -> dict[str, Any]:
        """The counters, and the samples of the ticks since the last call (at most a window's):
        what the control process sends the server, which keeps its own copy and computes the
        percentiles there (:meth:`absorb`), never on the loop's thread."""
        n = min(self.ticks - self._taken, len(self.tick_s))
        self._taken = self.ticks
        return {"ticks": self.ticks, "overruns": self.overruns, "missed_deadlines": self.missed,
                "jitter_max_s": self.jitter_max_s, "jitter_s": _tail(self.jitter_s, n),
                "tick_s": _tail(self.tick_s, n)}

    def absorb(self, new: dict[str, Any]) -> None:
        """The server's copy: take what :meth:`take_new` sent from the control process."""
        self.jitter_s.extend(new["jitter_s"])
        self.tick_s.extend(new["tick_s"])
        self.ticks, self.overruns, self.missed = new["ticks"], new["overruns"], new["missed_deadlines"]
        self.jitter_max_s = new["jitter_max_s"]

    def summary(self, window: int | None = None) -> dict[str, Any]:
        """Percentiles over the last ``window`` ticks (all that are kept when None)."""
        n = len(self.jitter_s) if window is None else min(window, len(self.jitter_s))
        j = np.fromiter(self.jitter_s, float, len(self.jitter_s))[len(self.jitter_s) - n:] * 1e3
        d = np.fromiter(self.tick_s, float, len(self.tick_s))[len(self.tick_s) - n:] * 1e3

        def pct(a: NDArray[np.float64], q: float) -> float:
            return float(np.percentile(a, q)) if a.size else 0.0

        return {
            "ticks": self.ticks,
            "window_ticks": int(n),
            "jitter_p50_ms": pct(j, 50),
            "jitter_p99_ms": pct(j, 99),
            "jitter_max_ms": self.jitter_max_s * 1e3,
            "tick_p50_ms": pct(d, 50),
            "tick_p99_ms": pct(d, 99),
            "overruns": self.overruns,
            "missed_deadlines": self.missed,
        }


class ControlLoop:
    def __init__(self, core: StationCore, link: VehicleLink, clock: Clock, *, rate_hz: float = 20.0,
                 time_scale: float = 1.0) -> None:
        lo, hi = RATE_RANGE_HZ
        if not (math.isfinite(rate_hz) and lo <= rate_hz <= hi):
            raise ValueError(f"rate = {rate_hz} is outside the allowed range [{lo:g}, {hi:g}] Hz")
        if not (math.isfinite(time_scale) and 0.01 <= time_scale <= 1000.0):
            raise ValueError(f"time_scale = {time_scale} is outside the allowed range [0.01, 1000]")
        self.core = core
        self.link = link
        self.clock = clock
        self.rate_hz = rate_hz
        self.period_s = 1.0 / rate_hz
        self.time_scale = time_scale
        self.wall_period_s = self.period_s / time_scale
        self.stats = LoopStats()
        self.subscribers: list[Callable[[TelemetrySample], None]] = []
        self._running = False
        self.last_tick_clock = -math.inf
        #: optional ``guard(now, sample) -> sample or None`` run before the controller each tick
        #: (the station's failsafes, gcs.flight.failsafe): None means send neutral and skip the core
        self.guard: Callable[[float, SensorSample | None], SensorSample | None] | None = None
        #: optional ``before_tick()``: the commands that arrived since the last tick are applied
        #: here, the one point where the controller's state changes (gcs.flight.flight)
        self.before_tick: Callable[[], None] | None = None
        #: optional ``pace() -> arrival time or None`` (gcs.link.PacedLink): the grid is slewed
        #: so each tick falls PACE_MARGIN_S after the vehicle's newest sample arrived
        self.pace: Callable[[], float | None] | None = None

    def subscribe(self, fn: Callable[[TelemetrySample], None]) -> None:
        self.subscribers.append(fn)

    def tick(self) -> TelemetrySample | None:
        """One control period, synchronously."""
        if self.before_tick is not None:
            self.before_tick()
        sample = self.link.read()
        now = self.clock.now()
        if self.guard is not None:
            try:
                sample = self.guard(now, sample)
            except Exception:  # a failing failsafe must fail safe: neutral this tick
                log.exception("failsafe guard failed")
                sample = None
        if sample is None:
            self.link.send(np.zeros(6))
            return None
        commands, tel = self.core.tick(sample, now=now, wall_time=time.time())
        self.link.send(commands)
        for fn in self.subscribers:
            try:
                fn(tel)
            except Exception:  # a broken viewer must not stop the vehicle's control
                log.exception("telemetry subscriber failed")
        return tel

    def _schedule(self, max_ticks: int | None) -> Iterator[float]:
        """The deadlines to sleep until; resuming after each sleep runs that deadline's tick."""
        self._running = True
        deadline = self.clock.now()
        n = 0
        while self._running and (max_ticks is None or n < max_ticks):
            deadline += self.wall_period_s
            if self.pace is not None:
                deadline += self._pace_shift(deadline)
            yield deadline
            if not self._running:
                return
            deadline = self._timed_tick(deadline)
            n += 1

    async def run(self, max_ticks: int | None = None) -> None:
        """The loop as an asyncio task (the single-process station and the tests)."""
        for deadline in self._schedule(max_ticks):
            await self.clock.sleep_until(deadline)

    def run_blocking(self, max_ticks: int | None = None, idle: Callable[[float], None] | None = None) -> None:
        """The loop as the whole of a thread (the control process): sleeps to each deadline on
        the clock. ``idle(next_deadline)`` runs between a tick and the next sleep, for work that
        must never delay a tick (a bounded garbage collection, channel upkeep)."""
        for deadline in self._schedule(max_ticks):
            if idle is not None:
                idle(deadline)
            self.clock.sleep_until_blocking(deadline)

    def _pace_shift(self, deadline: float) -> float:
        """How far to move the next deadline toward PACE_MARGIN_S after an expected arrival.

        Samples arrive every period on the vehicle's clock; the offset of the deadline from the
        nearest expected arrival (plus the margin) is wrapped to half a period each side and
        corrected by at most PACE_SLEW of a period per tick, so the grid locks onto the vehicle
        in a few ticks and follows its clock's drift without a jump."""
        pace = self.pace
        arrival = None if pace is None else pace()
        if arrival is None:
            return 0.0
        p = self.wall_period_s
        off = math.remainder(deadline - (arrival + PACE_MARGIN_S), p)
        return -max(-PACE_SLEW * p, min(PACE_SLEW * p, off))

    def _timed_tick(self, deadline: float) -> float:
        """Tick once at ``deadline`` with the timing accounting; returns the deadline to keep."""
        clock, period = self.clock, self.wall_period_s
        woke = clock.now()
        late = max(0.0, woke - deadline)
        self.stats.jitter_max_s = max(self.stats.jitter_max_s, late)
        if late >= period:
            # woke after the next deadline too: those ticks are missed, not made up in a
            # burst; the schedule stays on its grid
            k = math.floor(late / period)
            self.stats.missed += k
            deadline += k * period
        self.last_tick_clock = woke
        self.tick()
        self.stats.ticks += 1
        done = clock.now()
        # both samples once the tick is done: a status taken during a tick (a command's) sees
        # whole ticks only, each tick's lateness beside its duration
        self.stats.jitter_s.append(late)
        self.stats.tick_s.append(done - woke)
        if done - woke > period:
            self.stats.overruns += 1
            self.stats.last_overrun_wall = time.time()
        return deadline

    def stop(self) -> None:
        self._running = False
